// The assertion tier: RTW_DEMAND aborts with the condition and where.
#include "rtwin/src/demand.h"

#include <gtest/gtest.h>

namespace rtw {
namespace {

int Half(int even) {
  RTW_DEMAND(even % 2 == 0);
  return even / 2;
}

TEST(DemandTest, PassingConditionReturnsNormally) { EXPECT_EQ(Half(8), 4); }

TEST(DemandDeathTest, FailingConditionAbortsWithConditionAndPlace) {
  EXPECT_DEATH(Half(3), "internal error: [./]*tests/src/demand_test.cc:[0-9]+: "
                        "RTW_DEMAND\\(even % 2 == 0\\) failed");
  EXPECT_DEATH(RTW_DEMAND_MSG(1 + 1 == 3, "arithmetic"), "failed: arithmetic");
}

}  // namespace
}  // namespace rtw
