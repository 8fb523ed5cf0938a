#include "lhmap/core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace lhmap {

ProgressBar::ProgressBar(std::string label, size_t total, bool enabled)
    : label_(std::move(label)),
      total_(total),
      enabled_(enabled),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()) {}

void ProgressBar::Update(size_t done, const std::string& detail) {
  done_ = done;
  if (!enabled_ || total_ == 0) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double fraction = static_cast<double>(done) / static_cast<double>(total_);
  const double eta = done > 0 ? elapsed * (1.0 - fraction) / fraction : 0.0;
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
  if (done_ >= total_) {
    std::fprintf(stderr, "%s done: %zu in %.1f s\n", label_.c_str(), total_, elapsed);
  } else {
    std::fprintf(stderr, "%s stopped: %zu of %zu in %.1f s\n", label_.c_str(), done_, total_,
                 elapsed);
  }
}

}  // namespace lhmap
