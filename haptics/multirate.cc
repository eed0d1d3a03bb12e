#include "rtwin/haptics/multirate.h"

#include <chrono>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "rtwin/haptics/paradigms.h"
#include "rtwin/src/base/errors.h"

namespace rtw::haptics {


LemState RestState(const LemMesh& mesh) {
  return {mesh.RestVector(), Eigen::VectorXd::Zero(mesh.num_dofs())};
}

Eigen::VectorXd ContactForce(const LemMesh& mesh, int contact, const LemState& s) {
  // Only the springs at the contact node matter.
  Eigen::VectorXd f = Eigen::VectorXd::Zero(mesh.dim);
  for (const Spring& sp : mesh.springs) {
    if (sp.i != contact && sp.j != contact) continue;
    Eigen::VectorXd e = s.x.segment(mesh.dim * sp.j, mesh.dim) - s.x.segment(mesh.dim * sp.i, mesh.dim);
    const double len = e.norm();
    e /= len;
    const double rate = e.dot(s.v.segment(mesh.dim * sp.j, mesh.dim) - s.v.segment(mesh.dim * sp.i, mesh.dim));
    const Eigen::VectorXd fi = (sp.k * (len - sp.rest) + sp.b * rate) * e;
    f += sp.i == contact ? fi : Eigen::VectorXd(-fi);
  }
  return f;
}

namespace {

// The step with fixed-size node blocks (no allocation per spring).
template <int Dim>
Eigen::VectorXd StepLemFixed(const LemMesh& mesh, int contact, const Eigen::VectorXd& p_contact, double h,
                             LemState* s) {
  using Vec = Eigen::Matrix<double, Dim, 1>;
  using Mat = Eigen::Matrix<double, Dim, Dim>;
  const int n = mesh.num_nodes();
  // dof -> free index (>= 0), or -1 fixed, -2 contact.
  std::vector<int> idx(Dim * n);
  int nf = 0;
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < Dim; ++a) idx[Dim * i + a] = mesh.fixed[i] ? -1 : (i == contact ? -2 : nf++);
  const Vec dxc = p_contact - s->x.template segment<Dim>(Dim * contact);
  const Vec vc_new = dxc / h;
  const Vec dvc = vc_new - s->v.template segment<Dim>(Dim * contact);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(nf);
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(mesh.springs.size() * 4 * Dim * Dim + nf);
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < Dim; ++a)
      if (idx[Dim * i + a] >= 0) trip.emplace_back(idx[Dim * i + a], idx[Dim * i + a], mesh.mass(i));
  for (const Spring& sp : mesh.springs) {
    Vec e = s->x.template segment<Dim>(Dim * sp.j) - s->x.template segment<Dim>(Dim * sp.i);
    const double len = e.norm();
    e /= len;
    const Vec vi = s->v.template segment<Dim>(Dim * sp.i), vj = s->v.template segment<Dim>(Dim * sp.j);
    const Vec fi = (sp.k * (len - sp.rest) + sp.b * e.dot(vj - vi)) * e;
    const double r = sp.rest / len;
    const Mat eet = e * e.transpose();
    const Mat Kb = sp.k * ((1 - r) * Mat::Identity() + r * eet);
    const Mat Cb = sp.b * eet;
    const Mat Sb = h * Cb + h * h * Kb;  // block of M + h C + h^2 K
    // K_ii += Kb, K_jj += Kb, K_ij -= Kb, K_ji -= Kb (same for C, S).
    const int nodes[2] = {sp.i, sp.j};
    for (int p = 0; p < 2; ++p) {
      const int a = nodes[p];
      for (int r1 = 0; r1 < Dim; ++r1) {
        const int row = idx[Dim * a + r1];
        if (row < 0) continue;
        rhs(row) += h * (p == 0 ? fi(r1) : -fi(r1));
        for (int q = 0; q < 2; ++q) {
          const int c = nodes[q];
          const double sign = p == q ? 1.0 : -1.0;
          for (int c1 = 0; c1 < Dim; ++c1) {
            const int col = idx[Dim * c + c1];
            if (col >= 0) {
              trip.emplace_back(row, col, sign * Sb(r1, c1));
              rhs(row) -= h * h * sign * Kb(r1, c1) * s->v(Dim * c + c1);
            } else if (col == -2) {
              rhs(row) -= h * sign * (Kb(r1, c1) * dxc(c1) + Cb(r1, c1) * dvc(c1));
            }
          }
        }
      }
    }
  }
  Eigen::SparseMatrix<double> S(nf, nf);
  S.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(S);
  if (ldlt.info() != Eigen::Success) throw std::runtime_error("StepLem: factorisation failed");
  const Eigen::VectorXd dv = ldlt.solve(rhs);
  for (int d = 0; d < Dim * n; ++d) {
    if (idx[d] >= 0) {
      s->v(d) += dv(idx[d]);
      s->x(d) += h * s->v(d);
    }
  }
  s->x.template segment<Dim>(Dim * contact) = p_contact;
  s->v.template segment<Dim>(Dim * contact) = vc_new;
  return ContactForce(mesh, contact, *s);
}

}  // namespace

