// Drawing of the gross stage's reachable workspace (src/gross_stage_workspace.h)
// in a MuJoCo scene, and `rtwin workspace` as one library call: a still or an
// orbit video of the cloud around the arm.
#ifndef RTW_MEDIA_WORKSPACE_H_
#define RTW_MEDIA_WORKSPACE_H_

#include <functional>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "rtwin/media/renderer.h"
#include "rtwin/src/gross_stage_workspace.h"

namespace rtw::media {

// The workspace itself is kinematics and lives in core.
using rtw::GrossStageWorkspace;
using rtw::WorkspacePoint;

// Colours of the cloud (RGBA): points in the cone, points reachable only.
inline constexpr float kWorkspaceInConeRgba[4] = {0.1f, 0.85f, 0.3f, 0.8f};
inline constexpr float kWorkspaceReachableRgba[4] = {0.6f, 0.6f, 0.65f, 0.35f};

// Adds the points to a scene as small spheres (green: in the cone, grey:
// reachable only), one geom each, as many as the scene has room for (the
// drawing of the first `rtwin workspace`, the benchmark's peer).
void DrawWorkspace(const std::vector<WorkspacePoint>& points, double radius, mjvScene* scene);

// Adds the cloud to a model's spec as two static mesh geoms of the world
// body (named "workspace_in_cone" and "workspace_reachable", no contacts),
// each point an icosahedron of circumradius `radius` (m): two draw calls a
// frame instead of one sphere geom per point. A set without points adds no
// geom.
void AddWorkspaceCloud(mjSpec* spec, const std::vector<WorkspacePoint>& points, double radius);

// How the cloud is drawn: kMesh (AddWorkspaceCloud) or kSpheres
// (DrawWorkspace, one geom per point).
enum class CloudDrawing { kMesh, kSpheres };

// A bad value throws rtw::OptionError naming its field.
struct WorkspaceOptions {
  std::string scene;         // MJCF scene (required)
  std::string arm = "left";  // "left" or "right" (a one-arm scene: its arm)
  int samples = 18;          // grid points per leg stroke: [4, 60]
  double cone_deg = 30;      // half-angle (deg) around straight down: [0, 180]
  int width = 640, height = 480;  // px: [16, 4096], even for a video
  double fps = 30;                // [1, 240]
  double duration = 6;            // s of the orbit: [0.1, 600]
  Quality quality = Quality::kFast;
  int threads = 1;  // [0, 64]; 0: all cores, 1: one thread (as RenderOptions)
  int crf = 20;     // x264, [0, 51]
  CloudDrawing drawing = CloudDrawing::kMesh;
  std::string out;  // .png (a still) or .mp4 (an orbit)
};

struct WorkspaceResult {
  std::string path;
  int points = 0, in_cone = 0;  // the cloud's points; those in the cone
  int frames = 0, width = 0, height = 0, threads = 0;
  // Wall time (s): the frame loop outside encoding, encoding, the call.
  double render_seconds = 0, encode_seconds = 0, total_seconds = 0;
};

// Samples the workspace, renders and writes options.out (atomically).
// Throws rtw::OptionError for a bad option, std::invalid_argument for a bad
// scene, std::runtime_error when nothing is reachable or the output cannot
// be written. `frame_done` as in RenderVideo.
WorkspaceResult RenderWorkspace(const WorkspaceOptions& options,
                                const std::function<void(int done, int total)>& frame_done = nullptr);

}  // namespace rtw::media

#endif  // RTW_MEDIA_WORKSPACE_H_
