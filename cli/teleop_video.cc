#include "cli/teleop_video.h"

#include <chrono>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/teleop/bilateral.h"

namespace rtw::cli {
namespace {

using media::Clock;
using media::Seconds;

// Translucent, so that the rod shows through the gel and the environment
// force's arrow through the probe (render copy of the model only).
constexpr float kGelAlpha = 0.4f, kProbeAlpha = 0.4f;
constexpr double kArrowWidth = 0.0025;       // m, shaft
// Both arrows are drawn in front of the probe (towards -y, the side of the
// laparoscope and of the orbit camera), each kArrowSideOffset to one side
// along x, so that neither the tool nor the other arrow hides them.
constexpr double kArrowFrontOffset = 0.013, kArrowSideOffset = 0.004;  // m
constexpr double kMinArrowForce = 0.02;      // N: shorter arrows are not drawn

}  // namespace

void PrepareVideoModel(const twin::PalpationScene& scene, mjModel* m) {
  if (scene.flex >= 0) m->flex_rgba[4 * scene.flex + 3] = kGelAlpha;
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->geom_bodyid[g] == scene.probe.body) m->geom_rgba[4 * g + 3] = kProbeAlpha;
  }
}

TrialVideo::TrialVideo(const twin::PalpationScene& scene, const std::string& path, const TrialVideoOptions& options)
    : opt_(options), dt_(scene.model->opt.timestep) {
  model_.reset(mj_copyModel(nullptr, scene.model.get()));
  if (!model_) throw std::runtime_error("cannot copy the scene's model for rendering");
  data_ = twin::MakeData(model_.get());
  mjModel* m = model_.get();
  PrepareVideoModel(scene, m);
  if (mj_name2id(m, mjOBJ_CAMERA, "laparoscope") >= 0) {
    camera_ = media::FixedCamera(m, "laparoscope");
    camera_name_ = "laparoscope";
  } else {
    // A scene without a laparoscope: a free camera on the gel well, from the
    // side and above (the laparoscope's side, -y).
    camera_ = media::OrbitCamera(scene.gel.p_WoGel_W.data(), 0.22, -35.0, 90.0);
    camera_name_ = "orbit on the gel";
  }
  media::VideoOptions vo;
  vo.fps = opt_.fps;
  vo.crf = opt_.crf;
  video_ = std::make_unique<media::VideoWriter>(path, frame_width(), opt_.height, vo);
  queue_ = std::make_unique<media::FrameQueue>(
      media::RenderThreads(opt_.threads),
      [this, m] {
        return std::make_unique<media::Renderer>(m, opt_.width, opt_.height, 2000, opt_.quality,
                                                 kTrialVideoPanelWidth);
      },
      [this](const media::Image& frame) {
        const auto t0 = Clock::now();
        video_->AddFrame(frame);
        encode_s_ += Seconds(t0, Clock::now());
      });
  for (int i = 0; i < queue_->capacity(); ++i) slots_.push_back(twin::MakeData(m));
}

void TrialVideo::DrawForces(const experiments::TrialSample& s, double mm_per_newton, mjvScene* scene) {
  const double scale = 1e-3 * mm_per_newton;  // m per N
  const Eigen::Vector3d side(kArrowSideOffset, 0.0, 0.0), front(0.0, -kArrowFrontOffset, 0.0);
  if (s.env_force.norm() >= kMinArrowForce) {
    const Eigen::Vector3d from = s.tip + front - side, to = from + scale * s.env_force;
    media::AddArrow(scene, from.data(), to.data(), kArrowWidth, kEnvironmentArrowRgba);
  }
  if (s.hand_force.norm() >= kMinArrowForce) {
    const Eigen::Vector3d to = s.tip + front + side, from = to - scale * s.hand_force;
    media::AddArrow(scene, from.data(), to.data(), kArrowWidth, kOperatorArrowRgba);
  }
}

void TrialVideo::Observe(const mjData* data, const experiments::PalpationTrialController& controller) {
  const experiments::TrialSample& s = controller.last_sample();
  if (s.t + 0.5 * dt_ < next_frame_ / opt_.fps) return;
  const auto t0 = Clock::now();
  const double encode_before = encode_s_;
  mjData* copy = slots_[next_frame_ % queue_->capacity()].get();
  mj_copyData(copy, model_.get(), data);
  media::Panel panel;
  panel.text = fmt::format("t = {:.2f} s\nphase: {}{}\n{}\narrows: {:g} mm per N", s.t,
                           teleop::PhaseName(s.phase), s.contact ? ", contact" : "", opt_.title,
                           opt_.arrow_mm_per_newton);
  panel.gauges.push_back({"F_e green", s.env_force.norm(), 0.0, kTrialVideoForceScale, "N", 2, false});
  panel.gauges.push_back({"F_h orange", s.hand_force.norm(), 0.0, kTrialVideoForceScale, "N", 2, false});
  const double mm_per_newton = opt_.arrow_mm_per_newton;
  const mjvCamera camera = camera_;
  queue_->Submit([copy, s, panel = std::move(panel), mm_per_newton, camera](media::Renderer& r,
                                                                            media::Image* out) {
    media::Image view, side;
    r.Render(copy, camera, &view, [&](mjvScene* scn) { DrawForces(s, mm_per_newton, scn); });
    r.RenderPanel(panel, kTrialVideoPanelWidth, &side);
    *out = media::SideBySide(view, side);
  });
  // The time on the trial's thread, less the encoder's (the sink's) share.
  render_s_ += Seconds(t0, Clock::now()) - (encode_s_ - encode_before);
  ++next_frame_;
}

void TrialVideo::Finish() {
  const auto t0 = Clock::now();
  const double encode_before = encode_s_;
  queue_->Finish();
  render_s_ += Seconds(t0, Clock::now()) - (encode_s_ - encode_before);
  const auto t1 = Clock::now();
  video_->Finish();
  encode_s_ += Seconds(t1, Clock::now());
}

}  // namespace rtw::cli
