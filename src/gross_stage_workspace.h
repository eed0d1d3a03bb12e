// The reachable workspace of the gross stage (thesis Fig. 2.11): the region of
// wrist-centre positions bounded by the six surfaces of minimum and maximum
// leg length, sampled densely, and the subset from which the grasper can
// point within a cone around a given direction. Pure kinematics (no MuJoCo);
// media/workspace.h draws it.
#ifndef RTW_SRC_GROSS_STAGE_WORKSPACE_H_
#define RTW_SRC_GROSS_STAGE_WORKSPACE_H_

#include <vector>

#include <Eigen/Core>

#include "rtwin/src/geometry.h"
#include "rtwin/src/se3.h"

namespace rtw {

struct WorkspacePoint {
  Eigen::Vector3d p_W;   // wrist centre in the world (m)
  bool in_cone = false;  // the grasper can point within the cone from here
};

// Samples leg lengths on a grid of `per_leg`^3 points over the strokes, solves
// the FK (zero gross rotation, yaw and roll) and keeps the converged
// configurations with positive insertion and the holder U-joint within
// +-pi/2 (the IK's feasible branch), as seen from the world through
// X_WB (the arm's base in the world). The grasper's reachable directions are
// the cone of half-angle yaw_max around the shaft (roll turns it fully), so a
// point is in the cone set when angle(shaft, axis_W) <= yaw_max + half_angle.
// per_leg >= 2.
std::vector<WorkspacePoint> GrossStageWorkspace(const SlaveGeometry& geometry,
                                                const Pose<double>& X_WB, int per_leg,
                                                const Eigen::Vector3d& axis_W,
                                                double half_angle);

}  // namespace rtw

#endif  // RTW_SRC_GROSS_STAGE_WORKSPACE_H_
