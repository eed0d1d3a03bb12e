#include "rtwin/haptics/linear_model.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <fmt/format.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "rtwin/control/state_space.h"
#include "rtwin/haptics/lem_from_fem.h"
#include "rtwin/src/base/errors.h"

namespace rtw::haptics {

namespace {

struct Partition {
  std::vector<int> free, input;  // dof ids
};

Partition Split(int dim, const std::vector<bool>& fixed, const std::vector<int>& contact) {
  const int n = static_cast<int>(fixed.size());
  std::vector<bool> is_contact(n, false);
  for (int c : contact) {
    if (c < 0 || c >= n) throw std::invalid_argument("contact node " + std::to_string(c) + " out of range");
    if (fixed[c]) throw std::invalid_argument("contact node " + std::to_string(c) + " is fixed");
    if (is_contact[c]) throw std::invalid_argument("contact node " + std::to_string(c) + " given twice");
    is_contact[c] = true;
  }
  Partition p;
  for (int c : contact)
    for (int a = 0; a < dim; ++a) p.input.push_back(dim * c + a);
  for (int i = 0; i < n; ++i) {
    if (fixed[i] || is_contact[i]) continue;
    for (int a = 0; a < dim; ++a) p.free.push_back(dim * i + a);
  }
  return p;
}

Eigen::MatrixXd Sub(const Eigen::MatrixXd& M, const std::vector<int>& r, const std::vector<int>& c) {
  Eigen::MatrixXd S(r.size(), c.size());
  for (size_t i = 0; i < r.size(); ++i)
    for (size_t j = 0; j < c.size(); ++j) S(i, j) = M(r[i], c[j]);
  return S;
}

}  // namespace

TissueLti LinearModelFromMatrices(int dim, const Eigen::MatrixXd& K, const Eigen::MatrixXd& Cm,
                                  const Eigen::VectorXd& mass, const std::vector<bool>& fixed,
                                  const std::vector<int>& contact) {
  const Partition p = Split(dim, fixed, contact);
  const int nq = static_cast<int>(p.free.size()), m = static_cast<int>(p.input.size());
  Eigen::VectorXd minv(nq);
  for (int a = 0; a < nq; ++a) {
    const double mi = mass(p.free[a] / dim);
    if (!(mi > 0)) throw std::invalid_argument("free node " + std::to_string(p.free[a] / dim) + " has no mass");
    minv(a) = 1.0 / mi;
  }
  const Eigen::MatrixXd Kff = Sub(K, p.free, p.free), Kfi = Sub(K, p.free, p.input),
                        Kif = Sub(K, p.input, p.free), Kii = Sub(K, p.input, p.input);
  const Eigen::MatrixXd Cff = Sub(Cm, p.free, p.free), Cfi = Sub(Cm, p.free, p.input),
                        Cif = Sub(Cm, p.input, p.free), Cii = Sub(Cm, p.input, p.input);
  const Eigen::MatrixXd MiCfi = minv.asDiagonal() * Cfi;
  TissueLti g;
  g.A = Eigen::MatrixXd::Zero(2 * nq, 2 * nq);
  g.A.topRightCorner(nq, nq).setIdentity();
  g.A.bottomLeftCorner(nq, nq) = -(minv.asDiagonal() * Kff);
  g.A.bottomRightCorner(nq, nq) = -(minv.asDiagonal() * Cff);
  g.B.resize(2 * nq, m);
  g.B.topRows(nq) = -MiCfi;
  g.B.bottomRows(nq) = minv.asDiagonal() * (Cff * MiCfi - Kfi);
  g.C.resize(m, 2 * nq);
  g.C.leftCols(nq) = -Kif;
  g.C.rightCols(nq) = -Cif;
  g.D = Cif * MiCfi - Kii;
  g.E = -Cii;
  g.mass = minv.cwiseInverse();
  for (int a = 0; a < nq; ++a) {
    g.state_node.push_back(p.free[a] / dim);
    g.state_axis.push_back(p.free[a] % dim);
  }
  return g;
}

TissueLti LinearizeLem(const LemMesh& mesh, const Eigen::VectorXd& x0, const std::vector<int>& contact) {
  return LinearModelFromMatrices(mesh.dim, TangentStiffness(mesh, x0), DampingMatrix(mesh, x0),
                                 mesh.mass, mesh.fixed, contact);
}

std::vector<Eigen::MatrixXcd> FrequencyResponse(const TissueLti& g, const std::vector<double>& w) {
  std::vector<Eigen::MatrixXcd> out;
  const std::complex<double> j(0, 1);
  const Eigen::MatrixXcd E = g.E.cast<std::complex<double>>();
  if (g.states() == 0) {
    for (double wi : w) out.push_back(g.D.cast<std::complex<double>>() + j * wi * E);
    return out;
  }
  // rtw::control: one Hessenberg reduction, then O(n^2) per frequency.
  const control::FrequencyResponse fr(control::StateSpace(g.A, g.B, g.C, g.D));
  for (double wi : w) out.push_back(fr.AtFrequency(wi) + j * wi * E);
  return out;
}

Eigen::MatrixXcd MeshFrequencyResponse(int dim, const Eigen::MatrixXd& K, const Eigen::MatrixXd& Cm,
                                       const Eigen::VectorXd& mass, const std::vector<bool>& fixed,
                                       const std::vector<int>& contact, double w) {
  const Partition p = Split(dim, fixed, contact);
  const std::complex<double> s(0, w);
  Eigen::VectorXcd m(p.free.size());
  for (size_t a = 0; a < p.free.size(); ++a) m(a) = mass(p.free[a] / dim);
  const Eigen::MatrixXcd Zff = Sub(K, p.free, p.free).cast<std::complex<double>>() +
                               s * Sub(Cm, p.free, p.free).cast<std::complex<double>>() +
                               Eigen::MatrixXcd((s * s * m).asDiagonal());
  const Eigen::MatrixXcd Zfi = Sub(K, p.free, p.input).cast<std::complex<double>>() +
                               s * Sub(Cm, p.free, p.input).cast<std::complex<double>>();
  const Eigen::MatrixXcd Zif = Sub(K, p.input, p.free).cast<std::complex<double>>() +
                               s * Sub(Cm, p.input, p.free).cast<std::complex<double>>();
  const Eigen::MatrixXcd Zii = Sub(K, p.input, p.input).cast<std::complex<double>>() +
                               s * Sub(Cm, p.input, p.input).cast<std::complex<double>>();
  // Free nodes: Zff U = -Zfi X; force on the instrument F = -(Zii X + Zif U).
  return -(Zii - Zif * Zff.partialPivLu().solve(Zfi));
}

Eigen::MatrixXd DcGain(const TissueLti& g) {
  if (g.states() == 0) return g.D;
  return g.D - g.C * g.A.partialPivLu().solve(g.B);
}

DiscreteTissueLti Discretize(const TissueLti& g, double dt) {
  if (!(dt > 0)) throw std::invalid_argument("dt: must be > 0");
  const int n = g.states(), m = g.inputs();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + m, n + m);
  aug.topLeftCorner(n, n) = g.A * dt;
  aug.topRightCorner(n, m) = g.B * dt;
  const Eigen::MatrixXd e = aug.exp();
  return {e.topLeftCorner(n, n), e.topRightCorner(n, m), g.C, g.D, g.E, dt};
}

