// The training-box suturing setup of thesis sec. 3.3.1 (docs/kinematics.md):
// target at the origin of S (z up for a horizontal target), left and right
// ports 20 cm apart and 20 cm from the target, tool axes 30 deg from vertical,
// each base mounted so that its zero configuration points the tool at the
// target.
#ifndef RTW_SRC_TRAINING_BOX_H_
#define RTW_SRC_TRAINING_BOX_H_

#include <string>

#include "rtwin/src/geometry.h"
#include "rtwin/src/se3.h"

namespace rtw {

enum class Arm { kLeft = 0, kRight = 1 };

const char* ArmName(Arm arm);  // "left" / "right"

// Port (origin of F) of the arm in S (m).
Eigen::Vector3d PortPositionInTarget(Arm arm);

// X_SF: z_F = unit(port - target), y_F = z_F x x_F, and x_F = unit(y_S x z_F)
// for the left arm, unit(z_F x y_S) for the right: each base stands outside
// its own side of the box (B is on the -x_F side of its port), the right arm
// the left one turned 180 deg about the vertical through the target (mirrored).
Pose<double> PortFrameInTarget(Arm arm);

// X_SB = X_SF X_BF^-1 for the arm's geometry.
Pose<double> BaseFrameInTarget(const SlaveGeometry& geometry, Arm arm);

}  // namespace rtw

#endif  // RTW_SRC_TRAINING_BOX_H_
