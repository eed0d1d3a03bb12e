#include "rtwin/twin/palpation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <stdexcept>

#include <Eigen/Geometry>
#include <fmt/format.h>

#include "rtwin/src/continuity.h"
#include "rtwin/src/demand.h"
#include "rtwin/twin/mj_eigen.h"
#include "rtwin/twin/simulation.h"
#include "rtwin/twin/stepping_loop.h"

namespace rtw::twin {
namespace {

// Calls f(contact, force on the probe in W) for every contact of the probe geom.
template <typename F>
void ForEachProbeContact(const mjModel* m, const ProbeBinding& p, const mjData* d, F&& f) {
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& con = d->contact[i];
    if (con.geom[0] != p.geom && con.geom[1] != p.geom) continue;
    mjtNum fc[6];
    mj_contactForce(m, d, i, fc);
    Eigen::Vector3d f_W = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) f_W += fc[k] * Vec3At(con.frame + 3 * k);
    // The contact force acts on geom[1] along +normal (from geom[0] to geom[1]).
    f(con, con.geom[1] == p.geom ? f_W : Eigen::Vector3d(-f_W));
  }
}

// Contacts of the probe with rigid geoms (no flex): MuJoCo's force sensor
// has these already.
Eigen::Vector3d ProbeRigidContactForce(const mjModel* m, const ProbeBinding& p, const mjData* d) {
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  ForEachProbeContact(m, p, d, [&](const mjContact& con, const Eigen::Vector3d& f) {
    if (con.flex[0] < 0 && con.flex[1] < 0) total += f;
  });
  return total;
}

// The modulus of the MJCF's flex "gel" (elasticity element) against the
// numerics gel_flex_young (the element modulus) and gel_material (nu).
void CheckGelMaterial(const std::string& path, const GelGeometry& g) {
  char error[1024] = "";
  SpecPtr spec(mj_parseXML(path.c_str(), nullptr, error, sizeof error));
  if (spec == nullptr) throw std::invalid_argument(error);
  mjsElement* e = mjs_findElement(spec.get(), mjOBJ_FLEX, "gel");
  if (e == nullptr) throw std::invalid_argument("no flex named \"gel\"");
  const mjsFlex* flex = mjs_asFlex(e);
  if (std::abs(flex->young - g.flex_young) > 1e-6 * g.flex_young ||
      std::abs(flex->poisson - g.poisson) > 1e-9) {
    throw std::invalid_argument(fmt::format(
        "flex 'gel' has young {} Pa, poisson {}; the numerics gel_flex_young and gel_material "
        "say {} Pa, {}",
        flex->young, flex->poisson, g.flex_young, g.poisson));
  }
}

}  // namespace

ProbeBinding BindProbe(const mjModel* m, const std::string& prefix) {
  ProbeBinding p;
  p.prefix = prefix;
  p.site_tip = RequireId(m, mjOBJ_SITE, prefix + "tool_tip");
  p.site_sensor = RequireId(m, mjOBJ_SITE, prefix + "probe_sensor");
  p.body = RequireId(m, mjOBJ_BODY, prefix + "probe");
  p.geom = RequireId(m, mjOBJ_GEOM, prefix + "probe");
  p.sensor_force = RequireId(m, mjOBJ_SENSOR, prefix + "probe_force");
  p.sensor_torque = RequireId(m, mjOBJ_SENSOR, prefix + "probe_torque");
  p.sensor_contact = RequireId(m, mjOBJ_SENSOR, prefix + "probe_contact");
  if (m->sensor_type[p.sensor_contact] != mjSENS_CONTACT || m->sensor_dim[p.sensor_contact] != 4) {
    throw std::invalid_argument(prefix + "probe_contact must be a contact sensor (data \"found force\", "
                                "reduce \"netforce\")");
  }
  p.contact_adr = m->sensor_adr[p.sensor_contact];
  if (m->sensor_type[p.sensor_force] != mjSENS_FORCE ||
      m->sensor_objtype[p.sensor_force] != mjOBJ_SITE || m->sensor_objid[p.sensor_force] != p.site_sensor ||
      m->sensor_type[p.sensor_torque] != mjSENS_TORQUE ||
      m->sensor_objtype[p.sensor_torque] != mjOBJ_SITE || m->sensor_objid[p.sensor_torque] != p.site_sensor) {
    throw std::invalid_argument(prefix + "probe_force/" + prefix +
                                "probe_torque must be force and torque sensors at " + prefix +
                                "probe_sensor");
  }
  if (m->geom_type[p.geom] != mjGEOM_SPHERE) {
    throw std::invalid_argument("geom '" + prefix + "probe' must be a sphere");
  }
  p.force_adr = m->sensor_adr[p.sensor_force];
  p.torque_adr = m->sensor_adr[p.sensor_torque];
  p.radius = m->geom_size[3 * p.geom];
  p.mass = m->body_mass[p.body];
  return p;
}

