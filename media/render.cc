#include "media/render.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "media/video.h"
#include "replay/report.h"
#include "src/base/errors.h"
#include "src/base/json_file.h"
#include "src/base/text.h"
#include "twin/arm_binding.h"
#include "twin/model.h"
#include "twin/simulation.h"

namespace rtw::media {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// One sample of a kinematic replay (joints_<arm>.csv of rtwin replay).
struct ReplaySample {
  double t;
  std::string status;
  twin::ActuatedJoints q;
};

// The replay's joints_<arm>.csv (replay::ReadReplayJoints, next to its
// writer) as actuated joints.
std::vector<ReplaySample> ReadReplayJoints(const std::string& path) {
  std::vector<ReplaySample> out;
  for (const replay::ReplayJointsSample& r : replay::ReadReplayJoints(path)) {
    ReplaySample s;
    s.t = r.t;
    s.status = r.status;
    s.q = twin::ActuatedFromIk(r.q);
    out.push_back(s);
  }
  return out;
}

// Margin of x inside [lo, hi] as a fraction of the half range (0 at a limit).
double Margin(double x, const Range& r) {
  const double half = 0.5 * (r.hi - r.lo);
  return std::clamp(std::min(x - r.lo, r.hi - x) / half, -1.0, 1.0);
}

struct Trace {
  std::vector<Eigen::Vector3d> points;
  std::vector<bool> bad;
};

void DrawTrace(const Trace& trace, mjvScene* scn) {
  for (std::size_t i = 1; i < trace.points.size(); ++i) {
    if (scn->ngeom >= scn->maxgeom) return;
    mjvGeom* g = &scn->geoms[scn->ngeom++];
    const float ok[4] = {0.2f, 0.9f, 1.0f, 1.0f}, bad[4] = {1.0f, 0.15f, 0.1f, 1.0f};
    mjv_initGeom(g, mjGEOM_NONE, nullptr, nullptr, nullptr, trace.bad[i] ? bad : ok);
    const Eigen::Vector3d& a = trace.points[i - 1];
    const Eigen::Vector3d& b = trace.points[i];
    mjv_connector(g, mjGEOM_CAPSULE, 0.0006, a.data(), b.data());
    g->category = mjCAT_DECOR;
  }
}

// The trial name(s) from DIR/report.json for the video title; the folder's
// name when the report has none.
std::string ReplayTitle(const std::string& dir) {
  const std::string path = dir + "/report.json";
  if (!std::filesystem::exists(path)) return Stem(dir);
  const nlohmann::json report = ReadJsonFile(path, "replay report");
  const auto trials = report.find("trials");
  if (trials == report.end() || !trials->is_array() || trials->empty()) return Stem(dir);
  const nlohmann::json& first = trials->front();
  const std::string name = first.is_object() && first.contains("name") && first["name"].is_string()
                               ? first["name"].get<std::string>()
                               : Stem(dir);
  return trials->size() == 1 ? name : fmt::format("{} and {} more", name, trials->size() - 1);
}

void CheckOptions(const RenderOptions& o) {
  if (!HasExtension(o.out, ".png") && !HasExtension(o.out, ".mp4")) {
    throw OptionError("out", fmt::format("give a .mp4 or .png file, not '{}'", o.out));
  }
  if (!o.replay.empty() && !o.joints.empty()) {
    throw OptionError("joints", "not with a replay folder: give one of the two");
  }
  if (o.scene.empty()) throw OptionError("scene", "give the MJCF scene");
  if (o.camera.view == CameraView::kNamed && o.camera.name.empty()) {
    throw OptionError("camera", "give the name of a camera of the model");
  }
  const auto range = [](double x, double lo, double hi, const char* field) {
    if (!(x >= lo && x <= hi)) {
      throw OptionError(field, fmt::format("must be in [{}, {}] (got {})", lo, hi, x));
    }
  };
  range(o.width, 16, 4096, "width");
  range(o.height, 16, 4096, "height");
  range(o.fps, 1, 240, "fps");
  if (o.duration >= 0 || std::isnan(o.duration)) range(o.duration, 0, 3600, "duration");
  range(o.crf, 0, 51, "crf");
  CheckVideoTarget(o.out);  // before the scene is loaded and rendered
}

}  // namespace

