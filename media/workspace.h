// Drawing of the gross stage's reachable workspace (src/gross_stage_workspace.h)
// in a MuJoCo scene.
#ifndef RTW_MEDIA_WORKSPACE_H_
#define RTW_MEDIA_WORKSPACE_H_

#include <vector>

#include <mujoco/mujoco.h>

#include "src/gross_stage_workspace.h"

namespace rtw::media {

// The workspace itself is kinematics and lives in core.
using rtw::GrossStageWorkspace;
using rtw::WorkspacePoint;

// Adds the points to a scene as small spheres (green: in the cone, grey:
// reachable only), as many as the scene has room for.
void DrawWorkspace(const std::vector<WorkspacePoint>& points, double radius, mjvScene* scene);

}  // namespace rtw::media

#endif  // RTW_MEDIA_WORKSPACE_H_
