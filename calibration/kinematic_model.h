// The parameters of kinematic calibration and the measurement model that
// predicts a tracked marker pose from one sample of joint readings.
//
// Measurement model (docs/calibration.md):
//   joints  l_i = reading_i + offset.leg_i,   th_t6 = reading + offset.gross_rotation,
//           motor_k = reading_k + offset.motor_k,
//           [th_m5, th_m6] = C_2x3 [motor_1, motor_2, motor_3]  (yaw and roll rows
//           of the wrist coupling),
//   robot   X_BE = X_BF * SolveFk(geometry, l, th_t6, th_m5, th_m6).X_FE
//           (the same templated FK replay runs; only p_BF of X_BF matters here),
//   tracker X_XM = X_XB * X_BE * X_EM  (registration X_XB, tool marker X_EM).
//
// Parameter blocks (Ceres), with the scalar names used in reports and in
// synth-recording's truth.json:
//   geometry (25)        d1 d2 d3 d4, A1.x .. A3.z, U1.x .. U3.z, fulcrum.x/y/z (m)
//   joint_offsets (4)    offset.leg1..3 (m), offset.gross_rotation (rad)
//   motor_offsets (3)    offset.motor1..3 (rad)
//   coupling (6)         coupling.yaw.motor1..3, coupling.roll.motor1..3
//   registration_p (3)   registration.x/y/z (m): p_XB
//   registration_q (4)   registration.rotation: R_XB as an Eigen quaternion
//                        (x, y, z, w), on ceres::EigenQuaternionManifold; its
//                        tangent directions registration.rx/ry/rz are small
//                        rotations about the tracker axes (left-multiplied)
//   tool_p (3)           tool.x/y/z (m): p_EM
//   tool_r (3)           tool.rx/ry/rz (rad): rotation vector of R_EM
#ifndef RTW_CALIBRATION_KINEMATIC_MODEL_H_
#define RTW_CALIBRATION_KINEMATIC_MODEL_H_

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <ceres/jet.h>
#include <ceres/rotation.h>

#include "rtwin/calibration/recording.h"
#include "rtwin/src/geometry.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/src/se3.h"

namespace rtw::calibration {

// Every calibrated quantity, in physical form.
struct KinematicParameters {
  // d1..d4, A_i, U_i and X_BF.p are calibrated; the rest (h, R_BF, strokes,
  // limits, wrist_to_tip) stays as given.
  SlaveGeometry geometry;
  std::array<double, 3> leg_offset{};    // m
  double gross_rotation_offset = 0;      // rad
  std::array<double, 3> motor_offset{};  // rad
  // Yaw and roll rows of the wrist coupling C (rad per motor rad).
  Eigen::Matrix<double, 2, 3> coupling = Eigen::Matrix<double, 2, 3>::Zero();
  Pose<double> X_XB;  // tracker registration
  Pose<double> X_EM;  // tool marker on the distal link
};

// The nominal parameters of the twin: the given geometry and coupling (rows
// yaw and roll), zero offsets, identity registration, and the marker at the
// grasper tip with the axes of E.
KinematicParameters NominalParameters(const SlaveGeometry& geometry,
                                      const Eigen::Matrix3d& coupling);

// The Ceres parameter blocks, in this order.
enum Block {
  kGeometry = 0,
  kJointOffsets,
  kMotorOffsets,
  kCoupling,
  kRegistrationP,
  kRegistrationQ,
  kToolP,
  kToolR,
  kNumBlocks
};
inline constexpr int kBlockSize[kNumBlocks] = {25, 4, 3, 6, 3, 4, 3, 3};
// Tangent dimension of each block (the quaternion has 3).
inline constexpr int kBlockTangent[kNumBlocks] = {25, 4, 3, 6, 3, 3, 3, 3};
inline constexpr int kNumTangent = 50;

struct ParameterBlocks {
  std::array<double, 25> geometry{};
  std::array<double, 4> joint_offsets{};
  std::array<double, 3> motor_offsets{};
  std::array<double, 6> coupling{};
  std::array<double, 3> registration_p{};
  std::array<double, 4> registration_q{0, 0, 0, 1};  // Eigen order x, y, z, w
  std::array<double, 3> tool_p{};
  std::array<double, 3> tool_r{};

