#include "rtwin/calibration/mjcf_writer.h"

#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "rtwin/src/base/csv.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/src/workspace_sampling.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"

// MuJoCo's XML writer prints numbers with 6 significant digits: ~0.5 um and
// ~0.5 urad of rounding on every anchor and axis, close to the 1e-6 m the
// consistency check allows. libmujoco exports a testing switch for the digits
// (src/xml/xml_numeric_format.h, `int get()` / `set(int)` in MuJoCo 3.x and
// 4.0). It is private, so it is declared weak and used only when present and
// when get() reports a plausible digit count; otherwise the model is written
// with 6 digits and the check's tolerances widen accordingly.
extern "C" {
__attribute__((weak)) int _mjPRIVATE__get_xml_precision();
__attribute__((weak)) void _mjPRIVATE__set_xml_precision(int precision);
}

namespace rtw::calibration {
namespace {

// 17 significant digits in saved XML for the lifetime of the object, when
// the switch is available (active()).
class FullXmlPrecision {
 public:
  FullXmlPrecision() {
    if (_mjPRIVATE__get_xml_precision == nullptr || _mjPRIVATE__set_xml_precision == nullptr) {
      return;
    }
    previous_ = _mjPRIVATE__get_xml_precision();
    if (previous_ < 1 || previous_ > 17) return;  // not the ABI this expects
    _mjPRIVATE__set_xml_precision(17);
    active_ = true;
  }
  ~FullXmlPrecision() {
    if (active_) _mjPRIVATE__set_xml_precision(previous_);
  }
  FullXmlPrecision(const FullXmlPrecision&) = delete;
  FullXmlPrecision& operator=(const FullXmlPrecision&) = delete;
  bool active() const { return active_; }

 private:
  bool active_ = false;
  int previous_ = 6;
};

using twin::SpecPtr;

// Element lookup by (prefixed) name; throws naming what is missing.
class Elements {
 public:
  Elements(mjSpec* spec, std::string prefix) : spec_(spec), prefix_(std::move(prefix)) {}

  mjsElement* Find(mjtObj type, const std::string& name) const {
    mjsElement* e = mjs_findElement(spec_, type, (prefix_ + name).c_str());
    if (e == nullptr) {
      throw std::invalid_argument(
          fmt::format("model has no {} named '{}{}'", mju_type2Str(type), prefix_, name));
    }
    return e;
  }
  mjsBody* Body(const std::string& n) const { return mjs_asBody(Find(mjOBJ_BODY, n)); }
  mjsJoint* Joint(const std::string& n) const { return mjs_asJoint(Find(mjOBJ_JOINT, n)); }
  mjsSite* Site(const std::string& n) const { return mjs_asSite(Find(mjOBJ_SITE, n)); }
  mjsEquality* Equality(const std::string& n) const {
    return mjs_asEquality(Find(mjOBJ_EQUALITY, n));
  }
  mjsTendon* Tendon(const std::string& n) const { return mjs_asTendon(Find(mjOBJ_TENDON, n)); }
  mjsNumeric* Numeric(const std::string& n) const {
    return mjs_asNumeric(Find(mjOBJ_NUMERIC, n));
  }
  mjsActuator* Actuator(const std::string& n) const {
    return mjs_asActuator(Find(mjOBJ_ACTUATOR, n));
  }
  const std::string& prefix() const { return prefix_; }
  mjSpec* spec() const { return spec_; }

