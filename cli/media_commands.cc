#include "cli/media_commands.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/common.h"
#include "media/renderer.h"
#include "media/video.h"
#include "media/workspace.h"
#include "replay/report.h"
#include "src/base/csv.h"
#include "src/base/json_file.h"
#include "src/base/text.h"
#include "twin/arm_binding.h"
#include "twin/model.h"
#include "twin/simulation.h"

namespace rtw::cli {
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
  const std::string name =
      first.is_object() && first.contains("name") && first["name"].is_string()
          ? first["name"].get<std::string>()
          : Stem(dir);
  return trials->size() == 1 ? name : fmt::format("{} and {} more", name, trials->size() - 1);
}

}  // namespace

void AddMediaCommands(CLI::App* app) {
  struct Args {
    std::string scene, replay, joints, camera = "laparoscope", out, stats, quality = "fast";
    int width = 640, height = 480;
    double fps = 30, duration = -1;
    int crf = 20;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app->add_subcommand(
      "render", "Headless (OSMesa) video or still of the twin: home pose, a simulated joint "
                "trajectory, or a kinematic replay");
  cmd->add_option("--scene", a->scene, "MJCF scene (default: the training box)");
  cmd->add_option("--replay", a->replay,
                  "Directory of rtwin replay (joints_left.csv, joints_right.csv)");
  cmd->add_option("--joints", a->joints,
                  "Joint trajectory CSV t,arm,l1,l2,l3,t6,m5,m6,grip, simulated through the "
                  "servo");
  cmd->add_option("--camera", a->camera,
                  "laparoscope, overview, both (the two side by side), or any camera of the "
                  "model (e.g. left_arm_view, right_arm_view)");
  cmd->add_option("--out", a->out, "OUT.mp4 (H.264) or OUT.png (last frame)")->required();
  cmd->add_option("--width", a->width, "Frame width (px, per camera)")->check(CLI::Range(16, 4096));
  cmd->add_option("--height", a->height, "Frame height (px)")->check(CLI::Range(16, 4096));
  cmd->add_option("--fps", a->fps, "Frames per second")->check(CLI::Range(1.0, 240.0));
  cmd->add_option("--duration", a->duration, "Seconds (default: 2 s at home, else the whole "
                                             "trajectory)")
      ->check(CLI::Range(0.0, 3600.0));
  cmd->add_option("--quality", a->quality,
                  "fast (no shadows, reflections or antialiasing; video rates on the CPU) "
                  "or full (the model's settings)")
      ->check(CLI::IsMember({"fast", "full"}));
  cmd->add_option("--crf", a->crf, "x264 quality, 0 (lossless) to 51")->check(CLI::Range(0, 51));
  cmd->add_option("--stats", a->stats,
                  "JSON with frames, width, height, render_fps, encode_fps, total_seconds");
  cmd->callback([a] {
    const auto t_start = Clock::now();
    const bool png = media::HasExtension(a->out, ".png");
    if (!png && !media::HasExtension(a->out, ".mp4")) {
      throw std::invalid_argument(fmt::format("--out {}: give a .mp4 or .png file", a->out));
    }
    if (!a->replay.empty() && !a->joints.empty()) {
      throw std::invalid_argument("give --replay or --joints, not both");
    }
    const std::string scene = a->scene.empty() ? DefaultScene() : a->scene;
    twin::ModelPtr model = twin::LoadModel(scene);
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
    std::string title = "home pose";
    if (!a->replay.empty()) {
      title = "replay " + ReplayTitle(a->replay);
      t_end = 0;
      for (std::size_t k = 0; k < arms.size(); ++k) {
        const std::string side = arms[k].prefix.empty() ? "left" : arms[k].prefix.substr(0, arms[k].prefix.size() - 1);
        const std::string path = a->replay + "/joints_" + side + ".csv";
        if (!std::filesystem::exists(path)) continue;
        replay[k] = ReadReplayJoints(path);
        t_end = std::max(t_end, replay[k].back().t);
      }
      if (t_end == 0) {
        throw std::invalid_argument(a->replay + ": no joints_left.csv or joints_right.csv");
      }
    } else if (!a->joints.empty()) {
      title = "simulation " + Stem(a->joints);
      trajectories = twin::ReadJointTrajectories(a->joints, arms, &t_end);
    }
    const double duration = a->duration >= 0 ? a->duration : t_end;
    const int frames = png ? 1 : std::max(1, static_cast<int>(std::lround(duration * a->fps)));

    // Rendering and output.
    const bool both = a->camera == "both";
    media::Renderer renderer(m, a->width, a->height, 20000,
                             a->quality == "full" ? media::Quality::kFull : media::Quality::kFast);
    const mjvCamera cam_lap = media::FixedCamera(m, both ? "laparoscope" : a->camera);
    const mjvCamera cam_over = both ? media::FixedCamera(m, "overview") : cam_lap;
    const mjvCamera& single = cam_lap;
    std::unique_ptr<media::VideoWriter> video;
    if (!png) {
      media::VideoOptions vo;
      vo.fps = a->fps;
      vo.crf = a->crf;
      video = std::make_unique<media::VideoWriter>(a->out, both ? 2 * a->width : a->width,
                                                   a->height, vo);
    }
    std::vector<Trace> traces(arms.size());
    double render_s = 0, encode_s = 0;
    media::Image frame, left, right;
    twin::DataPtr scratch = twin::MakeData(m);
    const bool simulate = a->replay.empty();
    // Simulated: the twin follows the trajectories through the stepping loop,
    // started at the first samples like `sim` (an unreachable start is an error).
    twin::TrajectoryController controller(trajectories);
    twin::SteppingLoop loop(m, d.get(), arms, &controller);
    if (simulate) {
      const twin::StartStatus started =
          loop.StartAtRest(geoms, twin::TrajectoryStarts(arms, trajectories, d->qpos));
      if (!started.ok()) {
        throw std::invalid_argument(fmt::format(
            "{}: arm '{}': first sample is not reachable: {}", a->joints,
            arms[started.arm].prefix, StatusWord(started.status)));
      }
    }
    for (int f = 0; f < frames; ++f) {
      const double t = png ? duration : f / a->fps;
      media::Overlay overlay;
      overlay.text.left_top = fmt::format("t = {:.2f} s\n{}", t, title);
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
            overlay.bars.push_back({side + " yaw", Margin(s.q.m5, g.m5_limits),
                                    !g.m5_limits.Contains(s.q.m5)});
            overlay.bars.push_back({side + " roll", Margin(s.q.m6, g.m6_limits),
                                    !g.m6_limits.Contains(s.q.m6)});
            overlay.bars.push_back({side + " gross", Margin(s.q.t6, g.t6_limits),
                                    !g.t6_limits.Contains(s.q.t6)});
            for (int i = 0; i < 3; ++i) {
              overlay.bars.push_back({fmt::format("{} leg{}", side, i + 1),
                                      Margin(s.q.l[i], g.stroke[i]), !g.stroke[i].Contains(s.q.l[i])});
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
        frame = media::SideBySide(left, right);
      } else {
        renderer.Render(d.get(), single, &frame, decorate, &overlay);
      }
      const auto t1 = Clock::now();
      if (video) video->AddFrame(frame);
      render_s += Seconds(t0, t1);
      encode_s += Seconds(t1, Clock::now());
      if (frames > 30 && isatty(2) && f % 10 == 0) {
        std::fprintf(stderr, "\rrendering %d/%d", f + 1, frames);
      }
    }
    const auto t_enc = Clock::now();
    if (video) {
      video->Finish();
    } else {
      media::WritePng(a->out, frame);
    }
    encode_s += Seconds(t_enc, Clock::now());
    if (frames > 30 && isatty(2)) std::fprintf(stderr, "\n");
    const double total = Seconds(t_start, Clock::now());
    nlohmann::json stats = {{"title", title},
                            {"frames", frames},
                            {"width", frame.width},
                            {"height", frame.height},
                            {"render_fps", frames / std::max(render_s, 1e-9)},
                            {"encode_fps", frames / std::max(encode_s, 1e-9)},
                            {"total_seconds", total}};
    if (!a->stats.empty()) {
      AtomicFile f(a->stats);
      f.stream() << stats.dump(2) << "\n";
      f.Commit();
    }
    std::cerr << fmt::format("rtwin render: {} frame(s) {}x{} -> {} ({:.1f} fps render, {:.1f} "
                             "fps encode, {:.1f} s)\n",
                             frames, frame.width, frame.height, a->out,
                             stats["render_fps"].get<double>(), stats["encode_fps"].get<double>(),
                             total);
  });

  struct WsArgs {
    std::string scene, arm = "left", out;
    int per_leg = 18, width = 640, height = 480;
    double cone = 30, fps = 30, duration = 6;
  };
  auto w = std::make_shared<WsArgs>();
  CLI::App* ws = app->add_subcommand(
      "workspace", "Reachable workspace of one arm's gross stage as a point cloud in the scene "
                   "(still or orbit video)");
  ws->add_option("--scene", w->scene, "MJCF scene (default: the training box)");
  ws->add_option("--arm", w->arm, "left or right")->check(CLI::IsMember({"left", "right"}));
  ws->add_option("--out", w->out, "OUT.png or OUT.mp4 (orbit)")->required();
  ws->add_option("--samples", w->per_leg, "Grid points per leg stroke")->check(CLI::Range(4, 60));
  ws->add_option("--cone", w->cone,
                 "Half-angle (deg) of the cone around straight down the grasper must reach")
      ->check(CLI::Range(0.0, 180.0));
  ws->add_option("--width", w->width, "Frame width (px)")->check(CLI::Range(16, 4096));
  ws->add_option("--height", w->height, "Frame height (px)")->check(CLI::Range(16, 4096));
  ws->add_option("--fps", w->fps, "Frames per second (video)")->check(CLI::Range(1.0, 240.0));
  ws->add_option("--duration", w->duration, "Orbit duration (s)")->check(CLI::Range(0.1, 600.0));
  ws->callback([w] {
    const bool png = media::HasExtension(w->out, ".png");
    if (!png && !media::HasExtension(w->out, ".mp4")) {
      throw std::invalid_argument(fmt::format("--out {}: give a .mp4 or .png file", w->out));
    }
    twin::ModelPtr model = twin::LoadModel(w->scene.empty() ? DefaultScene() : w->scene);
    mjModel* m = model.get();
    twin::DataPtr d = twin::MakeData(m);
    const int key = mj_name2id(m, mjOBJ_KEY, "home");
    if (key >= 0) mj_resetDataKeyframe(m, d.get(), key);
    mj_forward(m, d.get());
    std::string prefix = w->arm + "_";
    if (twin::ArmPrefixes(m) == std::vector<std::string>{""}) prefix = "";
    const twin::ArmBinding arm = twin::BindArm(m, prefix);
    const SlaveGeometry g = twin::GeometryFromModel(m, arm);
    const auto points = media::GrossStageWorkspace(g, twin::BaseInWorld(m, arm), w->per_leg,
                                                   Eigen::Vector3d(0, 0, -1), w->cone * kPi / 180);
    int in_cone = 0;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto& p : points) {
      in_cone += p.in_cone;
      centre += p.p_W;
    }
    if (points.empty()) throw std::runtime_error("no reachable configuration found");
    centre /= static_cast<double>(points.size());
    media::Renderer renderer(m, w->width, w->height, 40000, media::Quality::kFull);
    const auto decorate = [&](mjvScene* scn) { media::DrawWorkspace(points, 0.0025, scn); };
    media::Overlay overlay;
    overlay.text.left_top = fmt::format("{} arm: reachable workspace of the wrist centre\n{} "
                                        "points, {} can point within {:g} deg of down",
                                        w->arm, points.size(), in_cone, w->cone);
    media::Image frame;
    const int frames = png ? 1 : std::max(1, static_cast<int>(std::lround(w->duration * w->fps)));
    std::unique_ptr<media::VideoWriter> video;
    if (!png) {
      media::VideoOptions vo;
      vo.fps = w->fps;
      video = std::make_unique<media::VideoWriter>(w->out, w->width, w->height, vo);
    }
    for (int f = 0; f < frames; ++f) {
      const mjvCamera cam = media::OrbitCamera(centre.data(), 0.9, -25, 90.0 + 360.0 * f / frames);
      renderer.Render(d.get(), cam, &frame, decorate, &overlay);
      if (video) video->AddFrame(frame);
    }
    if (video) {
      video->Finish();
    } else {
      media::WritePng(w->out, frame);
    }
    std::cerr << fmt::format("rtwin workspace: {} reachable points ({} within the cone) -> {}\n",
                             points.size(), in_cone, w->out);
  });
}

}  // namespace rtw::cli
