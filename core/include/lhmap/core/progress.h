// A progress bar for long jobs, on stderr: redrawn in place on a terminal, a line every 10%
// otherwise (logs, CI).
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace lhmap {

class ProgressBar {
 public:
  /// `start`: the items already done before this run (a resumed job); the time left is estimated
  /// from this run's rate and the summary says where it started.
  ProgressBar(std::string label, size_t total, bool enabled = true, size_t start = 0);
  /// Reports `done` of `total` items finished; `detail` (e.g. "loss 0.42") is shown after the bar.
  void Update(size_t done, const std::string& detail = "");
  /// Ends the bar with a summary line: "done" when the last update reached the total, "stopped"
  /// with the count reached otherwise (e.g. a time limit).
  void Finish();

 private:
  std::string label_;
  size_t total_;
  bool enabled_, tty_;
  int last_decile_ = -1;
  size_t start_count_ = 0, done_ = 0;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace lhmap
