#include "rtwin/media/render.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "rtwin/media/frame_queue.h"
#include "rtwin/media/video.h"
#include "rtwin/replay/report.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/json_file.h"
#include "rtwin/src/base/text.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/simulation.h"

namespace rtw::media {
namespace {


// One sample of a kinematic replay (joints_<arm>.csv of rtwin replay).
struct ReplaySample {
  double t;
  std::string status;
  twin::ActuatedJoints q;
};

// The trials of one joints_<arm>.csv (replay::ReadReplayJoints, next to its
// writer) as actuated joints, in file order.
std::vector<std::pair<std::string, std::vector<ReplaySample>>> ReadReplayTrials(
    const std::string& path) {
  std::vector<std::pair<std::string, std::vector<ReplaySample>>> out;
  for (const replay::ReplayJointsSample& r : replay::ReadReplayJoints(path)) {
    if (out.empty() || out.back().first != r.trial) out.emplace_back(r.trial, std::vector<ReplaySample>{});
    ReplaySample s;
    s.t = r.t;
    s.status = r.status;
    s.q = twin::ActuatedFromIk(r.q);
    out.back().second.push_back(s);
  }
  return out;
}

struct Trace {
  std::vector<Eigen::Vector3d> points;
  std::vector<bool> bad;
};

// kFull: capsules of 0.6 mm; kFast: lines of 2 px (one primitive a segment,
// not a tessellated capsule: the traces were most of a fast frame's vertices).
void DrawTrace(const Trace& trace, Quality quality, mjvScene* scn) {
  for (std::size_t i = 1; i < trace.points.size(); ++i) {
    if (scn->ngeom >= scn->maxgeom) return;
    mjvGeom* g = &scn->geoms[scn->ngeom++];
    const float ok[4] = {0.2f, 0.9f, 1.0f, 1.0f}, bad[4] = {1.0f, 0.15f, 0.1f, 1.0f};
    mjv_initGeom(g, mjGEOM_NONE, nullptr, nullptr, nullptr, trace.bad[i] ? bad : ok);
    const Eigen::Vector3d& a = trace.points[i - 1];
    const Eigen::Vector3d& b = trace.points[i];
    if (quality == Quality::kFast) {
      mjv_connector(g, mjGEOM_LINE, 2.0, a.data(), b.data());
    } else {
      mjv_connector(g, mjGEOM_CAPSULE, 0.0006, a.data(), b.data());
    }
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
  range(o.threads, 0, 64, "threads");
  if (!o.trial.empty() && o.replay.empty()) {
    throw OptionError("trial", "picks a trial of a replay folder: give the folder too");
  }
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
    t_end = 0;
    std::vector<std::string> names;  // the folder's trials, in file order
    std::vector<std::vector<std::pair<std::string, std::vector<ReplaySample>>>> per_arm(arms.size());
    for (std::size_t k = 0; k < arms.size(); ++k) {
      const std::string side =
          arms[k].prefix.empty() ? "left" : arms[k].prefix.substr(0, arms[k].prefix.size() - 1);
      const std::string path = o.replay + "/joints_" + side + ".csv";
      if (!std::filesystem::exists(path)) continue;
      per_arm[k] = ReadReplayTrials(path);
      for (const auto& [name, samples] : per_arm[k]) {
        if (std::find(names.begin(), names.end(), name) == names.end()) names.push_back(name);
      }
    }
    if (names.empty()) {
      throw std::invalid_argument(o.replay + ": no joints_left.csv or joints_right.csv");
    }
    std::string list;
    for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
    std::string trial = o.trial;
    if (trial.empty()) {
      if (names.size() > 1) {
        throw OptionError("trial", fmt::format("{} holds {} trials ({}): pick one", o.replay,
                                               names.size(), list));
      }
      trial = names.front();
    } else if (std::find(names.begin(), names.end(), trial) == names.end()) {
      throw OptionError("trial", fmt::format("'{}' is not a trial of {} (it has: {})", trial,
                                             o.replay, list));
    }
    for (std::size_t k = 0; k < arms.size(); ++k) {
      for (auto& [name, samples] : per_arm[k]) {
        if (name != trial) continue;
        replay[k] = std::move(samples);
        t_end = std::max(t_end, replay[k].back().t);
      }
    }
    // The folder's one trial: its report's name (the joints files of older
    // folders carry none).
    result.title = "replay " + (o.trial.empty() && names.size() == 1 && names.front().empty()
                                    ? ReplayTitle(o.replay)
                                    : trial);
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
  // A camera the scene lacks: a fault of that file (or of --camera), named.
  auto camera = [&](const std::string& name) {
    try {
      return FixedCamera(m, name);
    } catch (const std::invalid_argument& e) {
      throw InputError(o.scene, 0, 0, e.what());
    }
  };
  const mjvCamera cam_lap = camera(both ? "laparoscope" : single_name);
  const mjvCamera cam_over = both ? camera("overview") : cam_lap;
  const int frame_width = (both ? 2 * o.width : o.width) + kRenderPanelWidth;
  std::unique_ptr<VideoWriter> video;
  if (!png) {
    VideoOptions vo;
    vo.fps = o.fps;
    vo.crf = o.crf;
    video = std::make_unique<VideoWriter>(o.out, frame_width, o.height, vo);
  }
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
  FrameSink sink(std::move(video), o.out, frames, frame_done);
  const int threads = png ? 1 : RenderThreads(o.threads);
  FrameQueue queue(
      threads,
      [&] { return std::make_unique<Renderer>(m, o.width, o.height, 20000, o.quality, kRenderPanelWidth); },
      [&](const Image& frame) { sink(frame); });
  // One copy of the data per frame in flight (slot f % capacity).
  std::vector<twin::DataPtr> slots;
  for (int i = 0; i < queue.capacity(); ++i) slots.push_back(twin::MakeData(m));
  std::vector<Trace> traces(arms.size());
  const auto t_loop = Clock::now();
  for (int f = 0; f < frames; ++f) {
    const double t = png ? duration : f / o.fps;
    Panel panel;
    panel.text = fmt::format("t = {:.2f} s\n{}", t, result.title);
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
        status_line += fmt::format("{}{} IK: {}", status_line.empty() ? "\n" : ", ", side, s.status);
        const SlaveGeometry& g = geoms[k];
        constexpr double kDeg = 180.0 / kPi;
        const auto deg = [&](const std::string& name, double x, const Range& r) {
          panel.gauges.push_back({side + " " + name, x * kDeg, r.lo * kDeg, r.hi * kDeg, "deg", 1});
        };
        deg("yaw m5", s.q.m5, g.m5_limits);
        deg("roll m6", s.q.m6, g.m6_limits);
        deg("gross t6", s.q.t6, g.t6_limits);
        for (int i = 0; i < 3; ++i) {
          panel.gauges.push_back({fmt::format("{} leg l{}", side, i + 1), s.q.l[i] * 1e3,
                                  g.stroke[i].lo * 1e3, g.stroke[i].hi * 1e3, "mm", 1});
        }
        if (std::isfinite(s.q.m5) && s.q.m5 < 5.0 * kPi / 180) {
          panel.warning = fmt::format("{} arm near the yaw singularity", side);
        }
        traces[k].bad.push_back(!ok);
      }
      panel.text += status_line;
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
    mjData* data = slots[f % queue.capacity()].get();
    mj_copyData(data, m, d.get());
    queue.Submit([data, traces, panel = std::move(panel), both, &cam_lap, &cam_over,
                  quality = o.quality](Renderer& r, Image* out) {
      const auto decorate = [&](mjvScene* scn) {
        for (const Trace& tr : traces) DrawTrace(tr, quality, scn);
      };
      Image a, b, side;
      r.Render(data, cam_lap, &a, decorate, nullptr);
      if (both) r.Render(data, cam_over, &b, decorate, nullptr);
      r.RenderPanel(panel, kRenderPanelWidth, &side);
      *out = both ? SideBySide({&a, &b, &side}) : SideBySide({&a, &side});
    });
  }
  queue.Finish();
  result.render_seconds = Seconds(t_loop, Clock::now()) - sink.encode_seconds();
  sink.Finish();
  result.encode_seconds = sink.encode_seconds();
  result.frames = frames;
  result.width = frame_width;
  result.height = o.height;
  result.threads = threads;
  result.total_seconds = Seconds(t_start, Clock::now());
  return result;
}

}  // namespace rtw::media