 private:
  mjSpec* spec_;
  std::string prefix_;
};

Eigen::Vector3d V(const double* p) { return Eigen::Vector3d(p[0], p[1], p[2]); }
void Set(double* p, const Eigen::Vector3d& v) {
  for (int k = 0; k < 3; ++k) p[k] = v[k];
}
Eigen::Quaterniond Q(const double* q) { return Eigen::Quaterniond(q[0], q[1], q[2], q[3]); }
void SetQ(double* q, Eigen::Quaterniond v) {
  v.normalize();
  q[0] = v.w();
  q[1] = v.x();
  q[2] = v.y();
  q[3] = v.z();
}

// p -> to + R (p - from): where a point of a rigid part moves.
struct RigidMap {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d from = Eigen::Vector3d::Zero(), to = Eigen::Vector3d::Zero();
  Eigen::Vector3d Point(const Eigen::Vector3d& p) const { return to + R * (p - from); }
  Eigen::Vector3d Axis(const Eigen::Vector3d& a) const { return R * a; }
  Eigen::Quaterniond Rot(const Eigen::Quaterniond& q) const {
    return Eigen::Quaterniond(R) * q;
  }
};

// Moves a body's own contents (inertial frame, joints, geoms, sites; not
// child bodies) by `map`. Geom `fromto` ends are mapped with `end_map`
// (chooses a map per end point) when given.
void MoveBodyContents(mjsBody* body, const RigidMap& map,
                      const std::function<const RigidMap&(const Eigen::Vector3d&)>* end_map =
                          nullptr) {
  Set(body->ipos, map.Point(V(body->ipos)));
  SetQ(body->iquat, map.Rot(Q(body->iquat)));
  for (mjsElement* e = mjs_firstChild(body, mjOBJ_JOINT, 0); e != nullptr;
       e = mjs_nextChild(body, e, 0)) {
    mjsJoint* j = mjs_asJoint(e);
    Set(j->pos, map.Point(V(j->pos)));
    Set(j->axis, map.Axis(V(j->axis)));
  }
  for (mjsElement* e = mjs_firstChild(body, mjOBJ_GEOM, 0); e != nullptr;
       e = mjs_nextChild(body, e, 0)) {
    mjsGeom* g = mjs_asGeom(e);
    if (!std::isnan(g->fromto[0])) {
      for (int end = 0; end < 2; ++end) {
        const Eigen::Vector3d p = V(g->fromto + 3 * end);
        const RigidMap& m = end_map != nullptr ? (*end_map)(p) : map;
        Set(g->fromto + 3 * end, m.Point(p));
      }
    } else {
      Set(g->pos, map.Point(V(g->pos)));
      SetQ(g->quat, map.Rot(Q(g->quat)));
    }
  }
  for (mjsElement* e = mjs_firstChild(body, mjOBJ_SITE, 0); e != nullptr;
       e = mjs_nextChild(body, e, 0)) {
    mjsSite* s = mjs_asSite(e);
    Set(s->pos, map.Point(V(s->pos)));
    SetQ(s->quat, map.Rot(Q(s->quat)));
  }
}

// The holder U-joint angles of the zero configuration (t1 = t2 = t3 = 0):
// the shaft from the holder point through the fulcrum (FK step 2).
std::pair<double, double> ZeroHolderAngles(const SlaveGeometry& g) {
  const Eigen::Vector3d gamma = g.X_BF.p - Eigen::Vector3d(g.d2, 0, g.d1);
  return {std::atan2(gamma.y(), -gamma.z()),
          std::atan2(-gamma.x(), std::hypot(gamma.y(), gamma.z()))};
}

void ApplyGeometry(const Elements& el, const SlaveGeometry& g0, const SlaveGeometry& g) {
  // Gross stage: t3 at (0, 0, d1), b3 at (0, 0, d3).
  const double sz = g.d1 / g0.d1;
  RigidMap none;
  {
    mjsBody* b = el.Body("stage_pitch");
    Set(b->ipos, Eigen::Vector3d(b->ipos[0], b->ipos[1], b->ipos[2] * sz));
    for (mjsElement* e = mjs_firstChild(b, mjOBJ_GEOM, 0); e; e = mjs_nextChild(b, e, 0)) {
      mjsGeom* geom = mjs_asGeom(e);
      if (!std::isnan(geom->fromto[0])) {
        geom->fromto[2] *= sz;
        geom->fromto[5] *= sz;
      }
    }
  }
  const auto fourbar = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(p.x() * g.d2 / g0.d2, p.y(), p.z() + g.d1 - g0.d1);
  };
  {
    mjsBody* b = el.Body("fourbar_tool");
    Set(b->ipos, fourbar(V(b->ipos)));
    for (mjsElement* e = mjs_firstChild(b, mjOBJ_GEOM, 0); e; e = mjs_nextChild(b, e, 0)) {
      mjsGeom* geom = mjs_asGeom(e);
      if (!std::isnan(geom->fromto[0])) {
        Set(geom->fromto, fourbar(V(geom->fromto)));
        Set(geom->fromto + 3, fourbar(V(geom->fromto + 3)));
      }
    }
    Set(el.Joint("t3")->pos, Eigen::Vector3d(0, 0, g.d1));
  }
  {
    mjsBody* b = el.Body("fourbar_leg");
    Set(b->ipos, V(b->ipos) + Eigen::Vector3d(0, 0, g.d3 - g0.d3));
    Set(el.Joint("b3")->pos, Eigen::Vector3d(0, 0, g.d3));
    const auto key = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
      if ((p - Eigen::Vector3d(0, 0, g0.d3)).norm() < 1e-9) return {0, 0, g.d3};
      for (int i = 0; i < 3; ++i) {
        if ((p - g0.p_BoA_B[i]).norm() < 1e-9) return g.p_BoA_B[i];
      }
      return p + Eigen::Vector3d(0, 0, g.d3 - g0.d3);
    };
    for (mjsElement* e = mjs_firstChild(b, mjOBJ_GEOM, 0); e; e = mjs_nextChild(b, e, 0)) {
      mjsGeom* geom = mjs_asGeom(e);
      if (!std::isnan(geom->fromto[0])) {
        Set(geom->fromto, key(V(geom->fromto)));
        Set(geom->fromto + 3, key(V(geom->fromto + 3)));
      }
    }
  }