std::string ProbePrefix(const mjModel* m) {
  for (int s = 0; s < m->nsensor; ++s) {
    const char* name = mj_id2name(m, mjOBJ_SENSOR, s);
    if (name == nullptr) continue;
    const std::string n = name;
    const std::string suffix = "probe_force";
    if (n.size() >= suffix.size() && n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0) {
      return n.substr(0, n.size() - suffix.size());
    }
  }
  throw std::invalid_argument("the model has no probe force sensor (<prefix>probe_force)");
}

GelGeometry ReadGelGeometry(const mjModel* m) {
  GelGeometry g;
  DataPtr d = MakeData(m);
  mj_fwdPosition(m, d.get());  // qpos0: the gel undeformed (flex vertices too)
  const int site = RequireId(m, mjOBJ_SITE, "gel_top");
  const Eigen::Matrix3d R = Mat3At(d->site_xmat + 9 * site);
  g.p_WoGel_W = Vec3At(d->site_xpos + 3 * site);
  g.long_axis_W = R.col(0);
  g.normal_W = R.col(2);
  const std::vector<double> size = RequireNumeric(m, "gel_size", 3);
  g.length = size[0];
  g.width = size[1];
  g.depth = size[2];
  g.rod_top_depth = RequireNumeric(m, "rod_top_depth", 1)[0];
  g.rod_radius = RequireNumeric(m, "rod_radius", 1)[0];
  for (double v : {g.length, g.width, g.depth, g.rod_top_depth, g.rod_radius}) {
    if (!(v > 0 && std::isfinite(v))) {
      throw std::invalid_argument("gel_size, rod_top_depth and rod_radius must be positive");
    }
  }
  // The rod: its body's frame is on the axis; the cylinder's axis (local z)
  // runs across the width.
  const int rod = RequireId(m, mjOBJ_GEOM, "rod");
  g.p_WoRod_W = Vec3At(d->geom_xpos + 3 * rod);
  g.rod_axis_W = Mat3At(d->geom_xmat + 9 * rod).col(2);
  const Eigen::Vector3d r = g.p_WoRod_W - g.p_WoGel_W;
  g.rod_offset = r.dot(g.long_axis_W);
  g.rod_side = g.rod_offset < 0 ? -1 : 1;
  const double rod_center_depth = -r.dot(g.normal_W);
  if (std::abs(rod_center_depth - (g.rod_top_depth + g.rod_radius)) > 1e-9 ||
      std::abs(m->geom_size[3 * rod] - g.rod_radius) > 1e-9) {
    throw std::invalid_argument(fmt::format(
        "geom 'rod' (radius {} m, axis {} m deep) disagrees with rod_top_depth {} m and "
        "rod_radius {} m",
        m->geom_size[3 * rod], rod_center_depth, g.rod_top_depth, g.rod_radius));
  }
  if (std::abs(g.rod_axis_W.dot(g.long_axis_W)) > 1e-9 || std::abs(g.rod_offset) >= g.length / 2) {
    throw std::invalid_argument("geom 'rod' must lie across the gel, inside its length");
  }
  // The flex: material, and its vertices must fill the box of gel_size.
  const int flex = RequireId(m, mjOBJ_FLEX, "gel");
  // MuJoCo keeps the element stiffness, not the modulus: the generator writes
  // the modulus twice, in the flex's elasticity and as the numeric
  // gel_material (LoadPalpationScene checks that they agree).
  const std::vector<double> material = RequireNumeric(m, "gel_material", 2);
  g.young = material[0];
  g.poisson = material[1];
  g.flex_young = mj_name2id(m, mjOBJ_NUMERIC, "gel_flex_young") >= 0
                     ? RequireNumeric(m, "gel_flex_young", 1)[0]
                     : g.young;
  g.damping = m->flex_damping[flex];
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = Eigen::Vector3d::Constant(-1e9);
  const Eigen::Vector3d w_axis = g.normal_W.cross(g.long_axis_W);
  for (int v = m->flex_vertadr[flex]; v < m->flex_vertadr[flex] + m->flex_vertnum[flex]; ++v) {
    const Eigen::Vector3d q = Vec3At(d->flexvert_xpos + 3 * v) - g.p_WoGel_W;
    const Eigen::Vector3d s(q.dot(g.long_axis_W), q.dot(w_axis), q.dot(g.normal_W));
    lo = lo.cwiseMin(s);
    hi = hi.cwiseMax(s);
  }
  const Eigen::Vector3d want_lo(-g.length / 2, -g.width / 2, -g.depth);
  const Eigen::Vector3d want_hi(g.length / 2, g.width / 2, 0);
  if ((lo - want_lo).cwiseAbs().maxCoeff() > 1e-6 || (hi - want_hi).cwiseAbs().maxCoeff() > 1e-6) {
    throw std::invalid_argument(fmt::format(
        "flex 'gel' spans [{:.4f} {:.4f} {:.4f}]..[{:.4f} {:.4f} {:.4f}] m in the gel_top frame, "
        "gel_size says {} x {} x {} m below the surface",
        lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z(), g.length, g.width, g.depth));
  }
  return g;
}

