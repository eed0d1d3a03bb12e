#include "rtwin/experiments/flex_tissue.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "rtwin/control/balanced_truncation.h"
#include "rtwin/control/discrete.h"
#include "rtwin/src/base/cpu_clock.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/twin/flex_grid.h"
#include "rtwin/twin/model.h"

namespace rtw::experiments {

int FlexPadVertices(const FlexPadOptions& o) {
  const int n = o.cells * o.vertices_per_cell + 1;
  return n * n * 3;
}

void CheckFlexPadWork(const FlexPadOptions& o, double duration_s, double rate_hz) {
  const double steps = std::ceil(duration_s * rate_hz);
  const double work = FlexPadVertices(o) * steps;
  if (work > kMaxFlexPadVertexSteps) {
    throw OptionError("duration", fmt::format("{:g} s: the flex pad's {} vertices ({} cells x {} vertices per cell) x "
                                              "{:g} steps at {:g} Hz = {:.3g} vertex-steps, above the limit {:g}; "
                                              "a shorter duration or a smaller pad (cells, vertices_per_cell)",
                                              duration_s, FlexPadVertices(o), o.cells, o.vertices_per_cell, steps,
                                              rate_hz, work, kMaxFlexPadVertexSteps));
  }
}

void ValidateFlexPadOptions(const FlexPadOptions& o) {
  auto req = [](bool ok, const char* field, const std::string& detail) {
    if (!ok) throw OptionError(field, detail);
  };
  req(o.cells >= 2 && o.cells <= kMaxFlexPadCells, "cells",
      fmt::format("must be in [2, {}] (got {})", kMaxFlexPadCells, o.cells));
  req(o.vertices_per_cell >= 1 && o.vertices_per_cell <= 8, "vertices_per_cell",
      fmt::format("must be in [1, 8] (got {})", o.vertices_per_cell));
  // The vertex grid is n x n x 3 with n = cells * vertices_per_cell + 1.
  req(o.cells * o.vertices_per_cell <= kMaxFlexPadGrid - 1, "vertices_per_cell",
      fmt::format("cells x vertices_per_cell must be at most {}, a {} x {} x 3 vertex grid (got {} x {})",
                  kMaxFlexPadGrid - 1, kMaxFlexPadGrid, kMaxFlexPadGrid, o.cells, o.vertices_per_cell));
  req(std::isfinite(o.side_m) && o.side_m > 0 && o.side_m <= 1, "side_m", "must be in (0, 1] m");
  req(std::isfinite(o.thickness_m) && o.thickness_m > 0 && o.thickness_m <= 0.5, "thickness_m", "must be in (0, 0.5] m");
  req(std::isfinite(o.mass_kg) && o.mass_kg > 0, "mass_kg", "must be > 0");
  req(std::isfinite(o.young_pa) && o.young_pa > 0, "young_pa", "must be > 0");
  req(std::isfinite(o.poisson) && o.poisson >= 0 && o.poisson < 0.5, "poisson", "must be in [0, 0.5)");
  req(std::isfinite(o.damping) && o.damping >= 0, "damping", "must be >= 0");
  req(std::isfinite(o.probe_radius_m) && o.probe_radius_m > 0 && o.probe_radius_m < 0.5 * o.side_m,
      "probe_radius_m", "must be in (0, side/2)");
}

namespace {

// The contact of the scene pad (solref 0.002 s, damping ratio 1) as the
// direct stiffness 1/0.002^2 and damping 2/0.002 of MuJoCo's soft
// constraint: a time constant would be raised to 2 timesteps (mjDSBL_REFSAFE),
// a contact 25x softer at 50 ms steps (the force fell to a sixth).
constexpr double kSolref[2] = {-250000, -1000};
// Impedance 0.5 at touch rising to 0.999 at 0.1 mm of penetration (as the
// palpation gel's contact): with 0.99 from zero penetration the equilibrium
// penetration was micrometres and the contact opened and closed every few
// steps while the sphere rose (docs/haptics.md, "chatter on unloading").
constexpr double kSolimp[3] = {0.5, 0.999, 0.0001};

template <typename T>
void SetContact(T* element) {
  std::copy_n(kSolref, 2, element->solref);
  std::copy_n(kSolimp, 3, element->solimp);
}

}  // namespace

twin::SpecPtr FlexPadSpec(const FlexPadOptions& o, double h) {
  ValidateFlexPadOptions(o);
  if (!(std::isfinite(h) && h > 0 && h <= 0.2)) throw std::invalid_argument("timestep: must be in (0, 0.2] s");
  twin::SpecPtr spec(mj_makeSpec());
  mjSpec* s = spec.get();
  mjs_setString(s->modelname, "rtw_flex_pad");
  s->option.timestep = h;
  s->option.integrator = mjINT_DISCRETE;
  s->option.cone = mjCONE_ELLIPTIC;
  s->option.impratio = 1;
  mjsBody* world = mjs_findBody(s, "world");

  // The pad: 2 layers of trilinear cells, the vertex grid finer in the plane
  // (the scene's pad: 8 cells, 2 * 8 + 1 vertices per side), top surface at
  // z = 0, bonded at its bottom and its four sides.
  const int c = o.cells, n = o.vertices_per_cell * c + 1;
  twin::TrilinearGrid grid;
  grid.name = "pad";
  grid.vertices = {n, n, 3};
  grid.cells = {c, c, 2};
  const double sp = o.side_m / (n - 1), sz = o.thickness_m / 2;
  grid.spacing_m = Eigen::Vector3d(sp, sp, sz);
  grid.center_m = Eigen::Vector3d(0, 0, -sz);
  grid.radius_m = 0.00005;
  grid.mass_kg = o.mass_kg;
  mjsFlex* pad = twin::AddTrilinearGrid(s, world, grid, [c](int i, int j, int k) {
    return k == 0 || i == 0 || i == c || j == 0 || j == c;
  });
  pad->young = o.young_pa;
  pad->poisson = o.poisson;
  pad->damping = o.damping;
  pad->condim = 3;
  SetContact(pad);
  pad->selfcollide = mjFLEXSELF_NONE;
  pad->contype = 1;
  pad->conaffinity = 2;

  // The probe: a mocap sphere 1 mm above the pad.
  mjsBody* probe = mjs_addBody(world, nullptr);
  mjs_setName(probe->element, "probe");
  probe->mocap = 1;
  probe->pos[2] = o.probe_radius_m + 1e-3;
  mjsGeom* sphere = mjs_addGeom(probe, nullptr);
  mjs_setName(sphere->element, "probe");
  sphere->type = mjGEOM_SPHERE;
  sphere->size[0] = o.probe_radius_m;
  sphere->contype = 2;
  sphere->conaffinity = 1;
  sphere->condim = 1;
  SetContact(sphere);

  // The net contact force on the probe, read by mjd_transitionFD
  // (FlexPad::Linearize): MJCF's <contact geom1="probe" data="force"
  // reduce="netforce"/>.
  mjsSensor* force = mjs_addSensor(s);
  mjs_setName(force->element, "probe_force");
  force->type = mjSENS_CONTACT;
  force->objtype = mjOBJ_GEOM;
  mjs_setString(force->objname, "probe");
  force->reftype = mjOBJ_UNKNOWN;
  force->intprm[0] = 1 << mjCONDATA_FORCE;
  force->intprm[1] = 3;  // reduce="netforce"
  force->intprm[2] = 1;
  return spec;
}

FlexPad::FlexPad(const FlexPadOptions& o, double timestep_s) {
  twin::InstallWarningHandler();
  const twin::SpecPtr spec = FlexPadSpec(o, timestep_s);
  model_ = twin::CompileSpec(spec.get(), "flex pad");
  data_ = twin::MakeData(model_.get());
  scratch_ = twin::MakeData(model_.get());
  geom_ = twin::RequireId(model_.get(), mjOBJ_GEOM, "probe");
  flex_ = twin::RequireId(model_.get(), mjOBJ_FLEX, "pad");
  mocap_ = model_->body_mocapid[twin::RequireId(model_.get(), mjOBJ_BODY, "probe")];
  sensor_adr_ = model_->sensor_adr[twin::RequireId(model_.get(), mjOBJ_SENSOR, "probe_force")];
  mj_forward(model_.get(), data_.get());
}

void FlexPad::CopyStateFrom(const FlexPad& other) {
  const mjModel *m = model_.get(), *o = other.model_.get();
  if (m->nq != o->nq || m->nv != o->nv || m->nmocap != o->nmocap) {
    throw std::invalid_argument("FlexPad::CopyStateFrom: the pads differ in size");
  }
  mjData *d = data_.get();
  const mjData* s = other.data_.get();
  std::copy_n(s->qpos, m->nq, d->qpos);
  std::copy_n(s->qvel, m->nv, d->qvel);
  std::copy_n(s->qacc_warmstart, m->nv, d->qacc_warmstart);
  std::copy_n(s->mocap_pos, 3 * m->nmocap, d->mocap_pos);
  std::copy_n(s->mocap_quat, 4 * m->nmocap, d->mocap_quat);
  d->time = s->time;
  mj_forward(m, d);
}

namespace {

Eigen::Vector3d ContactForceOn(const mjModel* m, const mjData* d, int geom, int flex) {
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& con = d->contact[i];
    if (con.geom[0] != geom && con.geom[1] != geom) continue;
    if (con.flex[0] != flex && con.flex[1] != flex) continue;
    mjtNum fc[6];
    mj_contactForce(m, d, i, fc);
    Eigen::Vector3d f = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) f += fc[k] * Eigen::Vector3d(con.frame[3 * k], con.frame[3 * k + 1], con.frame[3 * k + 2]);
    // The contact force acts on geom[1] along +normal.
    total += con.geom[1] == geom ? f : Eigen::Vector3d(-f);
  }
  return total;
}

}  // namespace