  // Holder U-joint, tool and millirobot at the (possibly tilted) reference
  // configuration.
  const Eigen::Vector3d h0(g0.d2, 0, g0.d1), h(g.d2, 0, g.d1);
  const auto [t4_0, t5_0] = ZeroHolderAngles(g);
  const auto [t4_old, t5_old] = ZeroHolderAngles(g0);
  if (std::abs(t4_old) > 1e-12 || std::abs(t5_old) > 1e-12) {
    throw std::invalid_argument(
        "the source model's fulcrum is off the zero-configuration shaft line; write the "
        "calibration into the nominal model (mjcf/rtw/rtw_arm.xml)");
  }
  const Eigen::Matrix3d R0 = RotX(t4_0) * RotY(t5_0);
  for (const char* name : {"holder_roll", "holder_pitch"}) {
    mjsBody* b = el.Body(name);
    Set(b->ipos, V(b->ipos) + (h - h0));
  }
  mjsJoint* t4 = el.Joint("t4");
  Set(t4->pos, h);
  t4->ref = t4_0;
  mjsJoint* t5 = el.Joint("t5");
  Set(t5->pos, h);
  Set(t5->axis, RotX(t4_0) * Eigen::Vector3d::UnitY());
  t5->ref = t5_0;

  const Eigen::Vector3d w0(g0.d2, 0, g0.d1 - g0.d4);
  const Eigen::Vector3d w = h + R0 * Eigen::Vector3d(0, 0, -g.d4);
  RigidMap tool{R0, h0, h};
  RigidMap wrist{R0, w0, w};
  // The sleeve sits on the shaft at the port.
  mjsJoint* slide = el.Joint("port_slide");
  RigidMap sleeve{R0, V(slide->pos), g.X_BF.p};
  const std::function<const RigidMap&(const Eigen::Vector3d&)> shaft_end =
      [&](const Eigen::Vector3d& p) -> const RigidMap& {
    return p.z() < 0.5 * (h0.z() + w0.z()) ? wrist : tool;
  };
  mjsBody* tool_body = el.Body("tool");
  MoveBodyContents(tool_body, tool, &shaft_end);
  for (mjsElement* e = mjs_firstChild(tool_body, mjOBJ_BODY, 0); e != nullptr;
       e = mjs_nextChild(tool_body, e, 0)) {
    mjsBody* child = mjs_asBody(e);
    const std::string name = mjs_getString(mjs_getName(e));
    if (name == el.prefix() + "sleeve") {
      MoveBodyContents(child, sleeve);
    } else if (name == el.prefix() + "wrist_yaw_link") {
      MoveBodyContents(child, wrist);
      for (mjsElement* d = mjs_firstChild(child, mjOBJ_BODY, 1); d != nullptr;
           d = mjs_nextChild(child, d, 1)) {
        MoveBodyContents(mjs_asBody(d), wrist);
      }
    } else {
      MoveBodyContents(child, tool);  // wrist motor rotors
    }
  }
  mjsEquality* fulcrum = el.Equality("fulcrum");
  Set(fulcrum->data, g.X_BF.p);
  Set(el.Site("fulcrum")->pos, g.X_BF.p);