PalpationScene LoadPalpationScene(const std::filesystem::path& path) {
  InstallWarningHandler();
  PalpationScene s;
  s.path = path.string();
  s.model = LoadModel(s.path);
  const mjModel* m = s.model.get();
  try {
    const std::string prefix = ProbePrefix(m);
    s.arm = BindArm(m, prefix);
    s.geometry = GeometryFromModel(m, s.arm);
    s.probe = BindProbe(m, prefix);
    s.gel = ReadGelGeometry(m);
    s.flex = RequireId(m, mjOBJ_FLEX, "gel");
    s.key_home = RequireId(m, mjOBJ_KEY, "home");
    CheckGelMaterial(s.path, s.gel);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("{}: not a palpation scene: {}", s.path, e.what()));
  }
  return s;
}

std::filesystem::path PalpationScenePath(const std::filesystem::path& mjcf_dir, int depth_mm) {
  if (std::find(kPalpationDepthsMm.begin(), kPalpationDepthsMm.end(), depth_mm) ==
      kPalpationDepthsMm.end()) {
    throw std::invalid_argument(
        fmt::format("palpation sample {} mm: the samples are 8, 10, 12 and 14 mm", depth_mm));
  }
  return mjcf_dir / fmt::format("scene_palpation_{}.xml", depth_mm);
}

void ResetPalpation(const PalpationScene& s, mjData* d) {
  mj_resetDataKeyframe(s.model.get(), d, s.key_home);
  mj_forward(s.model.get(), d);
}

Eigen::Vector3d ProbeTipPosition(const ProbeBinding& p, const mjData* d) {
  return Vec3At(d->site_xpos + 3 * p.site_tip);
}

Eigen::Vector3d ProbeTipPosition(const mjModel* m, const mjData* d) {
  return Vec3At(d->site_xpos + 3 * RequireId(m, mjOBJ_SITE, ProbePrefix(m) + "tool_tip"));
}

