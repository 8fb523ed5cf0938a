#include "lhmap/core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace lhmap {

ProgressBar::ProgressBar(std::string label, size_t total, bool enabled, size_t start)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_count_(start),
      done_(start),
      start_(std::chrono::steady_clock::now()) {}

void ProgressBar::Update(size_t done, const std::string& detail) {
  done_ = done;
  if (!enabled_ || total_ == 0) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double fraction = static_cast<double>(done) / static_cast<double>(total_);
  // This run's rate: items done before it (a resumed job) took none of its time.
  const double this_run = static_cast<double>(done > start_count_ ? done - start_count_ : 0);
  const double eta =
      this_run > 0.0 ? elapsed * static_cast<double>(total_ > done ? total_ - done : 0) / this_run
                     : 0.0;
  if (tty_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(fraction * kWidth);
    std::fprintf(stderr, "\r%s [%.*s%*s] %zu/%zu  %.1f s, %.0f s left  %s ", label_.c_str(), filled,
                 "##############################", kWidth - filled, "", done, total_, elapsed, eta,
                 detail.c_str());
    std::fflush(stderr);
    return;
  }
  const int decile = static_cast<int>(fraction * 10.0);
  if (decile != last_decile_) {
    last_decile_ = decile;
    std::fprintf(stderr, "%s %zu/%zu (%d%%)  %.1f s, %.0f s left  %s\n", label_.c_str(), done,
                 total_, static_cast<int>(100.0 * fraction), elapsed, eta, detail.c_str());
  }
}

void ProgressBar::Finish() {
  if (!enabled_) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (tty_) std::fprintf(stderr, "\n");
  char resumed[64] = "";
  if (start_count_ > 0) std::snprintf(resumed, sizeof(resumed), " (resumed at %zu)", start_count_);
  if (done_ >= total_) {
    std::fprintf(stderr, "%s done: %zu%s in %.1f s\n", label_.c_str(), total_, resumed, elapsed);
  } else {
    std::fprintf(stderr, "%s stopped: %zu of %zu%s in %.1f s\n", label_.c_str(), done_, total_,
                 resumed, elapsed);
  }
}

}  // namespace lhmap