Eigen::Vector3d FlexPad::Force() const { return ContactForceOn(model_.get(), data_.get(), geom_, flex_); }

Eigen::Vector3d FlexPad::Step(const Eigen::Vector3d& p) {
  if (!p.allFinite()) throw std::invalid_argument("FlexPad::Step: non-finite probe position");
  for (int k = 0; k < 3; ++k) data_->mocap_pos[3 * mocap_ + k] = p[k];
  twin::StepChecked(model_.get(), data_.get());
  return Force();
}

mjData* FlexPad::ScratchAt(const Eigen::Vector3d& q) {
  mjData* s = scratch_.get();
  mj_copyData(s, model_.get(), data_.get());
  for (int k = 0; k < 3; ++k) s->mocap_pos[3 * mocap_ + k] = q[k];
  return s;
}

Eigen::Matrix3d FlexPad::TangentStiffness(const Eigen::Vector3d& p, double eps) {
  const mjModel* m = model_.get();
  mjData* s = scratch_.get();
  auto step_from_here = [&](const Eigen::Vector3d& q) {
    twin::StepChecked(m, ScratchAt(q));
    return ContactForceOn(m, s, geom_, flex_);
  };
  const Eigen::Vector3d f0 = step_from_here(p);
  Eigen::Matrix3d k;
  for (int j = 0; j < 3; ++j) {
    Eigen::Vector3d q = p;
    q[j] += eps;
    k.col(j) = (step_from_here(q) - f0) / eps;
  }
  return k;
}

