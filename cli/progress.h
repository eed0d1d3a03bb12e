// A progress bar on stderr for long subcommands (replay, ports, ...).
#ifndef RTW_CLI_PROGRESS_H_
#define RTW_CLI_PROGRESS_H_

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

namespace rtw::cli {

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
  bool force_;
  std::atomic<std::int64_t> done_{0};
  std::atomic<bool> stop_{false};
  bool shown_ = false;
  std::thread thread_;
};

}  // namespace rtw::cli

#endif  // RTW_CLI_PROGRESS_H_
