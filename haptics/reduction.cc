#include "rtwin/haptics/reduction.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>


#include "rtwin/control/balanced_truncation.h"
#include "rtwin/control/lyapunov.h"
#include "rtwin/control/norms.h"
#include "rtwin/control/state_space.h"
#include "rtwin/src/base/cpu_clock.h"

namespace rtw::haptics {
namespace {

control::StateSpace Proper(const TissueLti& g) { return control::StateSpace(g.A, g.B, g.C, g.D); }

// Modal coordinates of a mesh model with Rayleigh damping. The states are
// z = [q; w] with A = [0 I; -M^-1 K, -M^-1 C]; when M^-1 C = alpha I +
// beta M^-1 K the modes of K~ = M^-1/2 K M^-1/2 = Phi L Phi' decouple it
// into 2x2 blocks [0 1; -l, -alpha - beta l], each brought to standard real
// Schur form by a rotation Q_i. z = X zm; returns false (and the caller
// takes the general path) when the model has another structure.
struct Modal {
  control::StateSpace g;  // A block diagonal in real Schur form
  Eigen::MatrixXd x, xinv;
};

bool ModalForm(const TissueLti& full, Modal* out) {
  const int n = full.states(), nq = n / 2;
  if (n == 0 || n % 2 != 0 || full.mass.size() != nq || !(full.mass.array() > 0).all()) return false;
  const Eigen::MatrixXd& A = full.A;
  const double scale = A.cwiseAbs().maxCoeff();
  const double tol = 1e-12 * scale;
  if (A.topLeftCorner(nq, nq).cwiseAbs().maxCoeff() > 0.0) return false;
  if ((A.topRightCorner(nq, nq) - Eigen::MatrixXd::Identity(nq, nq)).cwiseAbs().maxCoeff() > 0.0) return false;
  const Eigen::MatrixXd a21 = A.bottomLeftCorner(nq, nq), a22 = A.bottomRightCorner(nq, nq);
  // Least-squares fit a22 = p I + r a21, then require it to be exact.
  Eigen::Matrix2d nm;
  nm << nq, a21.trace(), a21.trace(), a21.squaredNorm();
  const Eigen::Vector2d pr = nm.ldlt().solve(Eigen::Vector2d(a22.trace(), (a21.array() * a22.array()).sum()));
  Eigen::MatrixXd res = a22 - pr(1) * a21;
  res.diagonal().array() -= pr(0);
  if (!pr.allFinite() || res.cwiseAbs().maxCoeff() > tol) return false;
  const Eigen::VectorXd mh = full.mass.cwiseSqrt();
  const Eigen::MatrixXd kt = -(mh.asDiagonal() * a21 * mh.cwiseInverse().asDiagonal());  // M^-1/2 K M^-1/2
  if ((kt - kt.transpose()).cwiseAbs().maxCoeff() > 1e-12 * kt.cwiseAbs().maxCoeff()) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (kt + kt.transpose()));
  if (es.info() != Eigen::Success) return false;
  const Eigen::MatrixXd s = mh.cwiseInverse().asDiagonal() * es.eigenvectors();  // q = S eta
  const Eigen::MatrixXd sinv = es.eigenvectors().transpose() * mh.asDiagonal();  // eta = S^-1 q
  Eigen::MatrixXd am = Eigen::MatrixXd::Zero(n, n);
  out->x = Eigen::MatrixXd::Zero(n, n);
  out->xinv = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < nq; ++i) {
    const double l = es.eigenvalues()(i);
    Eigen::Matrix2d blk, t, q;
    blk << 0, 1, -l, pr(0) - pr(1) * l;
    control::RealSchur2x2(blk, &t, &q);
    am.block<2, 2>(2 * i, 2 * i) = t;
    // [eta_i; xi_i] = Q_i zm_i; z_q = S eta, z_w = S xi.
    for (int c = 0; c < 2; ++c) {
      out->x.col(2 * i + c).head(nq) = s.col(i) * q(0, c);
      out->x.col(2 * i + c).tail(nq) = s.col(i) * q(1, c);
      out->xinv.row(2 * i + c).head(nq) = sinv.row(i) * q(0, c);
      out->xinv.row(2 * i + c).tail(nq) = sinv.row(i) * q(1, c);
    }
  }
  out->g = control::StateSpace(am, out->xinv * full.B, full.C * out->x, full.D);
  return true;
}

}  // namespace

double HinfError(const TissueLti& a, const TissueLti& b) {
  if (a.E.rows() != b.E.rows() || a.E.cols() != b.E.cols() ||
      (a.E - b.E).norm() > 1e-9 * std::max(1.0, a.E.norm())) {
    return std::numeric_limits<double>::infinity();
  }
  return control::HinfNorm(control::Difference(Proper(a), Proper(b))).norm;
}

Reduction ReduceBalanced(const TissueLti& full, int order, double rel_tol, bool allow_modal) {
  if (order < 0 || order > full.states()) {
    throw std::invalid_argument("order: must be in [0, " + std::to_string(full.states()) + "]");
  }
  const control::StateSpace g = Proper(full);
  Reduction r;
  // Rayleigh damping: the norms, too, in modal coordinates, where A is block
  // diagonal (poles and each frequency-response probe O(n), not O(n^3) and
  // O(n^2)); a similarity leaves ||G||inf unchanged.
  // The modal form belongs to the timed truncation, as before.
  const auto m0 = std::chrono::steady_clock::now();
  const double mc0 = ThreadCpuSeconds();
  Modal modal;
  const bool use_modal = allow_modal && ModalForm(full, &modal);
  const double modal_wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - m0).count();
  const double modal_cpu = ThreadCpuSeconds() - mc0;
  r.hinf_full = control::HinfNorm(use_modal ? modal.g : g).norm;
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = ThreadCpuSeconds();
  // One balancing: the order is chosen from its HSVs.
  const auto choose = [&](const Eigen::VectorXd& s) {
    if (order > 0) return order;
    double tail = 2 * s.sum();  // smallest order meeting the bound
    int k = 0;
    while (k < s.size() && tail > rel_tol * r.hinf_full) tail -= 2 * s(k++);
    return std::max(k, 1);
  };
  control::BalancedTruncationResult bt;
  if (use_modal) {
    // Rayleigh damping: no Schur decomposition, O(n^2) gramians.
    bt = control::BalancedTruncationSchur(modal.g, choose);
    bt.left = bt.left * modal.xinv;
    bt.right = modal.x * bt.right;
    r.modal = true;
  } else {
    bt = control::BalancedTruncation(g, choose);
  }
  r.wall_time_s = modal_wall + std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.cpu_time_s = modal_cpu + ThreadCpuSeconds() - c0;
  r.hsv.assign(bt.hankel_singular_values.data(), bt.hankel_singular_values.data() + bt.hankel_singular_values.size());
  r.error_bound = bt.error_bound;
  r.reduced.A = bt.reduced.A;
  r.reduced.B = bt.reduced.B;
  r.reduced.C = bt.reduced.C;
  r.reduced.D = bt.reduced.D;
  r.reduced.E = full.E;
  r.projection = bt.left;
  r.shapes = bt.right;
  // E is the same in both: the error of the proper parts, block diagonal
  // [modal A, Ar] in modal coordinates.
  r.hinf_error = use_modal ? control::HinfNorm(control::Difference(modal.g, Proper(r.reduced))).norm
                           : HinfError(full, r.reduced);
  return r;
}

}  // namespace rtw::haptics