FlexLinearization FlexPad::Linearize(const Eigen::Vector3d& p, double eps) {
  if (!p.allFinite()) throw std::invalid_argument("FlexPad::Linearize: non-finite probe position");
  if (!(std::isfinite(eps) && eps > 0)) throw std::invalid_argument("FlexPad::Linearize: eps must be > 0");
  const double c0 = ThreadCpuSeconds();
  const mjModel* m = model_.get();
  mjData* s = scratch_.get();
  const int nx = 2 * m->nv + m->na;
  // mjd_transitionFD and MuJoCo's matrices are row-major: A is nx x nx,
  // C nsensordata x nx, so Eigen's RowMajor maps them as they are.
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMajor a(nx, nx), c(m->nsensordata, nx);
  mjd_transitionFD(m, ScratchAt(p), eps, 0, a.data(), nullptr, c.data(), nullptr);
  twin::CheckState(m, s);  // a warning in any of its steps is in s->warning
  // B and D: the mocap position by forward differences, in the convention
  // of mjd_transitionFD (next state in the tangent space, sensors of the step).
  auto step_to = [&](const Eigen::Vector3d& q, Eigen::VectorXd* x, Eigen::Vector3d* y) {
    twin::StepChecked(m, ScratchAt(q));
    x->resize(nx);
    mj_differentiatePos(m, x->data(), 1.0, data_->qpos, s->qpos);  // qpos - qpos*, in the tangent space
    for (int i = 0; i < m->nv; ++i) (*x)(m->nv + i) = s->qvel[i];
    for (int i = 0; i < m->na; ++i) (*x)(2 * m->nv + i) = s->act[i];
    for (int k = 0; k < 3; ++k) (*y)[k] = -s->sensordata[sensor_adr_ + k];  // the sensor: force on the pad
  };
  Eigen::VectorXd x0, x1;
  Eigen::Vector3d y0, y1;
  step_to(p, &x0, &y0);
  Eigen::MatrixXd b(nx, 3), d(3, 3);
  for (int j = 0; j < 3; ++j) {
    Eigen::Vector3d q = p;
    q[j] += eps;
    step_to(q, &x1, &y1);
    b.col(j) = (x1 - x0) / eps;
    d.col(j) = (y1 - y0) / eps;
  }
  FlexLinearization lin;
  lin.system = control::StateSpace(a, b, -c.middleRows(sensor_adr_, 3), d, m->opt.timestep);
  lin.force = y0;
  for (int i = 0; i < s->ncon; ++i) {
    const mjContact& con = s->contact[i];
    if ((con.geom[0] == geom_ || con.geom[1] == geom_) && (con.flex[0] == flex_ || con.flex[1] == flex_)) ++lin.contacts;
  }
  lin.cpu_s = ThreadCpuSeconds() - c0;
  return lin;
}