Eigen::VectorXd StepDiscrete(const DiscreteTissueLti& g, const Eigen::VectorXd& u,
                             const Eigen::VectorXd& u_prev, Eigen::VectorXd* z) {
  Eigen::VectorXd y = g.D * u + g.E * ((u - u_prev) / g.dt);
  if (z->size() > 0) {
    y += g.C * *z;
    *z = g.Ad * *z + g.Bd * u;
  }
  return y;
}

void ValidateSlabOptions(const SlabOptions& o) {
  auto req = [](bool ok, const char* what) {
    if (!ok) ThrowAsOptionError(what);
  };
  req(o.nx >= 2 && o.nx <= 200, "nx: must be in [2, 200]");
  req(o.ny >= 1 && o.ny <= 200, "ny: must be in [1, 200]");
  // Ranges of a tissue specimen (docs/haptics.md): beyond them the slab's
  // modes leave what its linearisation and reduction resolve in double
  // precision (a 1e6 m slab failed in a Lyapunov solve, a 1e300 Pa one
  // overflowed its state space; neither message named the option).
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  auto text = [](const char* field, double lo, double hi, const char* unit, double v) {
    return fmt::format("{}: must be in [{:g}, {:g}] {} (got {:g})", field, lo, hi, unit, v);
  };
  req(in(o.width_m, 1e-3, 1.0), text("width_m", 1e-3, 1.0, "m", o.width_m).c_str());
  req(in(o.thickness_m, 1e-4, 1.0), text("thickness_m", 1e-4, 1.0, "m", o.thickness_m).c_str());
  req(in(o.density, 1.0, 1e5), text("density", 1.0, 1e5, "kg/m^3", o.density).c_str());
  req(in(o.damping_time_s, 0.0, 1.0), text("damping_time_s", 0.0, 1.0, "s", o.damping_time_s).c_str());
  ValidateMaterial(o.young_pa, o.poisson, o.plane);
  req(in(o.young_pa, 1.0, 1e9), text("young_pa", 1.0, 1e9, "Pa", o.young_pa).c_str());
}

Slab MakeSlab(const SlabOptions& o) {
  ValidateSlabOptions(o);
  const LemFromFem fit = FitLemToFem(o.young_pa, o.poisson, o.plane);
  LemElement e;
  e.k_edge = fit.block.k_edge * o.thickness_m;
  e.k_diag = fit.block.k_diag * o.thickness_m;
  e.b_edge = o.damping_time_s * e.k_edge;
  e.b_diag = o.damping_time_s * e.k_diag;
  const double h = o.width_m / o.nx;
  Slab s;
  s.options = o;
  s.mesh = GridMesh2D(o.nx, o.ny, h, o.thickness_m, o.density, e);
  for (int j = 0; j <= o.ny; ++j) {
    for (int i = 0; i <= o.nx; ++i) {
      if (j == 0 || i == 0 || i == o.nx) s.mesh.fixed[i + (o.nx + 1) * j] = true;
    }
  }
  s.contact = o.nx / 2 + (o.nx + 1) * o.ny;
  return s;
}

LemMesh Chain(int masses, double m, double k, double b) {
  if (masses < 1 || !(m > 0) || !(k > 0) || !(b >= 0)) {
    throw std::invalid_argument("Chain: masses >= 1, m > 0, k > 0, b >= 0");
  }
  LemMesh c;
  c.dim = 1;
  const int n = masses + 2;
  c.rest.resize(1, n);
  for (int i = 0; i < n; ++i) c.rest(0, i) = i;
  c.mass = Eigen::VectorXd::Constant(n, m);
  c.fixed.assign(n, false);
  c.fixed[n - 1] = true;
  for (int i = 0; i + 1 < n; ++i) c.springs.push_back({i, i + 1, k, b, 1.0});
  return c;
}

}  // namespace rtw::haptics