  // Legs, as mjcf/rtw/tools/arm_and_box.py builds them.
  for (int i = 0; i < 3; ++i) {
    const std::string n = std::to_string(i + 1);
    const Eigen::Matrix3d L = LegFrameRotation(g, i);
    const Eigen::Vector3d x = L.col(0), y = L.col(1), z = L.col(2);
    const Eigen::Vector3d& A = g.p_BoA_B[i];
    const Eigen::Vector3d& U = g.p_BoU_B[i];
    Set(el.Body("leg" + n + "_cardan")->ipos, U);
    mjsJoint* u1 = el.Joint("leg" + n + "_u1");
    Set(u1->pos, U);
    Set(u1->axis, x);
    mjsBody* housing = el.Body("leg" + n + "_housing");
    Set(housing->ipos, U + 0.11 * z);
    mjsJoint* u2 = el.Joint("leg" + n + "_u2");
    Set(u2->pos, U);
    Set(u2->axis, y);
    for (mjsElement* e = mjs_firstChild(housing, mjOBJ_GEOM, 0); e;
         e = mjs_nextChild(housing, e, 0)) {
      mjsGeom* geom = mjs_asGeom(e);
      Set(geom->fromto, U);
      Set(geom->fromto + 3, U + 0.22 * z);
    }
    mjsBody* rod = el.Body("leg" + n + "_rod");
    Set(rod->ipos, A - 0.10 * z);
    mjsJoint* leg = el.Joint("leg" + n);
    Set(leg->axis, z);
    leg->ref = (A - U).norm();
    for (mjsElement* e = mjs_firstChild(rod, mjOBJ_GEOM, 0); e; e = mjs_nextChild(rod, e, 0)) {
      mjsGeom* geom = mjs_asGeom(e);
      Set(geom->fromto, A - 0.20 * z);
      Set(geom->fromto + 3, A);
    }
    Set(el.Site("leg" + n + "_top")->pos, A);
    Set(el.Equality("leg" + n + "_top")->data, A);
  }
  (void)none;
}

// Recreates a fixed cable tendon `joint - sum_k C_k motor_k = 0`.
void RewriteCable(const Elements& el, const std::string& name,
                  const std::vector<std::pair<std::string, double>>& joints,
                  const Eigen::RowVector3d& row) {
  // mjSpec cannot change the coefficient of a wrap: rebuild the tendon with
  // the old one's properties.
  mjsTendon* old = el.Tendon(name);
  const std::string full = el.prefix() + name;
  const mjsTendon keep = *old;  // scalar and array members only are used below
  if (mjs_delete(el.spec(), old->element) != 0) {
    throw std::invalid_argument("cannot replace tendon '" + full + "'");
  }
  mjsTendon* t = mjs_addTendon(el.spec(), nullptr);
  mjs_setName(t->element, full.c_str());
  for (int k = 0; k <= mjNPOLY; ++k) {
    t->stiffness[k] = keep.stiffness[k];
    t->damping[k] = keep.damping[k];
  }
  t->springlength[0] = keep.springlength[0];
  t->springlength[1] = keep.springlength[1];
  t->frictionloss = keep.frictionloss;
  t->armature = keep.armature;
  t->limited = keep.limited;
  t->range[0] = keep.range[0];
  t->range[1] = keep.range[1];
  t->margin = keep.margin;
  t->width = keep.width;
  t->group = keep.group;
  for (int k = 0; k < 4; ++k) t->rgba[k] = keep.rgba[k];
  for (const auto& [j, c] : joints) mjs_wrapJoint(t, (el.prefix() + j).c_str(), c);
  for (int k = 0; k < 3; ++k) {
    if (row[k] != 0) {
      mjs_wrapJoint(t, (el.prefix() + "wrist_motor" + std::to_string(k + 1)).c_str(), -row[k]);
    }
  }
}

// A compile error or a compiler warning is an error naming the model.
twin::ModelPtr Compile(mjSpec* spec, const std::string& what) {
  return twin::CompileSpec(spec, what + " (calibrated)");
}

bool HasPrefix(const char* name, const std::string& prefix) {
  return name != nullptr && std::string(name).rfind(prefix, 0) == 0;
}

}  // namespace

