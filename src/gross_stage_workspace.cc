#include "rtwin/src/gross_stage_workspace.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "rtwin/src/kinematics.h"

namespace rtw {

std::vector<WorkspacePoint> GrossStageWorkspace(const SlaveGeometry& g, const Pose<double>& X_WB,
                                                int per_leg, const Eigen::Vector3d& axis_W,
                                                double half_angle) {
  if (per_leg < 2) throw std::invalid_argument("GrossStageWorkspace: per_leg must be >= 2");
  std::vector<WorkspacePoint> out;
  const Eigen::Vector3d axis = axis_W.normalized();
  FkOptions options;
  options.check_limits = false;
  const auto at = [&](int leg, int k) {
    return g.stroke[leg].lo + (g.stroke[leg].hi - g.stroke[leg].lo) * k / (per_leg - 1);
  };
  for (int a = 0; a < per_leg; ++a) {
    for (int b = 0; b < per_leg; ++b) {
      for (int c = 0; c < per_leg; ++c) {
        // Warm start along the innermost loop: neighbours are close.
        const FkSolution<double> fk = SolveFk(g, {at(0, a), at(1, b), at(2, c)}, 0.0, 0.0, 0.0,
                                              options);
        if (fk.status != Status::kOk || fk.q.m4 <= 0) continue;
        options.warm_start = std::array<double, 3>{fk.q.t[0], fk.q.t[1], fk.q.t[2]};
        // The holder U-joint flipped (th_t4 or th_t5 beyond +-pi/2: the shaft
        // would leave the holder upwards) is not a pose of the mechanism.
        if (std::cos(fk.q.t[3]) < 0 || std::cos(fk.q.t[4]) < 0) continue;
        const Pose<double> X_WE = X_WB * g.X_BF * fk.X_FE;
        WorkspacePoint p;
        p.p_W = X_WE.p;
        // With zero yaw the grasper points along -z_E, down the shaft.
        const Eigen::Vector3d down_shaft = -X_WE.R.col(2);
        const double angle = std::acos(std::clamp(down_shaft.dot(axis), -1.0, 1.0));
        p.in_cone = angle <= g.m5_limits.hi + half_angle;
        out.push_back(p);
      }
      options.warm_start.reset();
    }
  }
  return out;
}

}  // namespace rtw
