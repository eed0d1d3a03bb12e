// Command-line helpers of the replay subcommands: a progress bar on stderr
// and the plotting script (scripts/plot_replay.py) run as a child process.
#ifndef RTW_REPLAY_RUN_SUPPORT_H_
#define RTW_REPLAY_RUN_SUPPORT_H_

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

namespace rtw::replay {

// Progress of a long run on stderr: shown when `force` or stderr is a
// terminal, and only once the run has taken more than half a second. Workers
// add to counter(); the bar redraws from its own thread.
class ProgressBar {
 public:
  ProgressBar(std::string label, std::int64_t total, bool force);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  std::atomic<std::int64_t>* counter() { return &done_; }
  // Stops the bar (draws 100% when it was shown).
  void Finish();

 private:
  void Draw(bool final_line);

  std::string label_;
  std::int64_t total_;
  bool enabled_;
  std::atomic<std::int64_t> done_{0};
  std::atomic<bool> stop_{false};
  bool shown_ = false;
  std::thread thread_;
};

// The Python interpreter for the plots: $RTWIN_PYTHON, else the project's
// .venv/bin/python (from the source folder rtwin was built from).
std::string PlotPython();
// $RTWIN_PLOT_SCRIPT, else scripts/plot_replay.py in the source folder.
std::string PlotScript();

// Runs `python plot_replay.py args...` (an argument vector, no shell) and
// waits. Returns false with a reason in *why when Python, the script or
// matplotlib is missing or the script fails; the caller warns and goes on.
bool RunPlotScript(const std::vector<std::string>& args, std::string* why);

}  // namespace rtw::replay

#endif  // RTW_REPLAY_RUN_SUPPORT_H_
