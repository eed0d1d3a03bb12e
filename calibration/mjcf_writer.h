// Writes calibrated parameters back into the twin's MJCF through MuJoCo's
// model-editing API (mj_parseXML -> mjSpec edits -> mj_compile ->
// mj_saveXMLString), and checks the written model against the analytic
// kinematics.
//
// Kinematics: every element that encodes d1..d4, the leg anchors A_i/U_i
// and the fulcrum (joint anchors and axes, sites, leg frames and reference
// lengths, loop-closure anchors, visual geoms, inertial frames) is
// recomputed from the calibrated geometry the way mjcf/rtw/tools/arm_and_box.py
// derives it. A fulcrum off the zero-configuration shaft line tilts the tool
// at the reference configuration: the holder U-joint angles (th_t4, th_t5)
// of the zero configuration become the `ref` of t4 and t5 and the tool's
// contents are rotated about the holder point, so qpos keeps the meaning of
// the analytic joints (FullQpos) and GeometryFromModel reads back the
// calibrated geometry. The wrist coupling goes into the cable tendons and the
// custom numeric `wrist_coupling`; joint offsets into the new custom numeric
// `joint_offset` (legs 1-3 m, gross rotation, motors 1-3 rad; reading +
// offset = joint). The `home` keyframes become the new qpos0.
#ifndef RTW_CALIBRATION_MJCF_WRITER_H_
#define RTW_CALIBRATION_MJCF_WRITER_H_

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <mujoco/mujoco.h>

#include "rtwin/src/geometry.h"

namespace rtw::calibration {

// Dynamic parameters of one joint (names without the arm prefix).
struct JointDynamicsEdit {
  std::string joint;
  std::optional<double> damping, frictionloss, armature;
};

struct MjcfCalibration {
  std::optional<SlaveGeometry> geometry;
  // Yaw and roll rows of the wrist coupling (the grip row stays).
  std::optional<Eigen::Matrix<double, 2, 3>> coupling;
  std::optional<std::array<double, 7>> joint_offsets;
  std::vector<JointDynamicsEdit> joints;
  // Actuator gain (gear[0] of a motor actuator), by actuator name.
  std::vector<std::pair<std::string, double>> actuator_gear;
  // solref time constant of the wrist cable equalities (s).
  std::optional<double> cable_timeconst;
  std::string comment;  // written as an XML comment of the model (provenance)
  // The robot and arm the calibration is of (Recording::robot, ::arm), as
  // the custom texts `<prefix>rtw_robot` and `<prefix>rtw_arm`; "" leaves
  // the model's as they are (LoadCalibrationArm reads them back).
  std::string robot, arm;
};

// The calibrated MJCF text of the arm `prefix` ("" for rtw_arm.xml, "left_"
// or "right_" in a scene) of the model at `model_path`. Throws
// std::invalid_argument when the model does not load, lacks a named element,
// or the edited model does not compile.
std::string CalibratedMjcf(const std::string& model_path, const std::string& prefix,
                           const MjcfCalibration& calibration);

// CalibratedMjcf written atomically to `out_path`.
void WriteCalibratedMjcf(const std::string& model_path, const std::string& prefix,
                         const MjcfCalibration& calibration, const std::string& out_path);

// MuJoCo's XML writer prints numbers with 6 significant digits, so the
// geometry read back from a written MJCF equals the calibrated one to about
// 0.5 um (d4 is a distance of two rounded points): the tolerance of the
// check, 1/20 or less of any calibrated sigma.
inline constexpr double kMjcfGeometryTolerance = 2e-6;  // m

// Consistency of a written model with the analytic kinematics.
struct MjcfCheck {
  double geometry_error = 0;  // max |GeometryFromModel - expected| over all fields (m)
  // max |wrist_center - FK| over the samples, FK with the model's own
  // geometry (GeometryFromModel: what FullQpos and replay use) (m)
  double wrist_error = 0;
  // the same with the FK of `expected` (includes the XML rounding) (m)
  double wrist_error_expected = 0;
  double equality_residual = 0;  // max equality residual after FullQpos (m / rad)
  int samples = 0;
  // geometry_error < kMjcfGeometryTolerance, wrist_error < 1e-6 m,
  // wrist_error_expected < 10 kMjcfGeometryTolerance.
  bool ok = false;
};

// Loads `path`, binds arm `prefix`, compares GeometryFromModel with
// `expected`, then for `samples` seeded random configurations runs IK ->
// FullQpos -> mj_kinematics and compares the wrist_center site with the
// analytic FK (both in the arm's base frame).
MjcfCheck CheckCalibratedMjcf(const std::string& path, const std::string& prefix,
                              const SlaveGeometry& expected, int samples = 50,
                              unsigned seed = 1);
// The same on a compiled model.
MjcfCheck CheckCalibratedModel(const mjModel* model, const std::string& prefix,
                               const SlaveGeometry& expected, int samples = 50,
                               unsigned seed = 1);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_MJCF_WRITER_H_
