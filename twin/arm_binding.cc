#include "rtwin/twin/arm_binding.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/LU>
#include <fmt/format.h>

#include "rtwin/src/demand.h"
#include "rtwin/twin/mj_eigen.h"
#include "rtwin/twin/model.h"

namespace rtw::twin {
namespace {

int Joint(const mjModel* m, const std::string& prefix, const char* name) {
  return RequireId(m, mjOBJ_JOINT, prefix + name);
}
int QposAdr(const mjModel* m, const std::string& prefix, const char* name) {
  return m->jnt_qposadr[Joint(m, prefix, name)];
}
int DofAdr(const mjModel* m, const std::string& prefix, const char* name) {
  return m->jnt_dofadr[Joint(m, prefix, name)];
}

std::array<mjtSize, 7> ModelShape(const mjModel* m) {
  return {m->nq, m->nv, m->nu, m->neq, m->njnt, m->nbody, m->nsite};
}
}  // namespace

bool ArmBinding::BelongsTo(const mjModel* model) const {
  return model != nullptr && ModelShape(model) == model_shape;
}

ArmBinding BindArm(const mjModel* m, const std::string& p) {
  ArmBinding a;
  a.prefix = p;
  a.model_shape = ModelShape(m);
  a.q_t1 = QposAdr(m, p, "t1");
  a.q_t2 = QposAdr(m, p, "t2");
  a.q_t3 = QposAdr(m, p, "t3");
  a.q_b3 = QposAdr(m, p, "b3");
  a.q_t4 = QposAdr(m, p, "t4");
  a.q_t5 = QposAdr(m, p, "t5");
  a.q_t6 = QposAdr(m, p, "gross_rotation");
  a.q_yaw = QposAdr(m, p, "wrist_yaw");
  a.q_roll = QposAdr(m, p, "wrist_roll");
  a.q_port_slide = QposAdr(m, p, "port_slide");
  a.q_jaw_left = QposAdr(m, p, "jaw_left");
  a.q_jaw_right = QposAdr(m, p, "jaw_right");
  a.v_t6 = DofAdr(m, p, "gross_rotation");
  a.act_t6 = RequireId(m, mjOBJ_ACTUATOR, p + "gross_rotation");
  for (int i = 0; i < 3; ++i) {
    const std::string n = std::to_string(i + 1);
    a.j_leg[i] = Joint(m, p, ("leg" + n).c_str());
    a.q_leg[i] = QposAdr(m, p, ("leg" + n).c_str());
    a.v_leg[i] = DofAdr(m, p, ("leg" + n).c_str());
    a.q_u1[i] = QposAdr(m, p, ("leg" + n + "_u1").c_str());
    a.q_u2[i] = QposAdr(m, p, ("leg" + n + "_u2").c_str());
    a.q_motor[i] = QposAdr(m, p, ("wrist_motor" + n).c_str());
    a.v_motor[i] = DofAdr(m, p, ("wrist_motor" + n).c_str());
    a.act_leg[i] = RequireId(m, mjOBJ_ACTUATOR, p + "leg" + n);
    a.act_motor[i] = RequireId(m, mjOBJ_ACTUATOR, p + "wrist_motor" + n);
  }
  a.j_t6 = Joint(m, p, "gross_rotation");
  a.j_yaw = Joint(m, p, "wrist_yaw");
  a.j_roll = Joint(m, p, "wrist_roll");
  a.j_jaw_left = Joint(m, p, "jaw_left");
  for (int j = 0; j < m->njnt; ++j) {
    const char* name = mj_id2name(m, mjOBJ_JOINT, j);
    if (name == nullptr || std::string(name).rfind(p, 0) != 0) continue;
    if (p.empty() && m->jnt_type[j] == mjJNT_FREE) continue;
    const int nv = m->jnt_type[j] == mjJNT_FREE ? 6 : m->jnt_type[j] == mjJNT_BALL ? 3 : 1;
    for (int k = 0; k < nv; ++k) a.dofs.push_back(m->jnt_dofadr[j] + k);
  }
  a.site_wrist = RequireId(m, mjOBJ_SITE, p + "wrist_center");
  a.site_tip = RequireId(m, mjOBJ_SITE, p + "tool_tip");
  a.site_fulcrum = RequireId(m, mjOBJ_SITE, p + "fulcrum");
  a.body_base = RequireId(m, mjOBJ_BODY, p + "base");
  a.body_tool = RequireId(m, mjOBJ_BODY, p + "tool");
  const std::vector<double> c = RequireNumeric(m, p + "wrist_coupling", 9);
  a.coupling << c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8];
  if (std::abs(a.coupling.determinant()) < 1e-12) {
    throw std::invalid_argument(p + "wrist_coupling: the coupling matrix is singular");
  }
  for (int e = 0; e < m->neq; ++e) {
    const char* name = mj_id2name(m, mjOBJ_EQUALITY, e);
    if (name != nullptr && std::string(name).rfind(p, 0) == 0) a.equalities.push_back(e);
  }
  return a;
}