constexpr double kMaxSpectralRadius = 1.1;

FlexReduction ReduceFlexLinearization(const FlexLinearization& lin, int order, double rel_tol) {
  ValidateFlexReducedOptions({.order = order, .rel_tol = rel_tol});
  const double c0 = ThreadCpuSeconds();
  const control::StateSpace& g = lin.system;
  FlexReduction r;
  r.full_order = g.states();
  const control::FrequencyResponse fr(g);
  auto sigma = [](const Eigen::MatrixXcd& m) { return m.jacobiSvd().singularValues()(0); };
  r.gain = std::max(sigma(fr.At(1.0)), sigma(fr.At(-1.0)));
  if (!(r.gain > 0) || g.C.isZero(0) || g.B.isZero(0)) {  // no contact: nothing to reduce
    r.reduced = control::StateSpace::Gain(g.D, g.sample_time);
    r.hsv = Eigen::VectorXd::Zero(g.states());
    r.cpu_s = ThreadCpuSeconds() - c0;
    return r;
  }
  // Along a loading path the pad's step has modes just outside the unit
  // circle (|z| up to 1.005 measured: sliding friction and a contact set
  // that grows), which balanced truncation cannot take. G(z) = G~(z / rho)
  // with A~ = A / rho, B~ = B / rho is stable for rho > |z|max; it is
  // reduced, then scaled back (A_r = rho A~_r, B_r = rho B~_r): the bound
  // then holds on the circle |z| = rho. The correction restarts at each
  // update, so a slow growth over one update interval stays bounded.
  double radius = 0;
  for (const auto& z : control::Poles(g)) radius = std::max(radius, std::abs(z));
  r.spectral_radius = radius;
  if (!std::isfinite(radius) || radius > kMaxSpectralRadius) {
    r.ok = false;  // an expected outcome: the caller keeps its previous model
    r.reduced = control::StateSpace::Gain(g.D, g.sample_time);
    r.cpu_s = ThreadCpuSeconds() - c0;
    return r;
  }
  r.shift = radius < 0.9999 ? 1.0 : 1.0001 * radius / 0.9999;
  control::StateSpace shifted(g.A / r.shift, g.B / r.shift, g.C, g.D, g.sample_time);
  if (r.shift > 1) r.gain = std::max(sigma(fr.At(r.shift)), r.gain);  // the shifted system's G~(1) = G(rho)
  const control::BalancedTruncationResult bt = control::BalancedTruncation(
      control::BilinearToContinuous(shifted), [&](const Eigen::VectorXd& hsv) {
        if (order > 0) return order;
        double tail = 0;
        int k = static_cast<int>(hsv.size());
        while (k > 0 && 2 * (tail + hsv(k - 1)) <= rel_tol * r.gain) tail += hsv(--k);
        return k;
      });
  r.hsv = bt.hankel_singular_values;
  r.error_bound = bt.error_bound;
  if (bt.reduced.states() > 0) {
    control::StateSpace d = control::BilinearToDiscrete(bt.reduced, g.sample_time);
    r.reduced = control::StateSpace(r.shift * d.A, r.shift * d.B, d.C, d.D, g.sample_time);
  } else {
    r.reduced = control::StateSpace::Gain(bt.reduced.D, g.sample_time);
  }
  r.cpu_s = ThreadCpuSeconds() - c0;
  return r;
}

