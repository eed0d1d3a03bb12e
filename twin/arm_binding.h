// Binding of one RTW arm in a compiled MuJoCo model: ids and addresses of its
// named joints, actuators and sites, and the kinematic parameters read back
// from the model, so that the MJCF is the single source of truth.
//
// Names follow mjcf/rtw/README.md: prefix "" for rtw_arm.xml alone, "left_" or
// "right_" in the scenes.
#ifndef RTW_TWIN_ARM_BINDING_H_
#define RTW_TWIN_ARM_BINDING_H_

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <mujoco/mujoco.h>

#include "rtwin/src/geometry.h"
#include "rtwin/src/kinematics.h"

namespace rtw::twin {

struct ArmBinding {
  std::string prefix;
  // qpos addresses (jnt_qposadr) of the arm's joints.
  int q_t1, q_t2, q_t3, q_b3, q_t4, q_t5, q_t6, q_yaw, q_roll, q_port_slide;
  std::array<int, 3> q_leg, q_u1, q_u2, q_motor;
  int q_jaw_left, q_jaw_right;
  // dof addresses (jnt_dofadr) of the actuated joints.
  std::array<int, 3> v_leg, v_motor;
  int v_t6;
  // Actuators: legs 1-3, gross rotation, wrist motors 1-3.
  std::array<int, 3> act_leg, act_motor;
  int act_t6;
  // Joint ids of the actuated joints (their MJCF ranges bound the commands).
  std::array<int, 3> j_leg;
  int j_t6, j_yaw, j_roll, j_jaw_left;
  // dof addresses of every joint of the arm (its part of the equations of
  // motion; gravity feed-forward).
  std::vector<int> dofs;
  int site_wrist, site_tip, site_fulcrum;
  int body_base, body_tool;
  // Nominal wrist coupling: [yaw (rad), roll (rad), grip opening (m)] =
  // C [motor1, motor2, motor3] (rad); from the custom numeric
  // `<prefix>wrist_coupling`.
  Eigen::Matrix3d coupling;
  std::vector<int> equalities;  // the arm's equality constraints
  // Sizes of the model the binding was made for: a binding used with another
  // model is a bug (RTW_DEMAND in BelongsTo's callers), not an input error.
  std::array<mjtSize, 7> model_shape{};  // nq, nv, nu, neq, njnt, nbody, nsite

  // True when `model` has the sizes of the model this binding was made for
  // (a copy of it qualifies: mj_copyModel, calibrated parameters).
  bool BelongsTo(const mjModel* model) const;
};

// Finds every named element; throws std::invalid_argument naming the first
// that is missing.
ArmBinding BindArm(const mjModel* model, const std::string& prefix);

// The prefixes of the arms present: {""} for the arm alone, {"left_",
// "right_"} for a scene.
std::vector<std::string> ArmPrefixes(const mjModel* model);

// Kinematic parameters of the arm as the compiled model has them, at qpos0:
// d1..d4 from joint anchors, A_i from the leg-top sites, U_i from the base
// U-joint anchors, X_BF from the fulcrum site, limits from joint ranges,
// h from the custom numeric `<prefix>screw_pitch`, wrist_to_tip from the
// sites. Everything is expressed in the arm's base frame B.
SlaveGeometry GeometryFromModel(const mjModel* model, const ArmBinding& arm);

// Pose of the arm's base B in the world at qpos0 (bases are fixed).
Pose<double> BaseInWorld(const mjModel* model, const ArmBinding& arm);

// The actuated joints of one arm.
struct ActuatedJoints {
  std::array<double, 3> l{};  // leg lengths (m)
  double t6 = 0;              // gross rotation (rad)
  double m5 = 0;              // wrist yaw (rad)
  double m6 = 0;              // wrist roll (rad)
  double grip = 0;            // jaw opening (m)
};

// The actuated joints of an IK solution (SolveIk's q: legs l1..l3, th_t6,
// th_m5, th_m6) with the jaw opening `grip` (m): the one mapping from the
// kinematics to the twin's actuators.
ActuatedJoints ActuatedFromIk(const SlaveJoints<double>& q, double grip = 0);

// Clamps each actuated value to its joint's MJCF range (legs, gross rotation,
// yaw, roll; grip to [0, 2 x the jaw's upper limit]). Returns which were
// clamped as a bit mask (bit 0-2 legs, 3 t6, 4 yaw, 5 roll, 6 grip); 0 when
// the command was inside every range.
int ClampToRanges(const mjModel* model, const ArmBinding& arm, ActuatedJoints* joints);

// Wrist motor angles for a yaw, roll and grip opening: C^-1 [m5, m6, grip].
Eigen::Vector3d MotorAngles(const ArmBinding& arm, double m5, double m6, double grip);

// Fills the arm's part of `qpos` (size nq; other entries untouched) with the
// configuration that satisfies every equality constraint for the actuated
// values, from the analytic kinematics (FK for the gross stage, the fulcrum in
// closed form, the leg U-joint angles, the sleeve on the port, the wrist motors
// through the coupling). `scratch` is used for MuJoCo's kinematics. Returns
// the FK status (kOk when the values are reachable).
Status FullQpos(const mjModel* model, mjData* scratch, const ArmBinding& arm,
                const SlaveGeometry& geometry, const ActuatedJoints& joints,
                double* qpos, FkSolution<double>* fk = nullptr);

// The largest |residual| over all equality constraints of the model at qpos
// (m for connect, rad for joint, tendon units for tendon equalities); runs
// mj_fwdPosition on `data`.
double MaxEqualityResidual(const mjModel* model, mjData* data);

}  // namespace rtw::twin

#endif  // RTW_TWIN_ARM_BINDING_H_
