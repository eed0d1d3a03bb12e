#include "rtwin/src/base/stop_signal.h"

namespace rtw {
namespace {

volatile int g_stop_flag = 0;
volatile int g_stop_signal = 0;

void OnStopSignal(int sig) {
  g_stop_signal = sig;
  g_stop_flag = 1;
}

}  // namespace

StopOnSignals::StopOnSignals() {
  g_stop_flag = 0;
  g_stop_signal = 0;
  struct sigaction sa{};
  sa.sa_handler = OnStopSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &old_int_);
  sigaction(SIGTERM, &sa, &old_term_);
}

StopOnSignals::~StopOnSignals() {
  sigaction(SIGINT, &old_int_, nullptr);
  sigaction(SIGTERM, &old_term_, nullptr);
}

const volatile int* StopOnSignals::flag() const { return &g_stop_flag; }
int StopOnSignals::signal() const { return g_stop_signal; }

}  // namespace rtw