void ValidateFlexReducedOptions(const FlexReducedOptions& o) {
  if (o.order < 0 || o.order > 10000) {
    throw OptionError("order", fmt::format("must be in [0, 10000], 0: by rel_tol (got {})", o.order));
  }
  if (!(std::isfinite(o.rel_tol) && o.rel_tol > 0 && o.rel_tol < 1)) {
    throw OptionError("rel_tol", fmt::format("must be in (0, 1) (got {})", o.rel_tol));
  }
  if (o.relinearize_every < 0) {
    throw OptionError("relinearize_every", fmt::format("must be >= 0, 0: once (got {})", o.relinearize_every));
  }
  if (o.settle_steps < 0 || o.settle_steps > 1000) {
    throw OptionError("settle_steps", fmt::format("must be in [0, 1000] (got {})", o.settle_steps));
  }
}

FlexMultirateModel::FlexMultirateModel(const FlexPadOptions& pad, double haptic_rate_hz, double model_rate_hz,
                                       haptics::MultirateParadigm paradigm, const FlexReducedOptions& reduced)
    : slow_(pad, [&] {
        if (!(std::isfinite(haptic_rate_hz) && haptic_rate_hz > 0)) throw OptionError("haptic_rate_hz", "must be > 0");
        if (!(std::isfinite(model_rate_hz) && model_rate_hz > 0 && model_rate_hz <= haptic_rate_hz)) {
          throw std::invalid_argument("model_rate_hz: must be in (0, haptic rate]");
        }
        return std::llround(haptic_rate_hz / model_rate_hz) / haptic_rate_hz;
      }()),
      reduced_options_(reduced),
      paradigm_(paradigm) {
  ValidateFlexReducedOptions(reduced);
  if (paradigm == haptics::MultirateParadigm::kReduced) {
    fast_ = std::make_unique<FlexPad>(pad, 1.0 / haptic_rate_hz);
    reduced_ = control::StateSpace::Gain(Eigen::Matrix3d::Zero(), 1.0 / haptic_rate_hz);
  }
  per_update_ = std::max(1, static_cast<int>(std::llround(haptic_rate_hz / model_rate_hz)));
  for (int k = 0; k < 3; ++k) lpf_.emplace_back(model_rate_hz, haptic_rate_hz);
}

