// A built-in bimanual suturing motion in the training box, for the demo and
// benchmarks when no tracked trial is at hand.
//
// The right arm drives a 26 mm semicircular needle (radius 26/pi mm) through
// entry and exit points 1 cm apart on a horizontal target: it approaches the
// entry point, rotates the grasper about the needle's centre (an axis along
// x_S, 6.6 mm above the surface) by 140 deg, then pulls the suture up and to
// the side. The left arm holds the tissue beside the exit point and then takes
// the needle. Motions between key poses follow minimum-jerk profiles.
// Deterministic: no randomness.
#ifndef RTW_SRC_DEMO_TRAJECTORY_H_
#define RTW_SRC_DEMO_TRAJECTORY_H_

#include <vector>

#include "rtwin/src/geometry.h"
#include "rtwin/src/training_box.h"

namespace rtw {

struct TimedPose {
  double t = 0;     // s
  Pose<double> X;   // pose (frames depend on the function)
};

// Grasper-tip poses X_ST of one arm in the target frame S, sampled at `rate`
// (Hz) over `duration` (s).
std::vector<TimedPose> DemoTipTrajectory(Arm arm, double duration = 10.0,
                                         double rate = 100.0);

// The same motion as wrist-centre poses X_FE of the arm's port, ready for IK.
std::vector<TimedPose> DemoWristTrajectory(const SlaveGeometry& geometry, Arm arm,
                                           double duration = 10.0,
                                           double rate = 100.0);

}  // namespace rtw

#endif  // RTW_SRC_DEMO_TRAJECTORY_H_
