// The python-control + slycot oracle (scripts/control_oracle.py, .venv) as a
// child process for the rtw::control tests, and random test systems.
#ifndef RTW_TESTS_CONTROL_ORACLE_H_
#define RTW_TESTS_CONTROL_ORACLE_H_

#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include <Eigen/Dense>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtwin/control/state_space.h"

namespace rtw::control::testing {

inline nlohmann::json ToJson(const Eigen::MatrixXd& m) {
  nlohmann::json j = nlohmann::json::array();
  for (int i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (int k = 0; k < m.cols(); ++k) row.push_back(m(i, k));
    j.push_back(row);
  }
  return j;
}

inline Eigen::MatrixXd FromJson(const nlohmann::json& j) {
  Eigen::MatrixXd m(j.size(), j.empty() ? 0 : j[0].size());
  for (int i = 0; i < m.rows(); ++i) {
    for (int k = 0; k < m.cols(); ++k) m(i, k) = j[i][k].get<double>();
  }
  return m;
}

inline nlohmann::json SystemJson(const StateSpace& g) {
  return {{"A", ToJson(g.A)}, {"B", ToJson(g.B)}, {"C", ToJson(g.C)}, {"D", ToJson(g.D)}};
}

// Runs the oracle on `request`; fails the test (returns null) when it cannot.
inline nlohmann::json RunOracle(const nlohmann::json& request) {
  static int calls = 0;
  const std::string stem = ::testing::TempDir() + "oracle_" + std::to_string(getpid()) + "_" +
                           std::to_string(calls++);
  std::ofstream(stem + ".json") << request.dump();
  const std::string cmd = std::string(RTW_SOURCE_DIR) + "/.venv/bin/python " + RTW_SOURCE_DIR +
                          "/scripts/control_oracle.py " + stem + ".json > " + stem + ".out";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    ADD_FAILURE() << "oracle failed (scripts/install_deps.sh installs python-control and slycot): " << cmd;
    return nullptr;
  }
  std::ifstream in(stem + ".out");
  return nlohmann::json::parse(in);
}

// A random stable system: A = S (-diag(decays) + skew) S^-1-like, seeded.
inline StateSpace RandomStable(int n, int m, int p, unsigned seed, bool with_d = true) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd;
  Eigen::MatrixXd a(n, n), b(n, m), c(p, n), d(p, m);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < n; ++k) a(i, k) = nd(rng);
  // Shift so that the spectral abscissa is -0.5 .. stable.
  Eigen::VectorXcd ev = Eigenvalues(a);
  double abscissa = -1e300;
  for (auto& e : ev) abscissa = std::max(abscissa, e.real());
  a -= (abscissa + 0.5) * Eigen::MatrixXd::Identity(n, n);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < m; ++k) b(i, k) = nd(rng);
  for (int i = 0; i < p; ++i)
    for (int k = 0; k < n; ++k) c(i, k) = nd(rng);
  for (int i = 0; i < p; ++i)
    for (int k = 0; k < m; ++k) d(i, k) = with_d ? 0.3 * nd(rng) : 0.0;
  return StateSpace(a, b, c, d);
}

inline double RelErr(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }
inline double RelErr(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

}  // namespace rtw::control::testing

#endif  // RTW_TESTS_CONTROL_ORACLE_H_
