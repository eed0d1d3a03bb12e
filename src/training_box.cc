#include "rtwin/src/training_box.h"

#include <cmath>

namespace rtw {

const char* ArmName(Arm arm) { return arm == Arm::kLeft ? "left" : "right"; }

Eigen::Vector3d PortPositionInTarget(Arm arm) {
  // 20 cm from the target at 30 deg from vertical: (+-0.2 sin 30, 0, 0.2 cos 30).
  const double x = 0.2 * std::sin(kPi / 6);
  const double z = 0.2 * std::cos(kPi / 6);
  return {arm == Arm::kLeft ? -x : x, 0.0, z};
}

Pose<double> PortFrameInTarget(Arm arm) {
  const Eigen::Vector3d p = PortPositionInTarget(arm);
  const Eigen::Vector3d z = p.normalized();
  const Eigen::Vector3d y_S = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d x = (arm == Arm::kLeft ? y_S.cross(z) : z.cross(y_S)).normalized();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return Pose<double>::Make(R, p);
}

Pose<double> BaseFrameInTarget(const SlaveGeometry& geometry, Arm arm) {
  return PortFrameInTarget(arm) * geometry.X_BF.inverse();
}

}  // namespace rtw
