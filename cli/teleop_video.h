// The video of `rtwin teleop run --video` (docs/teleop.md, "Video"): frames
// sampled from the running palpation trial at the video rate through its
// TrialObserver, rendered headless (media::Renderer) with the force arrows,
// encoded by ffmpeg (media::VideoWriter).
#ifndef RTW_CLI_TELEOP_VIDEO_H_
#define RTW_CLI_TELEOP_VIDEO_H_

#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "rtwin/media/frame_queue.h"
#include "rtwin/media/renderer.h"
#include "rtwin/media/video.h"
#include "rtwin/experiments/palpation_trial.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/palpation.h"

namespace rtw::cli {

struct TrialVideoOptions {
  int width = 320, height = 240;  // px, even
  double fps = 15;
  int crf = 23;
  media::Quality quality = media::Quality::kFast;
  int threads = 0;  // rendering threads (media::FrameQueue): 0 all cores, 1 the trial's thread
  double arrow_mm_per_newton = 30.0;  // arrow length per N of force
  std::string title;                  // the overlay's second line
};

// Width (px) of the side panel right of the view: time, phase, title and the
// two forces with their scale.
inline constexpr int kTrialVideoPanelWidth = 224;
// The force gauges' scale (N).
inline constexpr double kTrialVideoForceScale = 5.0;

// Force-arrow colours (RGBA) of the video: the environment force on the probe
// and the operator's hand force on the master.
inline constexpr float kEnvironmentArrowRgba[4] = {0.1f, 0.85f, 0.15f, 1.0f};
inline constexpr float kOperatorArrowRgba[4] = {1.0f, 0.5f, 0.0f, 1.0f};

// The video's changes to its copy of a palpation scene's model: the gel
// (flex) translucent, alpha 0.4, so that the rod shows through it, and the
// probe's geoms at alpha 0.4, so that nothing hides the arrows at its tip.
void PrepareVideoModel(const twin::PalpationScene& scene, mjModel* copy);

class TrialVideo {
 public:
  // Opens the renderers (throws std::runtime_error without an OpenGL
  // context) and ffmpeg for `path`. The renderer draws a copy of the scene's
  // model (its visual settings changed: translucent gel and probe), never
  // the trial's.
  TrialVideo(const twin::PalpationScene& scene, const std::string& path, const TrialVideoOptions& options);
  // The TrialObserver: renders a frame when the controller's last period
  // reaches the next frame time (frame f at f / fps s), from a copy of `data`
  // (rendered on the queue's threads; encoded in order).
  void Observe(const mjData* data, const experiments::PalpationTrialController& controller);
  // Closes the video (renamed into place).
  void Finish();

  int frames() const { return video_->frames(); }
  int frame_width() const { return opt_.width + kTrialVideoPanelWidth; }  // view + panel, px
  const std::string& camera() const { return camera_name_; }
  double render_seconds() const { return render_s_; }
  double encode_seconds() const { return encode_s_; }

  // The scene's arrows for one sample, arrow_mm_per_newton mm per N, at the
  // probe tip: F_e starting there (the gel pushes the probe), F_h of the
  // hand on the master ending there (the operator pushes), so that a
  // transparent teleoperator shows two equal, opposite arrows side by side.
  // Both are moved 13 mm towards -y (the camera's side, in front of the probe
  // and the tool) and 8 mm apart along x (F_e at -x); forces under 0.02 N
  // are not drawn.
  static void DrawForces(const experiments::TrialSample& s, double mm_per_newton, mjvScene* scene);

 private:
  TrialVideoOptions opt_;
  twin::ModelPtr model_;  // the render copy
  twin::DataPtr data_;    // the frame's copy of the trial's data
  mjvCamera camera_;
  std::string camera_name_;
  std::unique_ptr<media::VideoWriter> video_;
  std::vector<twin::DataPtr> slots_;          // the data of the frames in flight
  std::unique_ptr<media::FrameQueue> queue_;  // last: stopped before what it uses goes
  double dt_;
  int next_frame_ = 0;
  double render_s_ = 0, encode_s_ = 0;
};

}  // namespace rtw::cli

#endif  // RTW_CLI_TELEOP_VIDEO_H_
