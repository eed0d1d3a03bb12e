// SIGINT and SIGTERM as a request to stop, for loops that must end cleanly
// and still write their results (`rtwin teleop serve`, the reference master,
// from the CLI and from Python alike). While a StopOnSignals lives, either
// signal sets its flag instead of ending the process; the handlers before it
// (the output policy's, Python's) come back when it goes. One at a time.
#ifndef RTW_SRC_BASE_STOP_SIGNAL_H_
#define RTW_SRC_BASE_STOP_SIGNAL_H_

#include <csignal>

namespace rtw {

class StopOnSignals {
 public:
  StopOnSignals();
  ~StopOnSignals();
  StopOnSignals(const StopOnSignals&) = delete;
  StopOnSignals& operator=(const StopOnSignals&) = delete;
  // Set (non-zero) once a signal came; the loop polls it.
  const volatile int* flag() const;
  bool stopped() const { return *flag() != 0; }
  int signal() const;  // the signal that came, 0 when none

 private:
  struct sigaction old_int_{}, old_term_{};
};

}  // namespace rtw

#endif  // RTW_SRC_BASE_STOP_SIGNAL_H_
