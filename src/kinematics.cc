#include "rtwin/src/kinematics.h"

#include "rtwin/src/kinematics_impl.h"
#include "rtwin/src/kinematics_instantiate.h"

namespace rtw {

const char* StatusWord(Status status) {
  switch (status) {
    case Status::kOk: return "ok";
    case Status::kInvalidInput: return "invalid_input";
    case Status::kWristAtPort: return "wrist_at_port";
    case Status::kOutOfReach: return "out_of_reach";
    case Status::kBranchOutOfRange: return "branch_out_of_range";
    case Status::kLegStrokeExceeded: return "leg_stroke_exceeded";
    case Status::kYawOutOfRange: return "yaw_out_of_range";
    case Status::kRollOutOfRange: return "roll_out_of_range";
    case Status::kGrossRotationOutOfRange: return "gross_rotation_out_of_range";
    case Status::kNoConvergence: return "no_convergence";
    case Status::kSingular: return "singular";
  }
  return "unknown";
}

std::optional<Status> StatusFromWord(const std::string& word) {
  for (int k = 0; k <= static_cast<int>(Status::kSingular); ++k) {
    const Status s = static_cast<Status>(k);
    if (word == StatusWord(s)) return s;
  }
  return std::nullopt;
}

Eigen::Matrix3d LegDistanceJacobian(const SlaveGeometry& g,
                                    const std::array<double, 3>& t123) {
  // Spatial axes of b1, b2, b3 at the current configuration; a point a on
  // the link moves with d(a)/d(th_k) = w_k x (a - q_k).
  const Eigen::Matrix3d R1 = RotZ(t123[0]);
  const Eigen::Matrix3d R12 = R1 * RotY(t123[1]);
  const Eigen::Vector3d w[3] = {Eigen::Vector3d::UnitZ(),
                                R1 * Eigen::Vector3d::UnitY(),
                                R12 * Eigen::Vector3d::UnitY()};
  const Eigen::Vector3d q[3] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(),
                                R12 * Eigen::Vector3d(0, 0, g.d3)};
  const Pose<double> E_b = internal::StageMotion(t123, g.d3);
  Eigen::Matrix3d J;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d a = E_b * g.p_BoA_B[i];
    const Eigen::Vector3d u = (a - g.p_BoU_B[i]).normalized();
    for (int k = 0; k < 3; ++k) J(i, k) = u.dot(w[k].cross(a - q[k]));
  }
  return J;
}

RTW_INSTANTIATE_KINEMATICS(double)
// The jet instantiations are in kinematics_jets_*.cc: three translation units
// compile in parallel.

}  // namespace rtw
