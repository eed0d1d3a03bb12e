#include "cli/media_commands.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/common.h"
#include "media/render.h"
#include "media/renderer.h"
#include "media/video.h"
#include "media/workspace.h"
#include "src/base/output.h"
#include "twin/arm_binding.h"
#include "twin/model.h"

namespace rtw::cli {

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
    media::RenderOptions o;
    o.scene = a->scene.empty() ? DefaultScene() : a->scene;
    o.replay = a->replay;
    o.joints = a->joints;
    o.camera = media::RenderCameraFromWord(a->camera);
    o.width = a->width;
    o.height = a->height;
    o.fps = a->fps;
    o.duration = a->duration;
    o.quality = media::ParseQualityWord(a->quality, "--quality");
    o.crf = a->crf;
    o.out = a->out;
    // The stats file is opened before the render, so that a bad --stats
    // fails before the video is written (no output of a failed command).
    std::optional<AtomicFile> stats_file;
    if (!a->stats.empty()) stats_file.emplace(a->stats);
    const bool progress = isatty(2) != 0;
    const media::RenderResult r = media::RenderVideo(o, [progress](int done, int frames) {
      if (frames > 30 && progress && (done - 1) % 10 == 0) {
        std::fprintf(stderr, "\rrendering %d/%d", done, frames);
      }
    });
    if (r.frames > 30 && progress) std::fprintf(stderr, "\n");
    nlohmann::json stats = {{"title", r.title},
                            {"frames", r.frames},
                            {"width", r.width},
                            {"height", r.height},
                            {"render_fps", r.frames / std::max(r.render_seconds, 1e-9)},
                            {"encode_fps", r.frames / std::max(r.encode_seconds, 1e-9)},
                            {"total_seconds", r.total_seconds}};
    if (stats_file) {
      stats_file->stream() << stats.dump(2) << "\n";
      stats_file->Commit();
    }
    std::cerr << fmt::format(
        "rtwin render: {} frame(s) {}x{} -> {} ({:.1f} fps render, {:.1f} "
        "fps encode, {:.1f} s)\n",
        r.frames, r.width, r.height, r.path, stats["render_fps"].get<double>(),
        stats["encode_fps"].get<double>(), r.total_seconds);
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
    media::CheckVideoTarget(w->out);  // a bad --out fails before the scene is loaded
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