std::string CalibratedMjcf(const std::string& model_path, const std::string& prefix,
                           const MjcfCalibration& c) {
  twin::InstallWarningHandler();
  char error[1024] = "";
  SpecPtr spec(mj_parseXML(model_path.c_str(), nullptr, error, sizeof error));
  if (spec == nullptr) {
    throw std::invalid_argument(fmt::format("{}: cannot load MuJoCo model: {}", model_path, error));
  }
  const Elements el(spec.get(), prefix);
  SlaveGeometry g0;
  {
    const twin::ModelPtr m0 = Compile(spec.get(), model_path);
    g0 = twin::GeometryFromModel(m0.get(), twin::BindArm(m0.get(), prefix));
  }
  if (c.geometry) ApplyGeometry(el, g0, *c.geometry);
  if (c.coupling) {
    mjsNumeric* num = el.Numeric("wrist_coupling");
    int size = 0;
    const double* old = mjs_getDouble(num->data, &size);
    if (size != 9) throw std::invalid_argument("custom numeric wrist_coupling must have 9 values");
    double C[9];
    for (int k = 0; k < 9; ++k) C[k] = old[k];
    for (int r = 0; r < 2; ++r) {
      for (int k = 0; k < 3; ++k) C[3 * r + k] = (*c.coupling)(r, k);
    }
    mjs_setDouble(num->data, C, 9);
    RewriteCable(el, "yaw_cable", {{"wrist_yaw", 1.0}}, c.coupling->row(0));
    RewriteCable(el, "roll_cable", {{"wrist_roll", 1.0}}, c.coupling->row(1));
  }
  if (c.joint_offsets) {
    const std::string name = prefix + "joint_offset";
    mjsElement* e = mjs_findElement(spec.get(), mjOBJ_NUMERIC, name.c_str());
    mjsNumeric* num = e != nullptr ? mjs_asNumeric(e) : mjs_addNumeric(spec.get());
    if (e == nullptr) mjs_setName(num->element, name.c_str());
    mjs_setDouble(num->data, c.joint_offsets->data(), 7);
    num->size = 7;
  }
  for (const JointDynamicsEdit& j : c.joints) {
    mjsJoint* joint = el.Joint(j.joint);
    if (j.damping) joint->damping[0] = *j.damping;
    if (j.frictionloss) joint->frictionloss = *j.frictionloss;
    if (j.armature) joint->armature = *j.armature;
  }
  for (const auto& [name, gear] : c.actuator_gear) el.Actuator(name)->gear[0] = gear;
  if (c.cable_timeconst) {
    for (const char* name : {"yaw_cable", "roll_cable", "grip_cable"}) {
      el.Equality(name)->solref[0] = *c.cable_timeconst;
    }
  }

  // Keyframes: the arm's entries of every full keyframe become the new qpos0.
  {
    const twin::ModelPtr m = Compile(spec.get(), model_path);
    for (mjsElement* e = mjs_firstElement(spec.get(), mjOBJ_KEY); e != nullptr;
         e = mjs_nextElement(spec.get(), e)) {
      mjsKey* key = mjs_asKey(e);
      int size = 0;
      const double* q = mjs_getDouble(key->qpos, &size);
      if (size != m->nq) continue;
      std::vector<double> qpos(q, q + size);
      for (int j = 0; j < m->njnt; ++j) {
        if (!HasPrefix(mj_id2name(m.get(), mjOBJ_JOINT, j), prefix)) continue;
        const int adr = m->jnt_qposadr[j];
        const int n = m->jnt_type[j] == mjJNT_FREE ? 7 : m->jnt_type[j] == mjJNT_BALL ? 4 : 1;
        for (int k = 0; k < n; ++k) qpos[adr + k] = m->qpos0[adr + k];
      }
      mjs_setDouble(key->qpos, qpos.data(), size);
    }
  }
  for (const auto& [field, value] :
       {std::pair{"rtw_robot", &c.robot}, std::pair{"rtw_arm", &c.arm}}) {
    if (value->empty()) continue;
    const std::string name = prefix + field;
    mjsElement* e = mjs_findElement(spec.get(), mjOBJ_TEXT, name.c_str());
    mjsText* text = e != nullptr ? mjs_asText(e) : mjs_addText(spec.get());
    if (e == nullptr) mjs_setName(text->element, name.c_str());
    mjs_setString(text->data, value->c_str());
  }
  if (!c.comment.empty()) mjs_setString(spec->comment, c.comment.c_str());
  Compile(spec.get(), model_path);
  const FullXmlPrecision precision;
  std::string xml(1 << 16, '\0');
  int rc = mj_saveXMLString(spec.get(), xml.data(), static_cast<int>(xml.size()), error,
                            sizeof error);
  if (rc > 0) {
    xml.assign(rc + 1, '\0');
    rc = mj_saveXMLString(spec.get(), xml.data(), static_cast<int>(xml.size()), error,
                          sizeof error);
  }
  if (rc != 0) {
    throw std::runtime_error(fmt::format("{}: cannot write the calibrated MJCF: {}", model_path,
                                         error));
  }
  xml.resize(std::strlen(xml.c_str()));
  return xml;
}

