#include "rtwin/haptics/lem_from_fem.h"

#include <cmath>

#include "rtwin/haptics/lem.h"

namespace rtw::haptics {
namespace {

using Mat8 = Eigen::Matrix<double, 8, 8>;

LemFit Evaluate(const Mat8& R, const Mat8& E, const Mat8& G, double ke, double kd) {
  LemFit f;
  f.k_edge = ke;
  f.k_diag = kd;
  const Mat8 diff = R - (ke * E + kd * G);
  f.rel_error_fro = diff.norm() / R.norm();
  Eigen::JacobiSVD<Mat8> sd(diff), sr(R);
  f.rel_error_2 = sd.singularValues()(0) / sr.singularValues()(0);
  return f;
}

int ZeroModes(const Mat8& K) {
  Eigen::SelfAdjointEigenSolver<Mat8> es(K);
  const double tol = 1e-9 * es.eigenvalues().cwiseAbs().maxCoeff();
  int n = 0;
  for (int i = 0; i < 8; ++i) n += std::abs(es.eigenvalues()(i)) < tol;
  return n;
}

}  // namespace

Mat8 LemSquareStiffness(double k_edge, double k_diag) {
  LemElement e;
  e.k_edge = k_edge;
  e.k_diag = k_diag;
  const LemMesh m = GridMesh2D(1, 1, 1.0, 1.0, 1.0, e);
  // GridMesh2D numbers (0,0), (1,0), (0,1), (1,1); reorder counter-clockwise.
  const Eigen::MatrixXd K = TangentStiffness(m, m.RestVector());
  const int order[4] = {0, 1, 3, 2};
  Mat8 out;
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b) out.block<2, 2>(2 * a, 2 * b) = K.block(2 * order[a], 2 * order[b], 2, 2);
  return out;
}

LemFromFem FitLemToFem(double young, double poisson, Plane plane) {
  LemFromFem r;
  r.young = young;
  r.poisson = poisson;
  r.plane = plane;
  const Eigen::Matrix3d D = ElasticityMatrix(young, poisson, plane);  // validates
  r.mu = D(2, 2);
  r.lambda = D(0, 1);
  Eigen::Matrix<double, 2, 4> X;
  X << 0, 1, 1, 0, 0, 0, 1, 1;
  r.fem = Quad4Stiffness(X, D, 1.0);
  r.lem_edge = LemSquareStiffness(1, 0);
  r.lem_diag = LemSquareStiffness(0, 1);

  // Block fit: off-diagonal blocks of edge pairs fix k_edge, of diagonal pairs k_diag.
  double ne = 0, de = 0, nd = 0, dd = 0;
  for (int a = 0; a < 4; ++a) {
    for (int b = 0; b < 4; ++b) {
      if (a == b) continue;
      const bool diagonal = (a + 2) % 4 == b;
      const Eigen::Matrix2d Rab = r.fem.block<2, 2>(2 * a, 2 * b);
      const Eigen::Matrix2d U = (diagonal ? r.lem_diag : r.lem_edge).block<2, 2>(2 * a, 2 * b);
      (diagonal ? nd : ne) += (Rab.array() * U.array()).sum();
      (diagonal ? dd : de) += U.squaredNorm();
    }
  }
  r.block = Evaluate(r.fem, r.lem_edge, r.lem_diag, ne / de, nd / dd);
  r.k_edge_closed = r.lambda / 3 + r.mu / 2;
  r.k_diag_closed = 5 * r.lambda / 12 + 3 * r.mu / 4;

  // Whole-matrix least squares in the two constants.
  Eigen::Matrix<double, 64, 2> A;
  A.col(0) = Eigen::Map<const Eigen::Matrix<double, 64, 1>>(r.lem_edge.data());
  A.col(1) = Eigen::Map<const Eigen::Matrix<double, 64, 1>>(r.lem_diag.data());
  const Eigen::Matrix<double, 64, 1> y = Eigen::Map<const Eigen::Matrix<double, 64, 1>>(r.fem.data());
  const Eigen::Vector2d k = A.colPivHouseholderQr().solve(y);
  r.full = Evaluate(r.fem, r.lem_edge, r.lem_diag, k(0), k(1));
  r.fem_zero_modes = ZeroModes(r.fem);
  r.lem_zero_modes = ZeroModes(r.block.k_edge * r.lem_edge + r.block.k_diag * r.lem_diag);
  return r;
}

}  // namespace rtw::haptics