Eigen::VectorXd StepLem(const LemMesh& mesh, int contact, const Eigen::VectorXd& p_contact, double h,
                        LemState* s) {
  if (p_contact.size() != mesh.dim) throw std::invalid_argument("StepLem: contact position of the wrong size");
  switch (mesh.dim) {
    case 1: return StepLemFixed<1>(mesh, contact, p_contact, h, s);
    case 2: return StepLemFixed<2>(mesh, contact, p_contact, h, s);
    case 3: return StepLemFixed<3>(mesh, contact, p_contact, h, s);
  }
  throw std::invalid_argument("StepLem: dim must be 1, 2 or 3");
}

MultirateParadigm ParseMultirateParadigm(const std::string& s) {
  if (s == "zoh") return MultirateParadigm::kZoh;
  if (s == "lpf") return MultirateParadigm::kLpf;
  if (s == "local") return MultirateParadigm::kLocal;
  if (s == "reduced") return MultirateParadigm::kReduced;
  throw std::invalid_argument("paradigm: '" + s + "' is not one of zoh, lpf, local, reduced");
}

std::string ToString(MultirateParadigm p) {
  switch (p) {
    case MultirateParadigm::kZoh: return "zoh";
    case MultirateParadigm::kLpf: return "lpf";
    case MultirateParadigm::kLocal: return "local";
    case MultirateParadigm::kReduced: return "reduced";
  }
  return "?";
}

void ValidateMultirateOptions(const MultirateOptions& o) {
  auto req = [](bool ok, const char* what) {
    if (!ok) ThrowAsOptionError(what);
  };
  // Traces of duration x haptic rate samples are kept per paradigm: bounded.
  req(std::isfinite(o.haptic_rate_hz) && o.haptic_rate_hz > 0 && o.haptic_rate_hz <= 10000,
      "haptic_rate_hz: must be in (0, 10000] Hz");
  req(std::isfinite(o.model_rate_hz) && o.model_rate_hz > 0 && o.model_rate_hz <= o.haptic_rate_hz,
      "model_rate_hz: must be in (0, haptic rate]");
  req(std::isfinite(o.depth_m) && std::isfinite(o.amplitude_m) && o.amplitude_m >= 0 && o.depth_m > o.amplitude_m,
      "amplitude_m: the indentation must keep contact (depth > amplitude >= 0)");
  req(std::isfinite(o.frequency_hz) && o.frequency_hz > 0, "frequency_hz: must be > 0");
  // A wiggle wider than the thesis slab (0.1 m) leaves any pad the loop models.
  req(std::isfinite(o.tangential_m) && std::abs(o.tangential_m) <= 0.1, "tangential_m: must be in [-0.1, 0.1] m");
  req(std::isfinite(o.duration_s) && o.duration_s * o.model_rate_hz >= 2, "duration_s: must cover two model updates");
  req(o.duration_s <= 600 && o.duration_s * o.haptic_rate_hz <= 1e6,
      "duration_s: must be at most 600 s and duration x haptic rate at most 1e6 samples");
  req(o.paradigm != MultirateParadigm::kReduced || o.reduced != nullptr, "reduced: no reduced model given");
  req(std::abs(o.normal.norm() - 1) < 1e-9, "normal: must be a unit vector");
}

