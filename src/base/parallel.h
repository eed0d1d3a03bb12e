// The one parallel loop of rtwin, over std::thread (no global thread pool:
// each call starts and joins its own workers; the calling thread is one of
// them). Exceptions thrown by a body stop the hand-out of further work and the
// first one is rethrown once every worker has stopped. A worker that cannot be
// started (the system's thread limit) is left out: the loop then runs on the
// workers it has, at least the calling thread, instead of aborting.
#ifndef RTW_SRC_BASE_PARALLEL_H_
#define RTW_SRC_BASE_PARALLEL_H_

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace rtw {

// Number of hardware threads, at least 1.
inline int HardwareJobs() {
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

namespace internal {

// Runs work(worker) on `workers` threads (worker 0 is the calling thread).
template <typename Work>
void RunWorkers(int workers, const Work& work) {
  std::vector<std::thread> threads;
  threads.reserve(workers > 1 ? workers - 1 : 0);
  for (int k = 1; k < workers; ++k) {
    try {
      threads.emplace_back(work, k);
    } catch (const std::system_error&) {
      break;  // out of threads: the ones started share the work
    }
  }
  work(0);
  for (std::thread& t : threads) t.join();
}

}  // namespace internal

// Calls body(worker, i) for every i in [0, n), one item at a time, from
// min(jobs, n) threads; `worker` in [0, min(jobs, n)) names the thread, for
// per-thread scratch (a MuJoCo model and data each, say).
template <typename Body>
void ParallelForEach(std::int64_t n, int jobs, const Body& body) {
  if (n <= 0) return;
  jobs = static_cast<int>(std::clamp<std::int64_t>(jobs, 1, n));
  std::atomic<std::int64_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  internal::RunWorkers(jobs, [&](int worker) {
    while (true) {
      const std::int64_t i = next.fetch_add(1);
      if (i >= n) return;
      try {
        body(worker, i);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next.store(n);
      }
    }
  });
  if (error) std::rethrow_exception(error);
}

// Calls body(begin, end) on blocks of [0, n) of about `block` items from
// `jobs` threads; with one job, once on the whole range.
template <typename Body>
void ParallelFor(std::int64_t n, int jobs, std::int64_t block, const Body& body) {
  if (n <= 0) return;
  block = std::max<std::int64_t>(1, block);
  const std::int64_t blocks = (n + block - 1) / block;
  if (std::clamp<std::int64_t>(jobs, 1, blocks) == 1) {
    body(std::int64_t{0}, n);
    return;
  }
  ParallelForEach(blocks, jobs, [&](int /*worker*/, std::int64_t b) {
    body(b * block, std::min(n, (b + 1) * block));
  });
}

}  // namespace rtw

#endif  // RTW_SRC_BASE_PARALLEL_H_