Eigen::Vector3d ProbeForce(const mjModel* m, const ProbeBinding& p, const mjData* d) {
  // The sensor reads what the tool exerts on the probe body, in the sensor
  // frame; at rest without contact that is the probe's weight, upwards.
  // The contact sensor's net force (world frame) acts on the probe's partners:
  // minus it acts on the probe. MuJoCo's force sensor leaves flex contacts
  // out; a rigid partner's contact is in it already.
  const Eigen::Vector3d f_S = Vec3At(d->sensordata + p.force_adr);
  const Eigen::Vector3d f_contact = -Vec3At(d->sensordata + p.contact_adr + 1);
  const Eigen::Vector3d f_rigid = ProbeRigidContactForce(m, p, d);
  return p.mass * -Vec3At(m->opt.gravity) - Mat3At(d->site_xmat + 9 * p.site_sensor) * f_S +
         (f_contact - f_rigid);
}

Eigen::Vector3d ProbeForce(const mjModel* m, const mjData* d) {
  return ProbeForce(m, BindProbe(m, ProbePrefix(m)), d);
}

Eigen::Vector3d ProbeTorque(const mjModel* m, const ProbeBinding& p, int flex, const mjData* d) {
  // Tare of the weight's moment about the sensor site (the probe's centre of
  // mass is below it on the tool axis), and the flex contacts' moments that
  // MuJoCo's torque sensor leaves out.
  const Eigen::Vector3d o = Vec3At(d->site_xpos + 3 * p.site_sensor);
  const Eigen::Vector3d c = Vec3At(d->xipos + 3 * p.body) - o;
  const Eigen::Vector3d weight = p.mass * Vec3At(m->opt.gravity);
  const Eigen::Vector3d t_S = Vec3At(d->sensordata + p.torque_adr);
  Eigen::Vector3d flex_moment = Eigen::Vector3d::Zero();
  ForEachProbeContact(m, p, d, [&](const mjContact& con, const Eigen::Vector3d& f_on_probe) {
    if (con.flex[0] == flex || con.flex[1] == flex) {
      flex_moment += (Vec3At(con.pos) - o).cross(f_on_probe);
    }
  });
  return -c.cross(weight) - Mat3At(d->site_xmat + 9 * p.site_sensor) * t_S + flex_moment;
}

Eigen::Vector3d ProbeContactForce(const mjModel* m, const ProbeBinding& p, int flex,
                                  const mjData* d, int* contacts) {
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  int count = 0;
  ForEachProbeContact(m, p, d, [&](const mjContact& con, const Eigen::Vector3d& f_on_probe) {
    if (flex >= 0 && con.flex[0] != flex && con.flex[1] != flex) return;
    total += f_on_probe;
    ++count;
  });
  if (contacts != nullptr) *contacts = count;
  return total;
}

CartesianSlave::CartesianSlave(const PalpationScene& s)
    : CartesianSlave(s.model.get(), s.arm, s.geometry) {}

CartesianSlave::CartesianSlave(const mjModel* m, const ArmBinding& arm,
                               const SlaveGeometry& geometry)
    : model_(m), arm_(arm), geometry_(geometry) {
  RTW_DEMAND_MSG(arm.BelongsTo(m), "CartesianSlave: the arm binding was made for another model");
  X_FW_ = (BaseInWorld(m, arm) * geometry.X_BF).inverse();
}