Eigen::Vector3d FlexMultirateModel::Step(const Eigen::Vector3d& p) {
  if (n_ % per_update_ == 0) {  // full model update
    const double t0 = ThreadCpuSeconds();
    if (paradigm_ == haptics::MultirateParadigm::kLocal) k_ = slow_.TangentStiffness(p);
    if (paradigm_ == haptics::MultirateParadigm::kReduced) {
      // Linearised once the slow pad carries a force (out of contact there
      // is nothing to reduce and the correction is zero), then when due.
      const bool first_in_contact = !linearized_in_contact_ && f_model_.z() > 0;
      const bool due = reduced_options_.relinearize_every > 0 && since_linearization_ >= reduced_options_.relinearize_every;
      if (first_in_contact || (linearized_in_contact_ && due)) Relinearize(p);
      ++since_linearization_;
      z_ = Eigen::VectorXd::Zero(reduced_.states());  // the correction restarts from the update
    }
    f_model_ = slow_.Step(p);
    p_update_ = p;
    ++updates_;
    update_s_ += ThreadCpuSeconds() - t0;
  }
  ++n_;
  switch (paradigm_) {
    case haptics::MultirateParadigm::kZoh: return f_model_;
    case haptics::MultirateParadigm::kLpf: return Eigen::Vector3d(lpf_[0].Step(f_model_.x()), lpf_[1].Step(f_model_.y()),
                                                         lpf_[2].Step(f_model_.z()));
    case haptics::MultirateParadigm::kReduced: {
      const Eigen::Vector3d du = p - p_update_;
      Eigen::Vector3d f = f_model_ + reduced_.C * z_ + reduced_.D * du;
      z_ = reduced_.A * z_ + reduced_.B * du;
      if (f.z() < 0) f.setZero();
      return f;
    }
    default: {
      Eigen::Vector3d f = f_model_ + k_ * (p - p_update_);
      if (f.z() < 0) f.setZero();  // the tissue only pushes (thesis 6.5)
      return f;
    }
  }
}

void FlexMultirateModel::Relinearize(const Eigen::Vector3d& p) {
  const double c0 = ThreadCpuSeconds();
  // The slow pad's state after its 10-100 ms implicit step, relaxed by a few
  // 1 kHz steps with the probe held at p, so that the contacts are the ones
  // the 1 kHz pad would have (linearised as copied, its poles reached |z| =
  // 1.2-4.5 on the scene's pad at 10-50 Hz).
  fast_->CopyStateFrom(slow_);
  for (int k = 0; k < reduced_options_.settle_steps; ++k) fast_->Step(p);
  const FlexLinearization lin = fast_->Linearize(p);
  since_linearization_ = 0;
  // The slow pad loses the contact for a step now and then (docs/haptics.md):
  // a linearisation without contact keeps the last one that had it, and so
  // does one that is not stable enough to reduce.
  if (lin.contacts > 0 || !linearized_in_contact_) {
    FlexReduction r = ReduceFlexLinearization(lin, reduced_options_.order, reduced_options_.rel_tol);
    if (r.ok) {
      last_ = std::move(r);
      reduced_ = last_.reduced;
      linearized_in_contact_ = lin.contacts > 0;
    } else {
      ++rejected_;
    }
  }
  ++linearizations_;
  linearize_s_ += ThreadCpuSeconds() - c0;
}

