// Whether a fit's answer is usable (calibration/fit_status.h): the reasons,
// their messages and the status of the most severe.
#include "rtwin/calibration/fit_status.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "rtwin/calibration/identifiability.h"

namespace rtw::calibration {
namespace {

ParameterRange CableRange() {
  ParameterRange r;
  r.lo = 0.002;
  r.hi = 0.0318;
  r.unit = "s";
  r.why = "why";
  return r;
}

TEST(FitStatusTest, AConvergedFitInRangeIsUsable) {
  FitAssessment a;
  AssessConvergence(ceres::CONVERGENCE, 12, &a);
  AssessRange("cable.timeconst", 0.004, CableRange(), &a);
  EXPECT_TRUE(a.usable());
  EXPECT_EQ(a.Summary(), "");
  nlohmann::json j;
  AddFitStatusJson(a, &j);
  EXPECT_EQ(j["status"], "usable");
  EXPECT_TRUE(j["reasons"].is_array() && j["reasons"].empty());
  EXPECT_STREQ(ParameterStatusName(a, "cable.timeconst", true, false), "estimated");
  EXPECT_STREQ(ParameterStatusName(a, "leg.gear", false, true), "frozen");
  EXPECT_STREQ(ParameterStatusName(a, "leg.gear", false, false), "unidentifiable");
}

TEST(FitStatusTest, RangesNameTheParameterTheValueAndTheRange) {
  FitAssessment a;
  AssessRange("cable.timeconst", 4.4e80, CableRange(), &a);
  ASSERT_EQ(a.reasons.size(), 1u);
  EXPECT_EQ(a.status, FitStatus::kOutOfRange);
  EXPECT_EQ(a.reasons[0].parameters, std::vector<std::string>{"cable.timeconst"});
  EXPECT_DOUBLE_EQ(a.reasons[0].value, 4.4e80);
  EXPECT_EQ(a.reasons[0].message, "cable.timeconst = 4.4e+80 s is above 0.0318 s (why)");
  EXPECT_STREQ(ParameterStatusName(a, "cable.timeconst", true, false), "unusable");
  EXPECT_STREQ(ParameterStatusName(a, "leg.gear", true, false), "estimated");
  // A sigma: outside by more than 3 sigma is out of range, by less is not.
  FitAssessment b;
  AssessRange("cable.timeconst", 0.001, CableRange(), &b, 0.0002);
  EXPECT_EQ(b.Summary(), "cable.timeconst = 0.001 s (sigma 0.0002) is below 0.002 s (why)");
  FitAssessment c;
  AssessRange("cable.timeconst", 0.001, CableRange(), &c, 0.0004);
  EXPECT_TRUE(c.usable());
  // Not finite; on a bound the solver enforces.
  FitAssessment d;
  AssessRange("cable.timeconst", std::numeric_limits<double>::infinity(), CableRange(), &d);
  EXPECT_EQ(d.Summary(), "cable.timeconst = inf s is not finite (why)");
  ParameterRange friction;
  friction.lo = 0;
  friction.lo_is_bound = true;
  friction.unit = "N";
  friction.why = "the solver's bound";
  FitAssessment e;
  AssessRange("leg.frictionloss", 0.0, friction, &e, 1.0);
  EXPECT_EQ(e.Summary(),
            "leg.frictionloss = 0 N (sigma 1) is at its lower bound 0 N (the solver's bound)");
  FitAssessment f;
  AssessRange("leg.frictionloss", 3.0, friction, &f);
  EXPECT_TRUE(f.usable());
}

TEST(FitStatusTest, TheMostSevereReasonSetsTheStatus) {
  FitAssessment a;
  AssessRange("cable.timeconst", 1.0, CableRange(), &a);
  AssessConvergence(ceres::NO_CONVERGENCE, 30, &a);
  AssessRange("cable.timeconst", 2.0, CableRange(), &a);
  EXPECT_EQ(a.status, FitStatus::kNotConverged);
  EXPECT_STREQ(FitStatusName(a.status), "not_converged");
  EXPECT_EQ(a.Summary(),
            "the solver ended with NO_CONVERGENCE after 30 iterations (the iteration limit) (and "
            "2 more reasons)");
  // A fit that did not converge has no usable estimate.
  EXPECT_STREQ(ParameterStatusName(a, "leg.gear", true, false), "unusable");
  FitAssessment b;
  AssessConvergence(ceres::FAILURE, 3, &b);
  EXPECT_EQ(b.Summary(), "the solver ended with FAILURE after 3 iterations");
  EXPECT_STREQ(FitStatusName(FitStatus::kRankDeficient), "rank_deficient");
  EXPECT_STREQ(FitStatusName(FitStatus::kOutOfRange), "out_of_range");
}

TEST(FitStatusTest, RankAtTheSolutionNamesWhatCannotBeToldApart) {
  // Column 2 has no effect, column 3 is twice column 0.
  Eigen::MatrixXd J(4, 4);
  J << 1, 0, 0, 2,  //
      0, 1, 0, 0,   //
      1, 1, 0, 2,   //
      0, 2, 0, 0;
  const std::vector<std::string> names = {"a", "b", "c", "d"};
  FitAssessment fit;
  AssessRank(AnalyzeIdentifiability(J, {0, 1, 2, 3}, {}, 1e-6), names, &fit);
  EXPECT_EQ(fit.status, FitStatus::kRankDeficient);
  ASSERT_EQ(fit.reasons.size(), 2u);
  EXPECT_EQ(fit.reasons[0].message, "c has no effect on the residuals at the solution");
  EXPECT_EQ(fit.reasons[1].message, "d cannot be told apart at the solution: d = 2 a");
  EXPECT_EQ(fit.reasons[1].parameters, (std::vector<std::string>{"d", "a"}));
  EXPECT_STREQ(ParameterStatusName(fit, "a", true, false), "unusable");
  EXPECT_STREQ(ParameterStatusName(fit, "b", true, false), "estimated");
  nlohmann::json j;
  AddFitStatusJson(fit, &j);
  EXPECT_EQ(j["status"], "rank_deficient");
  EXPECT_EQ(j["reasons"][1]["kind"], "rank_deficient");
  EXPECT_EQ(j["reasons"][1]["parameters"], nlohmann::json({"d", "a"}));
  EXPECT_TRUE(j["reasons"][1]["value"].is_null());
}

}  // namespace
}  // namespace rtw::calibration