  double* block(int b);
  const double* block(int b) const;
};

ParameterBlocks ToBlocks(const KinematicParameters& p);
// `base` supplies what the blocks do not hold (h, R_BF, limits, ...).
KinematicParameters FromBlocks(const ParameterBlocks& b, const KinematicParameters& base);

// One scalar (tangent) direction of the parameter space.
struct TangentParameter {
  std::string name;  // e.g. "A2.y", "registration.rx"
  int block = 0;
  int index = 0;  // within the block's tangent space
  // SI unit as the reports write it: "m" (lengths, leg offsets), "rad"
  // (angle offsets, rotation-vector components), "1" (coupling).
  const char* unit = "";
};

// The kNumTangent tangent parameters, block by block.
const std::vector<TangentParameter>& TangentParameters();
// Index into TangentParameters() of a name; -1 if unknown.
int TangentIndex(const std::string& name);

// Names as reported (registration.rx/ry/rz are reported together as
// "registration.rotation").
std::vector<std::string> ReportedNames();

// The SI unit of a tangent or reported parameter name, from
// TangentParameters(); "registration.rotation" is a unit quaternion [w, x,
// y, z] ("1"; its sigma holds rotation-vector components, rad). Throws
// std::invalid_argument for an unknown name.
std::string ParameterUnit(const std::string& name);

// Jet of the wrist-pose stage: derivatives with respect to the 25 geometry
// values, the 4 joint offsets and (th_m5, th_m6).
using WristJet = ceres::Jet<double, 31>;

// The pose X_BE of the wrist centre in B, templated for jets: joints from the
// readings and offsets. `geometry` holds the 25 geometry values, `offsets`
// the 4 joint offsets, `wrist` = (th_m5, th_m6). Returns false if the FK fails
// (no convergence, singular, out of range of the branch).
template <typename T>
bool WristPose(const SlaveGeometry& base, const RecordingSample& sample, const T* geometry,
               const T* offsets, const T* wrist, std::array<double, 3>* warm_start,
               Pose<T>* X_BE);

// Assigns the 25 geometry values onto a copy of `base`.
template <typename T>
SlaveGeometryT<T> GeometryFromBlock(const SlaveGeometry& base, const T* v) {
  SlaveGeometryT<T> g = base.template Cast<T>();
  g.d1 = v[0];
  g.d2 = v[1];
  g.d3 = v[2];
  g.d4 = v[3];
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 3; ++k) {
      g.p_BoA_B[i][k] = v[4 + 3 * i + k];
      g.p_BoU_B[i][k] = v[13 + 3 * i + k];
    }
  }
  for (int k = 0; k < 3; ++k) g.X_BF.p[k] = v[22 + k];
  return g;
}

// Wrist yaw and roll from the motor readings, offsets and coupling rows.
template <typename T>
std::array<T, 2> WristAngles(const RecordingSample& s, const T* motor_offsets,
                             const T* coupling) {
  std::array<T, 2> out;
  for (int r = 0; r < 2; ++r) {
    out[r] = T(0);
    for (int k = 0; k < 3; ++k) out[r] += coupling[3 * r + k] * (s.motor[k] + motor_offsets[k]);
  }
  return out;
}

// X_XM from X_BE, registration and tool marker blocks.
template <typename T>
Pose<T> MarkerPose(const Pose<T>& X_BE, const T* reg_p, const T* reg_q, const T* tool_p,
                   const T* tool_r) {
  const Eigen::Quaternion<T> q(reg_q[3], reg_q[0], reg_q[1], reg_q[2]);
  const Pose<T> X_XB =
      Pose<T>::Make(q.toRotationMatrix(), Vec3<T>(reg_p[0], reg_p[1], reg_p[2]));
  Mat3<T> R_EM;
  ceres::AngleAxisToRotationMatrix(tool_r, ceres::ColumnMajorAdapter3x3(R_EM.data()));
  const Pose<T> X_EM = Pose<T>::Make(R_EM, Vec3<T>(tool_p[0], tool_p[1], tool_p[2]));
  return X_XB * X_BE * X_EM;
}

// The predicted marker pose in double; false if the FK fails.
bool PredictMarker(const KinematicParameters& p, const RecordingSample& sample,
                   Pose<double>* X_XM, std::array<double, 3>* warm_start = nullptr);

// The joints the model assigns to a sample (offsets and coupling applied).
struct ModelJoints {
  std::array<double, 3> l{};
  double t6 = 0, m5 = 0, m6 = 0;
};
ModelJoints JointsOf(const KinematicParameters& p, const RecordingSample& sample);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_KINEMATIC_MODEL_H_