RenderCamera RenderCameraFromWord(const std::string& word) {
  if (word == "laparoscope") return {CameraView::kLaparoscope, ""};
  if (word == "overview") return {CameraView::kOverview, ""};
  if (word == "both") return {CameraView::kBoth, ""};
  return {CameraView::kNamed, word};
}

Quality ParseQualityWord(const std::string& word, const char* option) {
  if (word == "fast") return Quality::kFast;
  if (word == "full") return Quality::kFull;
  throw std::invalid_argument(fmt::format("{} '{}': expected fast or full", option, word));
}

RenderResult RenderVideo(const RenderOptions& o,
                         const std::function<void(int done, int total)>& frame_done) {
  const auto t_start = Clock::now();
  CheckOptions(o);
  const bool png = HasExtension(o.out, ".png");
  twin::ModelPtr model = twin::LoadModel(o.scene);
  mjModel* m = model.get();
  twin::DataPtr d = twin::MakeData(m);
  const int key = mj_name2id(m, mjOBJ_KEY, "home");
  if (key >= 0) mj_resetDataKeyframe(m, d.get(), key);
  std::vector<twin::ArmBinding> arms;
  std::vector<SlaveGeometry> geoms;
  for (const std::string& p : twin::ArmPrefixes(m)) {
    arms.push_back(twin::BindArm(m, p));
    geoms.push_back(twin::GeometryFromModel(m, arms.back()));
  }
  // Inputs.
  std::vector<std::vector<ReplaySample>> replay(arms.size());
  std::vector<twin::ArmTrajectory> trajectories(arms.size());
  double t_end = 2.0;
  RenderResult result;
  result.path = o.out;
  result.title = "home pose";
  if (!o.replay.empty()) {
    result.title = "replay " + ReplayTitle(o.replay);
    t_end = 0;
    for (std::size_t k = 0; k < arms.size(); ++k) {
      const std::string side =
          arms[k].prefix.empty() ? "left" : arms[k].prefix.substr(0, arms[k].prefix.size() - 1);
      const std::string path = o.replay + "/joints_" + side + ".csv";
      if (!std::filesystem::exists(path)) continue;
      replay[k] = ReadReplayJoints(path);
      t_end = std::max(t_end, replay[k].back().t);
    }
    if (t_end == 0) {
      throw std::invalid_argument(o.replay + ": no joints_left.csv or joints_right.csv");
    }
  } else if (!o.joints.empty()) {
    result.title = "simulation " + Stem(o.joints);
    trajectories = twin::ReadJointTrajectories(o.joints, arms, &t_end);
  }
  const double duration = o.duration >= 0 ? o.duration : t_end;
  const int frames = png ? 1 : std::max(1, static_cast<int>(std::lround(duration * o.fps)));

  // Rendering and output.
  const bool both = o.camera.view == CameraView::kBoth;
  const std::string single_name = o.camera.view == CameraView::kNamed      ? o.camera.name
                                  : o.camera.view == CameraView::kOverview ? "overview"
                                                                           : "laparoscope";
  Renderer renderer(m, o.width, o.height, 20000, o.quality);
  const mjvCamera cam_lap = FixedCamera(m, both ? "laparoscope" : single_name);
  const mjvCamera cam_over = both ? FixedCamera(m, "overview") : cam_lap;
  const mjvCamera& single = cam_lap;
  std::unique_ptr<VideoWriter> video;
  if (!png) {
    VideoOptions vo;
    vo.fps = o.fps;
    vo.crf = o.crf;
    video = std::make_unique<VideoWriter>(o.out, both ? 2 * o.width : o.width, o.height, vo);
  }
  std::vector<Trace> traces(arms.size());
  Image frame, left, right;
  twin::DataPtr scratch = twin::MakeData(m);
  const bool simulate = o.replay.empty();
  // Simulated: the twin follows the trajectories through the stepping loop,
  // started at the first samples like `sim` (an unreachable start is an error).
  twin::TrajectoryController controller(trajectories);
  twin::SteppingLoop loop(m, d.get(), arms, &controller);
  if (simulate) {
    const twin::StartStatus started =
        loop.StartAtRest(geoms, twin::TrajectoryStarts(arms, trajectories, d->qpos));
    if (!started.ok()) {
      throw std::invalid_argument(fmt::format("{}: arm '{}': first sample is not reachable: {}",
                                              o.joints, arms[started.arm].prefix,
                                              StatusWord(started.status)));
    }
  }
  for (int f = 0; f < frames; ++f) {
    const double t = png ? duration : f / o.fps;
    Overlay overlay;
    overlay.text.left_top = fmt::format("t = {:.2f} s\n{}", t, result.title);
    if (simulate) {
      loop.StepUntil(t);  // physics up to the frame time, servo at every step
      mj_forward(m, d.get());
    } else {
      std::string status_line;
      for (std::size_t k = 0; k < arms.size(); ++k) {
        if (replay[k].empty()) continue;
        const auto it = std::upper_bound(replay[k].begin(), replay[k].end(), t,
                                         [](double x, const ReplaySample& s) { return x < s.t; });
        const ReplaySample& s = it == replay[k].begin() ? *it : *(it - 1);
        const bool ok = s.status == "ok";
        if (std::isfinite(s.q.l[0])) {
          twin::FullQpos(m, scratch.get(), arms[k], geoms[k], s.q, d->qpos);
        }
        const std::string side = arms[k].prefix.substr(0, arms[k].prefix.size() - 1);
        status_line += fmt::format("{}{}: {}", status_line.empty() ? "" : "\n", side, s.status);
        const SlaveGeometry& g = geoms[k];
        if (std::isfinite(s.q.m5)) {
          overlay.bars.push_back(
              {side + " yaw", Margin(s.q.m5, g.m5_limits), !g.m5_limits.Contains(s.q.m5)});
          overlay.bars.push_back(
              {side + " roll", Margin(s.q.m6, g.m6_limits), !g.m6_limits.Contains(s.q.m6)});
          overlay.bars.push_back(
              {side + " gross", Margin(s.q.t6, g.t6_limits), !g.t6_limits.Contains(s.q.t6)});
          for (int i = 0; i < 3; ++i) {
            overlay.bars.push_back({fmt::format("{} leg{}", side, i + 1),
                                    Margin(s.q.l[i], g.stroke[i]),
                                    !g.stroke[i].Contains(s.q.l[i])});
          }
          if (s.q.m5 < 5.0 * kPi / 180) {
            overlay.text.left_bottom = fmt::format("{} arm near the yaw singularity", side);
            overlay.text.warning = true;
          }
        }
        traces[k].bad.push_back(!ok);
      }
      overlay.text.right_top = status_line;
      mj_forward(m, d.get());
    }
    // Tool-tip traces from MuJoCo's sites.
    for (std::size_t k = 0; k < arms.size(); ++k) {
      const double* p = d->site_xpos + 3 * arms[k].site_tip;
      traces[k].points.emplace_back(p[0], p[1], p[2]);
      if (traces[k].bad.size() < traces[k].points.size()) traces[k].bad.push_back(false);
      // The last few seconds only: every segment is a geom to draw.
      constexpr std::size_t kTraceLength = 120;
      if (traces[k].points.size() > kTraceLength) {
        traces[k].points.erase(traces[k].points.begin());
        traces[k].bad.erase(traces[k].bad.begin());
      }
    }
    const auto decorate = [&](mjvScene* scn) {
      for (const Trace& tr : traces) DrawTrace(tr, scn);
    };
    const auto t0 = Clock::now();
    if (both) {
      renderer.Render(d.get(), cam_lap, &left, decorate, &overlay);
      renderer.Render(d.get(), cam_over, &right, decorate, nullptr);
      frame = SideBySide(left, right);
    } else {
      renderer.Render(d.get(), single, &frame, decorate, &overlay);
    }
    const auto t1 = Clock::now();
    if (video) video->AddFrame(frame);
    result.render_seconds += Seconds(t0, t1);
    result.encode_seconds += Seconds(t1, Clock::now());
    if (frame_done) frame_done(f + 1, frames);
  }
  const auto t_enc = Clock::now();
  if (video) {
    video->Finish();
  } else {
    WritePng(o.out, frame);
  }
  result.encode_seconds += Seconds(t_enc, Clock::now());
  result.frames = frames;
  result.width = frame.width;
  result.height = frame.height;
  result.total_seconds = Seconds(t_start, Clock::now());
  return result;
}

}  // namespace rtw::media
