#include "teleop/kalman_compare.h"

#include <gtest/gtest.h>

#include "control/discrete.h"

namespace rtw::teleop {
namespace {

TEST(KalmanCompareTest, EightConfigurationsNamedAsTheSpec) {
  std::vector<std::string> names;
  for (const auto& c : ThesisSensorConfigs()) names.push_back(c.Name());
  const std::vector<std::string> expect = {"pos/pos", "pos+F/pos", "pos/pos+F", "pos+F/pos+F",
                                           "pos+acc/pos+acc", "pos+acc+F/pos+acc", "pos+acc/pos+acc+F",
                                           "pos+acc+F/pos+acc+F"};
  EXPECT_EQ(names, expect);
}

TEST(KalmanCompareTest, SensorsNeverMakeEstimatesWorse) {
  const Model m = PhantomModel();
  std::map<std::string, KalmanComparison> r;
  for (const auto& c : ThesisSensorConfigs()) r[c.Name()] = CompareSensorConfig(m, c);
  EXPECT_EQ(r["pos/pos"].states, 6);
  EXPECT_EQ(r["pos+acc+F/pos+acc+F"].states, 6);  // forces dropped, filters added
  EXPECT_EQ(r["pos+acc/pos+acc"].states, 8);
  // A slave force sensor: F_env known to its quantisation, no cross terms.
  const auto& sf = r["pos/pos+F"].p_post;
  EXPECT_DOUBLE_EQ(sf(2, 2), 0.025 * 0.025 / 12);
  EXPECT_DOUBLE_EQ(sf(0, 2), 0.0);
  // Covariances are symmetric positive semidefinite.
  for (auto& [name, k] : r) {
    EXPECT_LT((k.p_post - k.p_post.transpose()).norm(), 1e-12 * k.p_post.norm()) << name;
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(k.p_post).eigenvalues().minCoeff(), -1e-12 * k.norm) << name;
  }
  // The slave force estimate improves by orders of magnitude with the sensor.
  EXPECT_LT(r["pos/pos+F"].p_post(2, 2), 1e-2 * r["pos/pos"].p_post(2, 2));
  // Sensing the slave side does not change the uncoupled master estimate.
  EXPECT_NEAR(r["pos/pos+F"].p_post(3, 3), r["pos/pos"].p_post(3, 3), 1e-9 * r["pos/pos"].p_post(3, 3));
}

TEST(KalmanCompareTest, VanLoanDiffersFromTheFirstOrderApproximation) {
  // The thesis's Q ~ G Qc G' T is not enough (spec 6): check the exact Q_d
  // on the F_env row against the closed form of a first-order Markov force.
  const double l = 2 * M_PI * 100, t = 1e-3;
  Eigen::MatrixXd a(1, 1), g(1, 1), qc(1, 1);
  a << -l;
  g << l;
  qc << 1.0;
  const control::VanLoanResult v = control::VanLoanDiscretize(a, g, qc, t);
  const double exact = l * l * (1 - std::exp(-2 * l * t)) / (2 * l);
  EXPECT_NEAR(v.qd(0, 0), exact, 1e-12 * exact);
  EXPECT_GT(std::abs(l * l * t - exact) / exact, 0.3);  // the approximation is 30%+ off
}

}  // namespace
}  // namespace rtw::teleop