MultirateRun RunMultirate(const LemMesh& mesh, int contact, const MultirateOptions& o,
                          const std::function<void(int, int)>& progress) {
  ValidateMultirateOptions(o);
  if (mesh.dim != 2) throw std::invalid_argument("RunMultirate: 2-D meshes only");
  using Clock = std::chrono::steady_clock;
  const double dt = 1.0 / o.haptic_rate_hz;
  const int steps = static_cast<int>(std::llround(o.duration_s * o.haptic_rate_hz));
  const int per_update = std::max(1, static_cast<int>(std::llround(o.haptic_rate_hz / o.model_rate_hz)));
  const double H = per_update * dt;
  const Eigen::Vector2d p0 = mesh.rest.col(contact);
  const Eigen::Vector2d tangent(o.normal.y(), -o.normal.x());
  auto position = [&](double t) {
    const double r = t >= 0.25 ? 1.0 : 0.5 - 0.5 * std::cos(std::numbers::pi * t / 0.25);
    const double depth = r * (o.depth_m + o.amplitude_m * std::sin(2 * std::numbers::pi * o.frequency_hz * t));
    const double side = r * o.tangential_m * std::sin(2 * std::numbers::pi * 0.7 * o.frequency_hz * t);
    return Eigen::Vector2d(p0 - depth * o.normal + side * tangent);
  };
  auto clamp = [&](Eigen::Vector2d f) {
    if (o.push_only && f.dot(o.normal) < 0) f.setZero();
    return f;
  };
  MultirateRun run;
  LemState ref = RestState(mesh), slow = RestState(mesh);
  Butterworth2 lpf_n(o.model_rate_hz, o.haptic_rate_hz), lpf_t(o.model_rate_hz, o.haptic_rate_hz);
  DiscreteTissueLti corr;
  Eigen::VectorXd z, u_update(2), du_prev = Eigen::VectorXd::Zero(2);
  Eigen::Vector2d f_model = Eigen::Vector2d::Zero();
  double t_full = 0, t_haptic = 0, t_ref = 0;
  std::vector<double> rn, mn, rt, mt;
  for (int n = 0; n < steps; ++n) {
    const double t = n * dt;
    const Eigen::Vector2d p = position(t);
    auto t0 = Clock::now();
    const Eigen::Vector2d f_ref = n == 0 ? Eigen::Vector2d(ContactForce(mesh, contact, ref))
                                         : Eigen::Vector2d(StepLem(mesh, contact, p, dt, &ref));
    t_ref += std::chrono::duration<double>(Clock::now() - t0).count();
    if (n % per_update == 0) {  // full model update
      t0 = Clock::now();
      f_model = n == 0 ? Eigen::Vector2d(ContactForce(mesh, contact, slow))
                       : Eigen::Vector2d(StepLem(mesh, contact, p, H, &slow));
      if (o.paradigm == MultirateParadigm::kLocal || o.paradigm == MultirateParadigm::kReduced) {
        const TissueLti g = o.paradigm == MultirateParadigm::kLocal
                                ? BuildLocalModel(mesh, slow.x, contact, o.local).lti
                                : *o.reduced;
        corr = Discretize(g, dt);
        run.local_states = g.states();
        z = Eigen::VectorXd::Zero(g.states());
      }
      u_update = p - p0;
      du_prev.setZero();
      ++run.full_updates;
      t_full += std::chrono::duration<double>(Clock::now() - t0).count();
    }
    t0 = Clock::now();
    Eigen::Vector2d f;
    switch (o.paradigm) {
      case MultirateParadigm::kZoh: f = f_model; break;
      case MultirateParadigm::kLpf: f << lpf_t.Step(f_model.x()), lpf_n.Step(f_model.y()); break;
      default: {
        const Eigen::VectorXd du = (p - p0) - u_update;
        f = f_model + StepDiscrete(corr, du, du_prev, &z);
        du_prev = du;
      }
    }
    f = clamp(f);
    t_haptic += std::chrono::duration<double>(Clock::now() - t0).count();
    run.time_s.push_back(t);
    run.position_m.push_back(p - p0);
    run.reference_n.push_back(clamp(f_ref));
    run.multirate_n.push_back(f);
    run.model_n.push_back(f_model);
    rn.push_back(run.reference_n.back().dot(o.normal));
    mn.push_back(f.dot(o.normal));
    rt.push_back(run.reference_n.back().dot(tangent));
    mt.push_back(f.dot(tangent));
    if (progress && (n % 100 == 0 || n + 1 == steps)) progress(n + 1, steps);
  }
  const int max_lag = std::min(steps / 4, static_cast<int>(std::llround(0.5 * o.haptic_rate_hz)));
  run.snr_normal_db = SnrDb(rn, mn);
  run.lag_normal_ms = 1e3 * dt * LagSamples(rn, mn, max_lag);
  run.snr_tangential_db = SnrDb(rt, mt);
  run.lag_tangential_ms = 1e3 * dt * LagSamples(rt, mt, max_lag);
  run.full_update_s = t_full / std::max(1, run.full_updates);
  run.haptic_step_s = t_haptic / steps;
  run.reference_step_s = t_ref / std::max(1, steps - 1);
  return run;
}

}  // namespace rtw::haptics
