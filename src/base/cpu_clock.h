// The one CPU clock of rtwin: CPU seconds of the calling thread or of the
// process (POSIX clock_gettime), for the CPU-time figures of reports and
// benchmarks (wall time is std::chrono::steady_clock's).
#ifndef RTW_SRC_BASE_CPU_CLOCK_H_
#define RTW_SRC_BASE_CPU_CLOCK_H_

#include <ctime>

namespace rtw {

// CPU seconds spent by the calling thread.
inline double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// CPU seconds spent by every thread of the process.
inline double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace rtw

#endif  // RTW_SRC_BASE_CPU_CLOCK_H_