std::vector<haptics::MultirateRun> RunFlexMultirate(const FlexPadOptions& pad, const haptics::MultirateOptions& o,
                                           const std::vector<haptics::MultirateParadigm>& paradigms,
                                           const std::function<void(int, int)>& progress,
                                           const FlexReducedOptions& reduced) {
  haptics::MultirateOptions check = o;
  check.paradigm = haptics::MultirateParadigm::kZoh;
  haptics::ValidateMultirateOptions(check);
  ValidateFlexPadOptions(pad);
  if (o.depth_m + o.amplitude_m >= 0.8 * pad.thickness_m) {
    throw std::invalid_argument("depth_m: depth + amplitude must stay below 80% of the pad's thickness");
  }
  const double dt = 1.0 / o.haptic_rate_hz;
  const int steps = static_cast<int>(std::llround(o.duration_s * o.haptic_rate_hz));
  const Eigen::Vector3d p0(0, 0, pad.probe_radius_m);  // touching the surface at its centre
  auto position = [&](double t) {
    const double r = t >= 0.25 ? 1.0 : 0.5 - 0.5 * std::cos(std::numbers::pi * t / 0.25);
    const double depth = r * (o.depth_m + o.amplitude_m * std::sin(2 * std::numbers::pi * o.frequency_hz * t));
    const double side = r * o.tangential_m * std::sin(2 * std::numbers::pi * 0.7 * o.frequency_hz * t);
    return Eigen::Vector3d(p0 + Eigen::Vector3d(side, 0, -depth));
  };
  FlexPad ref(pad, dt);
  std::vector<FlexMultirateModel> models;
  for (haptics::MultirateParadigm p : paradigms) models.emplace_back(pad, o.haptic_rate_hz, o.model_rate_hz, p, reduced);
  std::vector<haptics::MultirateRun> runs(paradigms.size());
  double t_ref = 0;
  std::vector<double> t_hap(paradigms.size(), 0.0);
  std::vector<std::vector<double>> mn(paradigms.size()), mt(paradigms.size());
  std::vector<double> rn, rt;
  auto clamp = [&](Eigen::Vector3d f) {
    if (o.push_only && f.z() < 0) f.setZero();
    return Eigen::Vector2d(f.x(), f.z());
  };
  for (int n = 0; n < steps; ++n) {
    const double t = n * dt;
    const Eigen::Vector3d p = position(t);
    double c0 = ThreadCpuSeconds();
    const Eigen::Vector2d f_ref = clamp(n == 0 ? ref.Force() : ref.Step(p));
    t_ref += ThreadCpuSeconds() - c0;
    rn.push_back(f_ref.y());
    rt.push_back(f_ref.x());
    for (size_t k = 0; k < models.size(); ++k) {
      c0 = ThreadCpuSeconds();
      const Eigen::Vector2d f = clamp(models[k].Step(p));
      t_hap[k] += ThreadCpuSeconds() - c0;
      haptics::MultirateRun& run = runs[k];
      run.time_s.push_back(t);
      run.position_m.push_back(Eigen::Vector2d((p - p0).x(), (p - p0).z()));
      run.reference_n.push_back(f_ref);
      run.multirate_n.push_back(f);
      run.model_n.push_back(clamp(models[k].model_force()));
      mn[k].push_back(f.y());
      mt[k].push_back(f.x());
    }
    if (progress && (n % 100 == 0 || n + 1 == steps)) progress(n + 1, steps);
  }
  const int max_lag = std::min(steps / 4, static_cast<int>(std::llround(0.5 * o.haptic_rate_hz)));
  for (size_t k = 0; k < models.size(); ++k) {
    haptics::MultirateRun& run = runs[k];
    run.snr_normal_db = haptics::SnrDb(rn, mn[k]);
    run.lag_normal_ms = 1e3 * dt * haptics::LagSamples(rn, mn[k], max_lag);
    run.snr_tangential_db = haptics::SnrDb(rt, mt[k]);
    run.lag_tangential_ms = 1e3 * dt * haptics::LagSamples(rt, mt[k], max_lag);
    run.full_updates = models[k].updates();
    run.local_states = paradigms[k] == haptics::MultirateParadigm::kLocal     ? 3
                       : paradigms[k] == haptics::MultirateParadigm::kReduced ? models[k].reduced_order()
                                                                     : 0;
    run.linearizations = models[k].linearizations();
    run.rejected_linearizations = models[k].rejected_linearizations();
    run.linearize_s = models[k].linearize_cpu_s() / std::max(1, run.linearizations);
    run.full_update_s = models[k].update_cpu_s() / std::max(1, run.full_updates);
    run.haptic_step_s = (t_hap[k] - models[k].update_cpu_s()) / steps;
    run.reference_step_s = t_ref / std::max(1, steps - 1);
  }
  return runs;
}

}  // namespace rtw::experiments
