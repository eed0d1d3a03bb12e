#include "media/workspace.h"

#include <cmath>

#include "src/kinematics.h"

namespace rtw::media {

std::vector<WorkspacePoint> GrossStageWorkspace(const SlaveGeometry& g, const Pose<double>& X_WB,
                                                int per_leg, const Eigen::Vector3d& axis_W,
                                                double half_angle) {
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

void DrawWorkspace(const std::vector<WorkspacePoint>& points, double radius, mjvScene* scn) {
  const mjtNum size[3] = {radius, radius, radius};
  const mjtNum mat[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  for (const WorkspacePoint& p : points) {
    if (scn->ngeom >= scn->maxgeom) break;
    const float green[4] = {0.1f, 0.85f, 0.3f, 0.8f};
    const float grey[4] = {0.6f, 0.6f, 0.65f, 0.35f};
    mjvGeom* geom = &scn->geoms[scn->ngeom++];
    const mjtNum pos[3] = {p.p_W.x(), p.p_W.y(), p.p_W.z()};
    mjv_initGeom(geom, mjGEOM_SPHERE, size, pos, mat, p.in_cone ? green : grey);
    geom->category = mjCAT_DECOR;
  }
}

}  // namespace rtw::media
