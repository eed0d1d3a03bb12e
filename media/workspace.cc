#include "media/workspace.h"

namespace rtw::media {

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
