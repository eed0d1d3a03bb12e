// The paired study at the thesis's 10 s trials (label `long`): three
// subjects, three designs, one sample; every run of one (subject, trial) has
// one seed, rod and observer draws across the controllers.
#include <map>
#include <string>
#include <tuple>

#include <gtest/gtest.h>

#include "rtwin/experiments/palpation_run.h"

namespace rtw::experiments {
namespace {

TEST(PalpationStudy, PairedRunsShareTheirDraws) {
  TeleopCompareOptions o;
  o.controllers = {teleop::ControllerKind::kPerr, teleop::ControllerKind::kKff, teleop::ControllerKind::kPff};
  o.sample_depths_mm = {8};
  o.subjects = 3;
  o.trials = 1;
  o.jobs = 2;
  o.mjcf_dir = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw";
  for (PalpationTask task : {PalpationTask::kScan, PalpationTask::kTap}) {
    o.task = task;
    const TeleopCompare c = PrepareTeleopCompare(o);
    ASSERT_EQ(c.trial_count(), 9u);
    const nlohmann::json report = RunTeleopCompare(c);
    EXPECT_EQ(report["task"], PalpationTaskName(task));
    ASSERT_EQ(report["subjects"].size(), 3u);
    std::map<std::string, std::tuple<std::uint64_t, int>> first;
    for (const char* name : {"perr", "kff", "pff"}) {
      const auto& runs = report["controllers"][name]["runs"];
      ASSERT_EQ(runs.size(), 3u);
      for (const auto& r : runs) {
        EXPECT_TRUE(r["stable"].get<bool>()) << name;
        const std::string key = r["subject"].get<std::string>() + "/" + std::to_string(r["trial"].get<int>());
        const auto draws = std::make_tuple(r["seed"].get<std::uint64_t>(), r["rod_side"].get<int>());
        if (!first.count(key)) first[key] = draws;
        EXPECT_EQ(first[key], draws) << name << " " << key;
        // Z_t(0) of the two-port at the run's environment against the felt stiffness.
        const auto& t = r["transmitted_N_per_mm"];
        for (const char* h : {"rod", "away"}) {
          EXPECT_NEAR(t["felt"][h].get<double>(), t["two_port_Zt0"][h].get<double>(),
                      0.05 * t["two_port_Zt0"][h].get<double>())
              << name << " " << key << " " << h;
        }
      }
    }
    EXPECT_EQ(first.size(), 3u);
  }
}

}  // namespace
}  // namespace rtw::experiments