int ClampToRanges(const mjModel* m, const ArmBinding& a, ActuatedJoints* q) {
  int mask = 0;
  const auto clamp = [&](int joint, double scale, double* v, int bit) {
    if (!m->jnt_limited[joint]) return;
    const double lo = scale * m->jnt_range[2 * joint], hi = scale * m->jnt_range[2 * joint + 1];
    const double c = std::clamp(*v, lo, hi);
    if (c != *v) mask |= 1 << bit;
    *v = c;
  };
  for (int i = 0; i < 3; ++i) clamp(a.j_leg[i], 1.0, &q->l[i], i);
  clamp(a.j_t6, 1.0, &q->t6, 3);
  clamp(a.j_yaw, 1.0, &q->m5, 4);
  clamp(a.j_roll, 1.0, &q->m6, 5);
  clamp(a.j_jaw_left, 2.0, &q->grip, 6);  // opening = both jaws
  return mask;
}

std::vector<std::string> ArmPrefixes(const mjModel* m) {
  std::vector<std::string> out;
  for (const char* p : {"left_", "right_"}) {
    if (mj_name2id(m, mjOBJ_JOINT, (std::string(p) + "leg1").c_str()) >= 0) out.push_back(p);
  }
  if (out.empty() && mj_name2id(m, mjOBJ_JOINT, "leg1") >= 0) out.push_back("");
  return out;
}

Pose<double> BaseInWorld(const mjModel* m, const ArmBinding& a) {
  DataPtr d = MakeData(m);
  mj_kinematics(m, d.get());
  return Pose<double>::Make(Mat3At(d->xmat + 9 * a.body_base), Vec3At(d->xpos + 3 * a.body_base));
}

SlaveGeometry GeometryFromModel(const mjModel* m, const ArmBinding& a) {
  RTW_DEMAND_MSG(a.BelongsTo(m), "GeometryFromModel: the arm binding was made for another model");
  DataPtr d = MakeData(m);
  mj_kinematics(m, d.get());  // qpos0: the zero configuration
  const Pose<double> X_WB =
      Pose<double>::Make(Mat3At(d->xmat + 9 * a.body_base), Vec3At(d->xpos + 3 * a.body_base));
  const Pose<double> X_BW = X_WB.inverse();
  const auto anchor = [&](const char* joint) {
    return Eigen::Vector3d(X_BW * Vec3At(d->xanchor + 3 * Joint(m, a.prefix, joint)));
  };
  const auto site = [&](int id) { return Eigen::Vector3d(X_BW * Vec3At(d->site_xpos + 3 * id)); };
  const auto range = [&](const char* joint) {
    const int j = Joint(m, a.prefix, joint);
    if (!m->jnt_limited[j]) {
      throw std::invalid_argument(fmt::format("joint '{}{}' must be limited", a.prefix, joint));
    }
    return Range{m->jnt_range[2 * j], m->jnt_range[2 * j + 1]};
  };
  SlaveGeometry g;
  const Eigen::Vector3d t3 = anchor("t3"), t4 = anchor("t4"), b3 = anchor("b3");
  const Eigen::Vector3d t5 = anchor("t5"), yaw = anchor("wrist_yaw");
  g.d1 = t3.z();
  g.d2 = t4.x();
  g.d3 = b3.z();
  g.d4 = (t5 - yaw).norm();
  g.h = RequireNumeric(m, a.prefix + "screw_pitch", 1)[0];
  const int f = a.site_fulcrum;
  g.X_BF = X_BW * Pose<double>::Make(Mat3At(d->site_xmat + 9 * f), Vec3At(d->site_xpos + 3 * f));
  for (int i = 0; i < 3; ++i) {
    const std::string n = std::to_string(i + 1);
    g.p_BoA_B[i] = site(RequireId(m, mjOBJ_SITE, a.prefix + "leg" + n + "_top"));
    g.p_BoU_B[i] = anchor(("leg" + n + "_u1").c_str());
    g.stroke[i] = range(("leg" + n).c_str());
  }
  g.m5_limits = range("wrist_yaw");
  g.m6_limits = range("wrist_roll");
  g.t6_limits = range("gross_rotation");
  g.wrist_to_tip = (site(a.site_tip) - site(a.site_wrist)).norm();
  ValidateGeometry(g, "MuJoCo model, arm '" + a.prefix + "'");
  return g;
}

