// A minimal parallel loop over std::thread (no global thread pool: each call
// starts and joins its own workers).
#ifndef RTW_REPLAY_PARALLEL_H_
#define RTW_REPLAY_PARALLEL_H_

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace rtw::replay {

// Number of hardware threads, at least 1.
inline int HardwareJobs() {
  return std::max(1u, std::thread::hardware_concurrency());
}

// Calls body(begin, end) on blocks of [0, n) of about `block` items from
// `jobs` threads (the calling thread is one of them). The first exception
// thrown by a body is rethrown after every thread has stopped.
template <typename Body>
void ParallelFor(std::int64_t n, int jobs, std::int64_t block, const Body& body) {
  if (n <= 0) return;
  block = std::max<std::int64_t>(1, block);
  const std::int64_t blocks = (n + block - 1) / block;
  jobs = static_cast<int>(std::clamp<std::int64_t>(jobs, 1, blocks));
  if (jobs == 1) {
    body(std::int64_t{0}, n);
    return;
  }
  std::atomic<std::int64_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  const auto work = [&] {
    while (true) {
      const std::int64_t b = next.fetch_add(1);
      if (b >= blocks) return;
      try {
        body(b * block, std::min(n, (b + 1) * block));
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next.store(blocks);
      }
    }
  };
  std::vector<std::thread> threads;
  threads.reserve(jobs - 1);
  for (int k = 1; k < jobs; ++k) threads.emplace_back(work);
  work();
  for (std::thread& t : threads) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace rtw::replay

#endif  // RTW_REPLAY_PARALLEL_H_
