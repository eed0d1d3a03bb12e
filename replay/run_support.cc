#include "replay/run_support.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

extern char** environ;

namespace rtw::replay {

ProgressBar::ProgressBar(std::string label, std::int64_t total, bool force)
    : label_(std::move(label)),
      total_(total),
      enabled_(total > 0 && (force || isatty(STDERR_FILENO) == 1)) {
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
  if (shown_) Draw(true);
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

std::string PlotPython() {
  if (const char* p = std::getenv("RTWIN_PYTHON"); p != nullptr && *p != '\0') return p;
  return std::string(RTW_SOURCE_DIR) + "/.venv/bin/python";
}

std::string PlotScript() {
  if (const char* p = std::getenv("RTWIN_PLOT_SCRIPT"); p != nullptr && *p != '\0') return p;
  return std::string(RTW_SOURCE_DIR) + "/scripts/plot_replay.py";
}

bool RunPlotScript(const std::vector<std::string>& args, std::string* why) {
  const std::string python = PlotPython(), script = PlotScript();
  if (access(python.c_str(), X_OK) != 0) {
    *why = fmt::format("no Python interpreter at {} (set RTWIN_PYTHON)", python);
    return false;
  }
  if (access(script.c_str(), R_OK) != 0) {
    *why = fmt::format("plot script {} not found (set RTWIN_PLOT_SCRIPT)", script);
    return false;
  }
  std::vector<std::string> argv_s = {python, script};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  // The script reports on stderr only; stdout stays the command's.
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, STDERR_FILENO, STDOUT_FILENO);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, python.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    *why = fmt::format("cannot start {}: {}", python, std::strerror(rc));
    return false;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      *why = fmt::format("waiting for the plot script: {}", std::strerror(errno));
      return false;
    }
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return true;
  if (WIFEXITED(status) && WEXITSTATUS(status) == 3) {
    *why = fmt::format("matplotlib is not available to {}", python);
  } else {
    *why = WIFEXITED(status) ? fmt::format("the plot script failed (exit {})", WEXITSTATUS(status))
                             : "the plot script was killed";
  }
  return false;
}

}  // namespace rtw::replay
