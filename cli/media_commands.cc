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
#include "cli/progress.h"
#include "rtwin/media/render.h"
#include "rtwin/media/renderer.h"
#include "rtwin/media/video.h"
#include "rtwin/media/workspace.h"
#include "rtwin/src/base/output.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"

namespace rtw::cli {

void AddMediaCommands(CLI::App* app, const Provenance* provenance) {
  struct Args {
    std::string scene, replay, trial, joints, camera = "laparoscope", out, stats, quality = "fast";
    int width = 640, height = 480, threads = 1;
    bool progress = false;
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
  cmd->add_option("--trial", a->trial,
                  "The trial to render of a multi-trial replay folder (its name in report.json)");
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
  cmd->add_option("--threads", a->threads,
                  "Rendering threads, one OSMesa context each (0: all cores, 1: one thread). Their GL "
                  "calls are serialized and llvmpipe already rasterizes on all cores")
      ->check(CLI::Range(0, 64));
  cmd->add_flag("--progress", a->progress, "Show progress on stderr even when it is not a terminal");
  cmd->add_option("--stats", a->stats,
                  "JSON with title, frames, width, height (px of the whole frame), threads, render_fps, "
                  "encode_fps, total_seconds");
  cmd->callback([a, provenance] {
    media::RenderOptions o;
    o.scene = a->scene.empty() ? DefaultScene() : a->scene;
    o.replay = a->replay;
    o.trial = a->trial;
    o.joints = a->joints;
    o.camera = media::RenderCameraFromWord(a->camera);
    o.width = a->width;
    o.height = a->height;
    o.fps = a->fps;
    o.duration = a->duration;
    o.quality = media::ParseQualityWord(a->quality, "--quality");
    o.crf = a->crf;
    o.threads = a->threads;
    o.out = a->out;
    // The stats file is opened before the render, so that a bad --stats
    // fails before the video is written (no output of a failed command).
    std::optional<AtomicFile> stats_file;
    if (!a->stats.empty()) stats_file.emplace(a->stats, provenance);
    std::unique_ptr<ProgressBar> bar;
    const media::RenderResult r = media::RenderVideo(o, [&](int done, int frames) {
      if (!bar) bar = std::make_unique<ProgressBar>("rendering", frames, a->progress);
      bar->counter()->store(done);
    });
    if (bar) bar->Finish();
    nlohmann::json stats = {{"title", r.title},
                            {"frames", r.frames},
                            {"width", r.width},
                            {"height", r.height},
                            {"threads", r.threads},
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
    std::string scene, arm = "left", out, quality = "fast";
    int per_leg = 18, width = 640, height = 480, threads = 1, crf = 20;
    double cone = 30, fps = 30, duration = 6;
    bool progress = false;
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
  ws->add_option("--quality", w->quality,
                 "fast (no shadows, reflections or antialiasing, coarser shapes) or full (the "
                 "model's settings)")
      ->check(CLI::IsMember({"fast", "full"}));
  ws->add_option("--crf", w->crf, "x264 quality, 0 (lossless) to 51")->check(CLI::Range(0, 51));
  ws->add_option("--threads", w->threads,
                 "Rendering threads, one OSMesa context each (0: all cores, 1: one thread). Their GL "
                 "calls are serialized and llvmpipe already rasterizes on all cores")
      ->check(CLI::Range(0, 64));
  ws->add_flag("--progress", w->progress, "Show progress on stderr even when it is not a terminal");
  ws->callback([w] {
    media::WorkspaceOptions o;
    o.scene = w->scene.empty() ? DefaultScene() : w->scene;
    o.arm = w->arm;
    o.samples = w->per_leg;
    o.cone_deg = w->cone;
    o.width = w->width;
    o.height = w->height;
    o.fps = w->fps;
    o.duration = w->duration;
    o.quality = media::ParseQualityWord(w->quality, "--quality");
    o.threads = w->threads;
    o.crf = w->crf;
    o.out = w->out;
    std::unique_ptr<ProgressBar> bar;
    const media::WorkspaceResult r = media::RenderWorkspace(o, [&](int done, int frames) {
      if (!bar) bar = std::make_unique<ProgressBar>("rendering", frames, w->progress);
      bar->counter()->store(done);
    });
    if (bar) bar->Finish();
    std::cerr << fmt::format(
        "rtwin workspace: {} reachable points ({} within the cone) -> {} ({} frame(s) {}x{}, "
        "{:.1f} fps render on {} thread(s), {:.1f} s)\n",
        r.points, r.in_cone, r.path, r.frames, r.width, r.height,
        r.frames / std::max(r.render_seconds, 1e-9), r.threads, r.total_seconds);
  });
}

}  // namespace rtw::cli
