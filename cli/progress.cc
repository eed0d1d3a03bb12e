#include "cli/progress.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace rtw::cli {

ProgressBar::ProgressBar(std::string label, std::int64_t total, bool force)
    : label_(std::move(label)),
      total_(total),
      enabled_(total > 0 && (force || isatty(STDERR_FILENO) == 1)),
      force_(force) {
  if (!enabled_) return;
  const bool immediate = force;
  thread_ = std::thread([this, immediate] {
    const auto start = std::chrono::steady_clock::now();
    while (!stop_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (immediate || std::chrono::steady_clock::now() - start > std::chrono::milliseconds(500)) {
        Draw(false);
      }
    }
  });
}

ProgressBar::~ProgressBar() { Finish(); }

void ProgressBar::Finish() {
  if (!enabled_) return;
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  // Forced bars always end with their final line, even when the run was
  // over before the first redraw.
  if (shown_ || force_) Draw(true);
  enabled_ = false;
}

void ProgressBar::Draw(bool final_line) {
  shown_ = true;
  const std::int64_t done = final_line ? total_ : std::min(done_.load(), total_);
  const double f = static_cast<double>(done) / static_cast<double>(total_);
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(f * kWidth);
  std::fprintf(stderr, "\r%s [%s%s] %3d%% %lld/%lld%s", label_.c_str(),
               std::string(filled, '#').c_str(), std::string(kWidth - filled, '.').c_str(),
               static_cast<int>(100 * f), static_cast<long long>(done),
               static_cast<long long>(total_), final_line ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace rtw::cli
