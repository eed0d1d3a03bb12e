// The one parallel loop: every item once, the worker index in range, the
// first exception rethrown after every worker stopped.
#include "rtwin/src/base/parallel.h"

#include <atomic>
#include <mutex>
#include <set>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw {
namespace {

TEST(ParallelTest, ParallelForVisitsEveryItemOnce) {
  for (int jobs : {1, 2, 7}) {
    std::vector<std::atomic<int>> seen(10007);
    ParallelFor(static_cast<std::int64_t>(seen.size()), jobs, 64, [&](std::int64_t b, std::int64_t e) {
      for (std::int64_t i = b; i < e; ++i) seen[i].fetch_add(1);
    });
    for (std::size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i].load(), 1) << "item " << i << ", jobs " << jobs;
  }
}

TEST(ParallelTest, ParallelForEachNamesItsWorkers) {
  std::vector<std::atomic<int>> seen(500);
  std::vector<std::atomic<int>> per_worker(3);
  // More jobs than items would start idle workers: at most n of them run.
  ParallelForEach(static_cast<std::int64_t>(seen.size()), 3, [&](int worker, std::int64_t i) {
    ASSERT_GE(worker, 0);
    ASSERT_LT(worker, 3);
    per_worker[worker].fetch_add(1);
    seen[i].fetch_add(1);
  });
  int total = 0;
  for (auto& w : per_worker) total += w.load();
  EXPECT_EQ(total, 500);
  for (std::size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i].load(), 1) << "item " << i;
  std::set<int> workers;
  std::mutex m;
  ParallelForEach(2, 1000, [&](int worker, std::int64_t) {
    const std::lock_guard<std::mutex> lock(m);
    workers.insert(worker);
  });
  EXPECT_LE(*workers.rbegin(), 1);  // clamped to the 2 items
}

TEST(ParallelTest, TheFirstExceptionIsRethrown) {
  for (int jobs : {1, 2}) {
    std::atomic<int> ran{0};
    RTW_EXPECT_THROWS_MESSAGE(ParallelForEach(1000, jobs,
                                 [&](int, std::int64_t i) {
                                   ran.fetch_add(1);
                                   if (i == 10) throw std::runtime_error("item 10");
                                 }), std::runtime_error,
        "item 10");
    // One worker: the hand-out stopped at the item that threw.
    if (jobs == 1) {
      EXPECT_EQ(ran.load(), 11);
    }
  }
  RTW_EXPECT_THROWS_MESSAGE(ParallelFor(100, 2, 1, [](std::int64_t b, std::int64_t) {
                 if (b == 50) throw std::invalid_argument("block 50");
               }), std::invalid_argument,
      "block 50");
  // Nothing to do: the body is never called.
  ParallelForEach(0, 4, [](int, std::int64_t) { FAIL(); });
  ParallelFor(0, 4, 1, [](std::int64_t, std::int64_t) { FAIL(); });
}

}  // namespace
}  // namespace rtw