Eigen::Vector3d MotorAngles(const ArmBinding& a, double m5, double m6, double grip) {
  return a.coupling.partialPivLu().solve(Eigen::Vector3d(m5, m6, grip));
}

Status FullQpos(const mjModel* m, mjData* d, const ArmBinding& a, const SlaveGeometry& g,
                const ActuatedJoints& j, double* qpos, FkSolution<double>* fk_out) {
  RTW_DEMAND_MSG(a.BelongsTo(m), "FullQpos: the arm binding was made for another model");
  FkOptions options;
  options.check_limits = false;
  const FkSolution<double> fk = SolveFk(g, j.l, j.t6, j.m5, j.m6, options);
  if (fk_out != nullptr) *fk_out = fk;
  if (fk.status != Status::kOk) return fk.status;
  const auto& t = fk.q.t;
  qpos[a.q_t1] = t[0];
  qpos[a.q_t2] = t[1];
  qpos[a.q_t3] = t[2];
  qpos[a.q_b3] = t[2];  // parallelogram
  qpos[a.q_t4] = t[3];
  qpos[a.q_t5] = t[4];
  qpos[a.q_t6] = t[5];
  qpos[a.q_yaw] = j.m5;
  qpos[a.q_roll] = j.m6;
  // Legs: the rod direction in L_i is Rx(u1) Ry(u2) z.
  const auto legs = SolveLegs(g, {t[0], t[1], t[2]}, LegModel::kApproximate);
  const Pose<double> E_b = Pose<double>::Make(
      RotZ(t[0]) * RotY(t[1]) * RotY(t[2]),
      RotZ(t[0]) * RotY(t[1]) * (Eigen::Vector3d(0, 0, g.d3) - RotY(t[2]) * Eigen::Vector3d(0, 0, g.d3)));
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d u =
        LegFrameRotation(g, i).transpose() * (E_b * g.p_BoA_B[i] - g.p_BoU_B[i]).normalized();
    qpos[a.q_u2[i]] = std::asin(std::clamp(u.x(), -1.0, 1.0));
    qpos[a.q_u1[i]] = std::atan2(-u.y(), u.z());
    qpos[a.q_leg[i]] = legs[i].distance;
  }
  const Eigen::Vector3d motors = MotorAngles(a, j.m5, j.m6, j.grip);
  for (int k = 0; k < 3; ++k) qpos[a.q_motor[k]] = motors[k];
  qpos[a.q_jaw_left] = qpos[a.q_jaw_right] = j.grip / 2;
  // Sleeve: slide the fulcrum constraint's anchor along the port_slide axis
  // onto the port (with the slide at zero, then by the projection), so this
  // also holds for calibrated models whose shaft is tilted in the tool frame.
  qpos[a.q_port_slide] = 0;
  mju_copy(d->qpos, qpos, m->nq);
  mj_kinematics(m, d);
  const int eq = RequireId(m, mjOBJ_EQUALITY, a.prefix + "fulcrum");
  const int sleeve = m->eq_obj1id[eq];
  const Eigen::Vector3d anchor_W =
      Vec3At(d->xpos + 3 * sleeve) + Mat3At(d->xmat + 9 * sleeve) * Vec3At(m->eq_data + mjNEQDATA * eq);
  const int slide = Joint(m, a.prefix, "port_slide");
  const Eigen::Vector3d axis_W = Vec3At(d->xaxis + 3 * slide);
  const Eigen::Vector3d p_W_port = Vec3At(d->site_xpos + 3 * a.site_fulcrum);
  qpos[a.q_port_slide] = (p_W_port - anchor_W).dot(axis_W);
  return Status::kOk;
}

double MaxEqualityResidual(const mjModel* m, mjData* d) {
  mj_fwdPosition(m, d);
  double worst = 0;
  for (int i = 0; i < d->nefc; ++i) {
    if (d->efc_type[i] == mjCNSTR_EQUALITY) worst = std::max(worst, std::abs(d->efc_pos[i]));
  }
  return worst;
}

ActuatedJoints ActuatedFromIk(const SlaveJoints<double>& q, double grip) {
  ActuatedJoints j;
  j.l = q.l;
  j.t6 = q.t[5];
  j.m5 = q.m5;
  j.m6 = q.m6;
  j.grip = grip;
  return j;
}

}  // namespace rtw::twin