Status CartesianSlave::SolveFrom(const Eigen::Vector3d& p_W, const SlaveJoints<double>* previous,
                                 const Eigen::Vector3d& x_hint_F, ActuatedJoints* joints,
                                 SlaveJoints<double>* q_out, Eigen::Vector3d* x_F) const {
  if (!p_W.allFinite()) return Status::kInvalidInput;
  const Eigen::Vector3d p_F = X_FW_ * p_W;
  const double reach = p_F.norm();
  // The shaft runs from the port (origin of F) to the tip; the tip must be
  // beyond the wrist, inside the body.
  if (!(reach > geometry_.wrist_to_tip + 1e-3) || p_F.z() >= 0) return Status::kOutOfReach;
  const Eigen::Vector3d z = -p_F / reach;  // z_E: from the wrist towards the port
  Eigen::Vector3d x = x_hint_F - x_hint_F.dot(z) * z;
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX() - z.x() * z;
  x.normalize();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  const Pose<double> X_FE = Pose<double>::Make(R, p_F + geometry_.wrist_to_tip * z);
  IkOptions options;
  options.check_limits = false;
  options.previous = previous;
  IkSolution<double> ik = SolveIk(geometry_, X_FE, options);
  if (ik.status != Status::kOk) return ik.status;
  SlaveJoints<double>& q = ik.q;
  if (previous != nullptr) {
    if (ik.yaw_singular) {
      ContinuousSplit(previous->t[5], previous->m6, &q.t[5], &q.m6);
    } else {
      UnwrapMultiTurn(*previous, &q);
    }
  }
  for (int i = 0; i < 3; ++i) {
    if (!geometry_.stroke[i].Contains(ik.legs[i].distance)) return Status::kLegStrokeExceeded;
  }
  if (!geometry_.t6_limits.Contains(q.t[5])) return Status::kGrossRotationOutOfRange;
  if (!geometry_.m6_limits.Contains(q.m6)) return Status::kRollOutOfRange;
  ActuatedJoints j;
  for (int i = 0; i < 3; ++i) j.l[i] = ik.legs[i].distance;
  j.t6 = q.t[5];
  j.m5 = std::clamp(q.m5, geometry_.m5_limits.lo, geometry_.m5_limits.hi);
  j.m6 = q.m6;
  j.grip = 0;
  *joints = j;
  *q_out = q;
  *x_F = x;
  return Status::kOk;
}

Status CartesianSlave::Solve(const Eigen::Vector3d& p_W, ActuatedJoints* joints) const {
  SlaveJoints<double> q;
  Eigen::Vector3d x;
  return SolveFrom(p_W, has_command_ ? &last_q_ : nullptr, last_x_F_, joints, &q, &x);
}

Status CartesianSlave::Command(const mjModel* m, const mjData* d, const Eigen::Vector3d& p_W,
                               std::span<ServoTarget> targets, int arm_index) {
  RTW_DEMAND_MSG(m == model_ || arm_.BelongsTo(m), "CartesianSlave: another model");
  RTW_DEMAND(arm_index >= 0 && static_cast<std::size_t>(arm_index) < targets.size());
  ActuatedJoints j;
  SlaveJoints<double> q;
  Eigen::Vector3d x;
  const Status st = SolveFrom(p_W, has_command_ ? &last_q_ : nullptr, last_x_F_, &j, &q, &x);
  ServoTarget& target = targets[static_cast<std::size_t>(arm_index)];
  if (st != Status::kOk) {
    ++refused_;
    if (has_command_) {
      target.position = last_joints_;
      target.velocity = ActuatedJoints{};
    }
    return st;
  }
  const double dt = m->opt.timestep;
  ActuatedJoints v;
  if (has_command_ && std::abs(d->time - last_time_ - dt) < 0.5 * dt) {
    for (int i = 0; i < 3; ++i) v.l[i] = (j.l[i] - last_joints_.l[i]) / dt;
    v.t6 = (j.t6 - last_joints_.t6) / dt;
    v.m5 = (j.m5 - last_joints_.m5) / dt;
    v.m6 = (j.m6 - last_joints_.m6) / dt;
  }
  target.position = j;
  target.velocity = v;
  last_joints_ = j;
  last_q_ = q;
  last_x_F_ = x;
  last_tip_ = p_W;
  last_time_ = d->time;
  has_command_ = true;
  return Status::kOk;
}

