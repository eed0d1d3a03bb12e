#include "src/kinematics.h"

#include <ceres/jet.h>

#include "src/kinematics_impl.h"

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
    const Eigen::Vector3d u = (a - g.p_BoB_B[i]).normalized();
    for (int k = 0; k < 3; ++k) J(i, k) = u.dot(w[k].cross(a - q[k]));
  }
  return J;
}

#define RTW_INSTANTIATE_KINEMATICS(T)                                        \
  template MillirobotSolution<T> SolveMillirobotIk<T>(const Pose<T>&, int, bool); \
  template Pose<T> MillirobotFk<T>(const std::array<T, 3>&, const T&,        \
                                   const T&, const T&);                      \
  template std::array<LegSolution<T>, 3> SolveLegs<T>(                       \
      const SlaveGeometryT<T>&, const std::array<T, 3>&, LegModel);          \
  template IkSolution<T> SolveIk<T>(const SlaveGeometryT<T>&, const Pose<T>&, \
                                    const IkOptions&);                       \
  template std::vector<IkSolution<T>> EnumerateIk<T>(                        \
      const SlaveGeometryT<T>&, const Pose<T>&, IkOptions);                  \
  template Pose<T> ChainFk<T>(const SlaveGeometryT<T>&,                      \
                              const std::array<T, 6>&, const T&, const T&);  \
  template FkSolution<T> SolveFk<T>(const SlaveGeometryT<T>&,                \
                                    const std::array<T, 3>&, const T&,       \
                                    const T&, const T&, const FkOptions&);

RTW_INSTANTIATE_KINEMATICS(double)
using Jet1 = ceres::Jet<double, 1>;
RTW_INSTANTIATE_KINEMATICS(Jet1)
using Jet3 = ceres::Jet<double, 3>;
RTW_INSTANTIATE_KINEMATICS(Jet3)
using Jet6 = ceres::Jet<double, 6>;
RTW_INSTANTIATE_KINEMATICS(Jet6)
using Jet7 = ceres::Jet<double, 7>;
RTW_INSTANTIATE_KINEMATICS(Jet7)
using Jet12 = ceres::Jet<double, 12>;
RTW_INSTANTIATE_KINEMATICS(Jet12)

#undef RTW_INSTANTIATE_KINEMATICS

}  // namespace rtw