void WriteCalibratedMjcf(const std::string& model_path, const std::string& prefix,
                         const MjcfCalibration& calibration, const std::string& out_path) {
  const std::string xml = CalibratedMjcf(model_path, prefix, calibration);
  AtomicFile file(out_path, nullptr);  // MJCF
  file.stream() << xml;
  file.Commit();
}

MjcfCheck CheckCalibratedMjcf(const std::string& path, const std::string& prefix,
                              const SlaveGeometry& expected, int samples, unsigned seed) {
  const twin::ModelPtr m = twin::LoadModel(path);
  return CheckCalibratedModel(m.get(), prefix, expected, samples, seed);
}

MjcfCheck CheckCalibratedModel(const mjModel* model, const std::string& prefix,
                               const SlaveGeometry& expected, int samples, unsigned seed) {
  MjcfCheck out;
  const twin::ArmBinding arm = twin::BindArm(model, prefix);
  const SlaveGeometry g = twin::GeometryFromModel(model, arm);
  const auto diff = [&](double a, double b) {
    out.geometry_error = std::max(out.geometry_error, std::abs(a - b));
  };
  diff(g.d1, expected.d1);
  diff(g.d2, expected.d2);
  diff(g.d3, expected.d3);
  diff(g.d4, expected.d4);
  diff(g.h, expected.h);
  diff(g.wrist_to_tip, expected.wrist_to_tip);
  for (int k = 0; k < 3; ++k) {
    diff(g.X_BF.p[k], expected.X_BF.p[k]);
    for (int r = 0; r < 3; ++r) diff(g.X_BF.R(r, k), expected.X_BF.R(r, k));
  }
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) {
      diff(g.p_BoA_B[i][k], expected.p_BoA_B[i][k]);
      diff(g.p_BoU_B[i][k], expected.p_BoU_B[i][k]);
    }
    diff(g.stroke[i].lo, expected.stroke[i].lo);
    diff(g.stroke[i].hi, expected.stroke[i].hi);
  }
  const Pose<double> X_WB = twin::BaseInWorld(model, arm);
  // IK and FK with the geometry the twin reads from the model (what FullQpos
  // and replay use); the comparison with `expected` is reported separately.
  twin::DataPtr d = twin::MakeData(model);
  twin::DataPtr scratch = twin::MakeData(model);
  std::mt19937_64 rng(seed);
  for (int k = 0; k < samples; ++k) {
    // A reachable pose of the calibrated robot, its IK, the full qpos.
    const Configuration c = SampleConfiguration(expected, rng);
    IkOptions io;
    io.check_limits = false;
    const IkSolution<double> ik = SolveIk(g, c.fk.X_FE, io);
    if (ik.status != Status::kOk) continue;
    const twin::ActuatedJoints j = twin::ActuatedFromIk(ik.q);
    mj_resetData(model, d.get());
    FkSolution<double> fk;
    if (twin::FullQpos(model, scratch.get(), arm, g, j, d->qpos, &fk) != Status::kOk) {
      continue;
    }
    FkOptions fo;
    fo.check_limits = false;
    const FkSolution<double> fk_expected = SolveFk(expected, j.l, j.t6, j.m5, j.m6, fo);
    mj_kinematics(model, d.get());
    const Eigen::Vector3d p_W(d->site_xpos + 3 * arm.site_wrist);
    const Eigen::Vector3d p_B = X_WB.inverse() * p_W;
    const Eigen::Vector3d p_fk = g.X_BF * fk.X_FE.p;
    out.wrist_error = std::max(out.wrist_error, (p_B - p_fk).norm());
    if (fk_expected.status == Status::kOk) {
      out.wrist_error_expected = std::max(out.wrist_error_expected,
                                          (p_B - expected.X_BF * fk_expected.X_FE.p).norm());
    }
    out.equality_residual =
        std::max(out.equality_residual, twin::MaxEqualityResidual(model, d.get()));
    ++out.samples;
  }
  out.ok = out.geometry_error < kMjcfGeometryTolerance && out.wrist_error < 1e-6 &&
           out.wrist_error_expected < 10 * kMjcfGeometryTolerance && out.samples > 0;
  return out;
}

}  // namespace rtw::calibration