PalpationPress PressProbe(const PalpationScene& s, const PalpationPressOptions& o) {
  if (!(o.max_depth > 0 && o.max_depth < 0.05) || !(o.speed > 0 && o.speed <= 0.1) ||
      !(o.hold >= 0.05 && o.hold <= 10) || !(o.approach >= 0 && o.approach < 0.02) ||
      !(std::abs(o.offset) < s.gel.length / 2)) {
    throw std::invalid_argument(
        "PressProbe: max_depth in (0, 0.05) m, speed in (0, 0.1] m/s, hold in [0.05, 10] s, "
        "approach in [0, 0.02) m, |offset| inside the gel");
  }
  const mjModel* m = s.model.get();
  DataPtr data = MakeData(m);
  mjData* d = data.get();
  ResetPalpation(s, d);
  const GelGeometry& g = s.gel;
  const Eigen::Vector3d above = g.p_WoGel_W + o.offset * g.long_axis_W;
  CartesianSlave slave(s);
  const double t_move = 0.3;  // s: from home to above the point
  const Eigen::Vector3d start = ProbeTipPosition(s.probe, d);
  const Eigen::Vector3d first = above + o.approach * g.normal_W;
  const double t_ramp = t_move + 0.1;
  const double t_down = t_ramp + (o.approach + o.max_depth) / o.speed;
  const double t_end = t_down + o.hold;
  PalpationPress out;
  struct PressController : Controller {
    const PalpationScene* scene;
    CartesianSlave* slave;
    std::function<Eigen::Vector3d(double)> tip;
    void Update(const mjModel* model, const mjData* data, double t,
                std::span<ServoTarget> targets) override {
      slave->Command(model, data, tip(t), targets);
    }
  } controller;
  controller.scene = &s;
  controller.slave = &slave;
  controller.tip = [&](double t) -> Eigen::Vector3d {
    if (t < t_move) {
      const double a = t / t_move;
      const double sm = a * a * (3 - 2 * a);  // smooth start and stop
      return start + sm * (first - start);
    }
    if (t < t_ramp) return first;
    const double down = std::min(o.approach + o.max_depth, (t - t_ramp) * o.speed);
    return first - down * g.normal_W;
  };
  SteppingLoop loop(m, d, {s.arm}, &controller);
  loop.StartHere();
  const auto wall = std::chrono::steady_clock::now();
  double sum = 0, tip_sum = 0;
  int count = 0;
  while (loop.time() < t_end - 0.5 * m->opt.timestep) {
    loop.Step();
    ++out.steps;
    const double t = loop.time();
    if (t < t_ramp) continue;
    const Eigen::Vector3d tip = ProbeTipPosition(s.probe, d);
    PalpationPressSample sample;
    sample.t = t;
    sample.commanded_depth = std::min(o.max_depth, (t - t_ramp) * o.speed - o.approach);
    sample.tip_depth = -(tip - g.p_WoGel_W).dot(g.normal_W);
    sample.force = ProbeForce(m, s.probe, d).dot(g.normal_W);
    sample.contact_force = ProbeContactForce(m, s.probe, s.flex, d).dot(g.normal_W);
    out.curve.push_back(sample);
    if (t > t_end - 0.05) {
      sum += sample.force;
      tip_sum += sample.tip_depth;
      ++count;
    }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall).count();
  out.force_at_max = count > 0 ? sum / count : 0;
  out.tip_depth_at_max = count > 0 ? tip_sum / count : 0;
  out.refused = slave.refused();
  return out;
}

StiffnessContrast MeasureStiffnessContrast(const PalpationScene& s, double depth) {
  StiffnessContrast c;
  c.depth = depth;
  PalpationPressOptions o;
  o.max_depth = depth;
  o.offset = s.gel.rod_offset;
  const PalpationPress over = PressProbe(s, o);
  o.offset = -s.gel.rod_offset;
  const PalpationPress away = PressProbe(s, o);
  c.force_over = over.force_at_max;
  c.force_away = away.force_at_max;
  c.tip_depth_over = over.tip_depth_at_max;
  c.tip_depth_away = away.tip_depth_at_max;
  c.stiffness_over = c.tip_depth_over > 0 ? c.force_over / c.tip_depth_over : 0;
  c.stiffness_away = c.tip_depth_away > 0 ? c.force_away / c.tip_depth_away : 0;
  c.ratio = c.force_away > 0 ? c.force_over / c.force_away : 0;
  return c;
}

}  // namespace rtw::twin
