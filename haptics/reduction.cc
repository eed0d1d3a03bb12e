#include "haptics/reduction.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "control/balanced_truncation.h"
#include "control/norms.h"
#include "control/state_space.h"

namespace rtw::haptics {
namespace {

control::StateSpace Proper(const TissueLti& g) { return control::StateSpace(g.A, g.B, g.C, g.D); }

}  // namespace

double HinfError(const TissueLti& a, const TissueLti& b) {
  if (a.E.rows() != b.E.rows() || a.E.cols() != b.E.cols() ||
      (a.E - b.E).norm() > 1e-9 * std::max(1.0, a.E.norm())) {
    return std::numeric_limits<double>::infinity();
  }
  return control::HinfNorm(control::Difference(Proper(a), Proper(b))).norm;
}

Reduction ReduceBalanced(const TissueLti& full, int order, double rel_tol) {
  if (order < 0 || order > full.states()) {
    throw std::invalid_argument("order: must be in [0, " + std::to_string(full.states()) + "]");
  }
  const control::StateSpace g = Proper(full);
  Reduction r;
  r.hinf_full = control::HinfNorm(g).norm;
  const auto t0 = std::chrono::steady_clock::now();
  const control::GramianFactors f = control::ComputeGramianFactors(g);
  Eigen::BDCSVD<Eigen::MatrixXd> svd(f.lo.transpose() * f.lc, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd s = svd.singularValues();
  if (order == 0) {  // smallest order meeting the bound
    double tail = 2 * s.sum();
    order = 0;
    while (order < s.size() && tail > rel_tol * r.hinf_full) tail -= 2 * s(order++);
    order = std::max(order, 1);
  }
  const control::BalancedTruncationResult bt = control::BalancedTruncation(g, order);
  r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.hsv.assign(bt.hankel_singular_values.data(), bt.hankel_singular_values.data() + bt.hankel_singular_values.size());
  r.error_bound = bt.error_bound;
  r.reduced.A = bt.reduced.A;
  r.reduced.B = bt.reduced.B;
  r.reduced.C = bt.reduced.C;
  r.reduced.D = bt.reduced.D;
  r.reduced.E = full.E;
  const int k = bt.reduced.states();
  r.projection = s.head(k).cwiseSqrt().cwiseInverse().asDiagonal() * svd.matrixU().leftCols(k).transpose() *
                 f.lo.transpose();
  r.shapes = f.lc * svd.matrixV().leftCols(k) * s.head(k).cwiseSqrt().cwiseInverse().asDiagonal();
  r.hinf_error = HinfError(full, r.reduced);
  return r;
}

}  // namespace rtw::haptics
