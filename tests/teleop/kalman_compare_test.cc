#include "rtwin/teleop/kalman_compare.h"

#include <stdexcept>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtwin/control/discrete.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/teleop/model.h"
#include "tests/test_support.h"

namespace rtw::teleop {
namespace {

// Axes and a sample time each in range whose discretisation overflows: the
// DARE's message names its routine; AnalyseModel (the CLI's and Python's)
// names the model's source in front of it.
TEST(KalmanCompareTest, AModelTheFilterCannotTakeIsNamedByItsSource) {
  const Model m = ModelFromJson(nlohmann::json::parse(R"({"units": "SI", "master": {"M": 1e-6, "K": 1e7, "B": 1e5},
                                                          "kalman": {"T": 0.1, "lambda_acc_hz": 1e5}})"),
                                "stiff.json");
  RTW_EXPECT_THROWS_MESSAGE(KalmanReport(m), std::invalid_argument, "^teleop kalman: sensor scheme pos/pos: .*SolveDare");
  RTW_EXPECT_THROWS_MESSAGE(AnalyseModel("stiff.json", [&] { return KalmanReport(m); }), InputError,
                            "^stiff\\.json: the teleoperator model cannot be analysed: teleop kalman: sensor scheme");
  RTW_EXPECT_THROWS_MESSAGE(AnalyseModel("model", [&] { return KalmanReport(m); }), InputError,
                            "^model: the teleoperator model cannot be analysed: ");
  // The default model (no source) and errors that name their input pass unchanged.
  RTW_EXPECT_THROWS_MESSAGE(AnalyseModel("", [&] { return KalmanReport(m); }), std::invalid_argument,
                            "^teleop kalman: ");
  RTW_EXPECT_THROWS_MESSAGE(AnalyseModel("model", []() -> int { throw OptionError("points", "bad"); }), OptionError,
                            "^points: bad$");
}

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
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(k.p_post).eigenvalues().minCoeff(), -1e-12 * k.p_post.norm()) << name;
  }
  // The slave force estimate improves by orders of magnitude with the sensor.
  EXPECT_LT(r["pos/pos+F"].p_post(2, 2), 1e-2 * r["pos/pos"].p_post(2, 2));
  // Sensing the slave side does not change the uncoupled master estimate.
  EXPECT_NEAR(r["pos/pos+F"].p_post(3, 3), r["pos/pos"].p_post(3, 3), 1e-9 * r["pos/pos"].p_post(3, 3));
}

// P+ is SI (m^2, (m/s)^2, N^2); the norms are the thesis's, with lengths in
// mm (docs/teleop.md's table: 2597.07 for pos/pos, 11.9322 for pos+F/pos+F).
TEST(KalmanCompareTest, SiCovarianceAndMillimetreNorms) {
  const Model m = PhantomModel();
  const KalmanComparison a = CompareSensorConfig(m, ThesisSensorConfigs()[0]);  // pos/pos
  EXPECT_NEAR(a.norm_mm, 2597.07, 0.01);
  const KalmanComparison d = CompareSensorConfig(m, ThesisSensorConfigs()[3]);  // pos+F/pos+F
  EXPECT_NEAR(d.norm_mm, 11.9322, 1e-4);
  // The position variance: below the encoder quantum's d^2/12 = (3e-5 m)^2 / 12
  // (the filter does better than one reading), far above (3e-8 m)^2.
  EXPECT_LT(a.p_post(0, 0), 3e-5 * 3e-5 / 12.0);
  EXPECT_GT(a.p_post(0, 0), 1e-15);
  // The norm of P+ in mm units from the SI matrix.
  Eigen::Matrix<double, 6, 6> mm = a.p_post;
  const double f[6] = {1e3, 1e3, 1.0, 1e3, 1e3, 1.0};
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) mm(i, j) *= f[i] * f[j];
  }
  EXPECT_NEAR(Eigen::JacobiSVD<Eigen::MatrixXd>(mm).singularValues()(0), a.norm_mm, 1e-9 * a.norm_mm);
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
