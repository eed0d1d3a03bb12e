#include "control/norms.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "control/lyapunov.h"

namespace rtw::control {

HinfResult HinfNorm(const StateSpace& g, const HinfOptions& opt) {
  if (g.discrete()) throw std::invalid_argument("HinfNorm: continuous-time systems only");
  HinfResult r;
  const double inf = std::numeric_limits<double>::infinity();
  const int n = g.states();
  const double sigma_d = g.D.size() == 0 ? 0.0 : Eigen::JacobiSVD<Eigen::MatrixXd>(g.D).singularValues()(0);
  if (n == 0) {
    r.norm = sigma_d;
    r.peak_frequency = 0.0;
    return r;
  }
  const Eigen::VectorXcd poles = Poles(g);
  for (const auto& p : poles) {
    if (!(p.real() < 0.0)) {
      r.norm = inf;
      r.peak_frequency = std::abs(p.imag());
      return r;
    }
  }
  const FrequencyResponse fr(g);
  // Initial lower bound: w = 0, w -> inf, and the frequencies of the poles
  // (Bruinsma-Steinbuch: the pole with the largest |Im/Re| / |p| first).
  double lb = sigma_d, w_peak = inf;
  auto probe = [&](double w) {
    const double s = fr.MaxSingularValue(w);
    if (s > lb) {
      lb = s;
      w_peak = w;
    }
  };
  probe(0.0);
  std::vector<std::pair<double, double>> cand;  // (score, |p|)
  for (const auto& p : poles) {
    if (p.imag() < 0.0) continue;
    cand.push_back({std::abs(p.imag() / p.real()) / std::max(std::abs(p), 1e-300), std::abs(p)});
  }
  std::sort(cand.begin(), cand.end(), [](auto& a, auto& b) { return a.first > b.first; });
  const size_t probes = std::min<size_t>(cand.size(), 30);
  for (size_t i = 0; i < probes; ++i) probe(cand[i].second);
  if (lb == 0.0) {
    probe(1.0);
    for (const auto& p : poles) probe(std::abs(p) + 1.0);
  }
  if (lb == 0.0) {
    // A rational G that vanishes at all these points is zero.
    r.norm = 0.0;
    r.peak_frequency = 0.0;
    return r;
  }
  const Eigen::MatrixXd& A = g.A;
  const Eigen::MatrixXd& B = g.B;
  const Eigen::MatrixXd& C = g.C;
  const Eigen::MatrixXd& D = g.D;
  const int m = g.inputs();
  for (r.iterations = 1; r.iterations <= opt.max_iterations; ++r.iterations) {
    const double gamma = (1.0 + 2.0 * opt.tolerance) * lb;
    // Hamiltonian (Zhou-Doyle-Glover, Lemma 4.7), R = gamma^2 I - D'D.
    const Eigen::MatrixXd R = gamma * gamma * Eigen::MatrixXd::Identity(m, m) - D.transpose() * D;
    const Eigen::LLT<Eigen::MatrixXd> rl(R);
    const Eigen::MatrixXd rinv_dtc = rl.solve(D.transpose() * C);
    const Eigen::MatrixXd rinv_bt = rl.solve(B.transpose());
    const Eigen::MatrixXd a11 = A + B * rinv_dtc;
    Eigen::MatrixXd h(2 * n, 2 * n);
    h.topLeftCorner(n, n) = a11;
    h.topRightCorner(n, n) = B * rinv_bt;
    h.bottomLeftCorner(n, n) =
        -(C.transpose() * C + C.transpose() * D * rl.solve(D.transpose() * C));
    h.bottomRightCorner(n, n) = -a11.transpose();
    const Eigen::VectorXcd ev = Eigenvalues(h);
    std::vector<double> ws;
    for (const auto& e : ev) {
      if (e.imag() >= 0.0 && std::abs(e.real()) <= opt.imaginary_tolerance * std::max(1.0, std::abs(e))) {
        ws.push_back(e.imag());
      }
    }
    if (ws.empty()) break;
    std::sort(ws.begin(), ws.end());
    // Candidates and midpoints between consecutive ones.
    for (size_t i = 0; i < ws.size(); ++i) {
      probe(ws[i]);
      if (i + 1 < ws.size()) {
        const double mid = (ws[i] > 0.0) ? std::sqrt(ws[i] * ws[i + 1]) : 0.5 * (ws[i] + ws[i + 1]);
        probe(mid);
        probe(0.5 * (ws[i] + ws[i + 1]));
      }
    }
    if (lb <= gamma * (1.0 + opt.tolerance)) break;  // no midpoint above gamma: the bound stalls
  }
  r.norm = lb;
  r.peak_frequency = w_peak;
  return r;
}

double H2Norm(const StateSpace& g) {
  const double inf = std::numeric_limits<double>::infinity();
  if (g.states() == 0) {
    return g.discrete() ? g.D.norm() : (g.D.isZero(0.0) ? 0.0 : inf);
  }
  if (!IsStable(g)) return inf;
  if (g.discrete()) {
    const Eigen::MatrixXd p = DiscreteLyapunov(g.A, g.B * g.B.transpose());
    return std::sqrt(std::max(0.0, (g.C * p * g.C.transpose() + g.D * g.D.transpose()).trace()));
  }
  if (!g.D.isZero(0.0)) return inf;
  const Eigen::MatrixXd p = ContinuousLyapunov(g.A, g.B * g.B.transpose());
  return std::sqrt(std::max(0.0, (g.C * p * g.C.transpose()).trace()));
}

}  // namespace rtw::control
