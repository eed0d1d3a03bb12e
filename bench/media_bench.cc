// Headless rendering speed on the CPU (OSMesa / llvmpipe).
//
// Google Benchmark part: frames per second at 640x480 of the bimanual
// training box with the pad, render only and render + H.264 encode, at the
// fast and full qualities (one Renderer, one thread).
//
// Then the videos users wait for, each against the single-thread renderer
// of the first rtwin (the peer: threads = 1, and for the workspace its cloud
// as one sphere geom per point), in the same run, same frames:
//   - `rtwin workspace --arm right` orbit, 640x480, fast and full;
//   - `rtwin render --replay R --camera both --width 480 --height 360`
//     (960x360 of views, plus the side panel) on the bundled trial's replay
//     (made first with `rtwin replay`), fast and full.
// Goals on 2 cores: workspace fast >= 30 fps, full >= 8 fps; render fast
// >= 100 fps, full >= 20 fps.
//
//   build/bench/media_bench [--benchmark_filter=none]
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <fmt/format.h>

#include "rtwin/media/frame_queue.h"
#include "rtwin/media/render.h"
#include "rtwin/media/renderer.h"
#include "rtwin/media/video.h"
#include "rtwin/media/workspace.h"
#include "rtwin/twin/model.h"

namespace rtw::media {
namespace {

const std::string kScene = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/scene_training_box.xml";

void RenderLoop(benchmark::State& state, Quality quality, bool encode) {
  twin::ModelPtr m = twin::LoadModel(kScene);
  twin::DataPtr d = twin::MakeData(m.get());
  mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
  Renderer r(m.get(), 640, 480, 20000, quality);
  const mjvCamera cam = FixedCamera(m.get(), "laparoscope");
  Image frame;
  const std::string path = "/tmp/rtwin_media_bench_" + std::to_string(getpid()) + ".mp4";
  std::unique_ptr<VideoWriter> video;
  if (encode) video = std::make_unique<VideoWriter>(path, 640, 480);
  for (auto _ : state) {
    mj_step(m.get(), d.get());  // the scene changes between frames
    r.Render(d.get(), cam, &frame);
    if (video) video->AddFrame(frame);
  }
  if (video) {
    video->Finish();
    std::remove(path.c_str());
  }
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()),
                                             benchmark::Counter::kIsRate);
}

void BM_RenderFast(benchmark::State& s) { RenderLoop(s, Quality::kFast, false); }
void BM_RenderEncodeFast(benchmark::State& s) { RenderLoop(s, Quality::kFast, true); }
void BM_RenderFull(benchmark::State& s) { RenderLoop(s, Quality::kFull, false); }
BENCHMARK(BM_RenderFast)->MinTime(3.0)->UseRealTime();
BENCHMARK(BM_RenderEncodeFast)->MinTime(3.0)->UseRealTime();
BENCHMARK(BM_RenderFull)->MinTime(3.0)->UseRealTime();

// Frames per second of a whole call: frames / wall time of the frame loop
// including encoding (render_seconds + encode_seconds; setup left out).
double Fps(int frames, double render_s, double encode_s) { return frames / (render_s + encode_s); }

void Row(const std::string& what, double peer_fps, double fps, double goal) {
  std::printf("%-44s %9.2f %9.2f %7.2fx %7.0f  %s\n", what.c_str(), peer_fps, fps, fps / peer_fps,
              goal, fps >= goal ? "met" : "not met");
}

}  // namespace
}  // namespace rtw::media

int main(int argc, char** argv) {
  namespace media = rtw::media;
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  const std::string tmp = fmt::format("/tmp/rtwin_media_bench_{}", getpid());
  std::filesystem::create_directories(tmp);
  const std::string rtwin =
      std::filesystem::read_symlink("/proc/self/exe").parent_path().parent_path() / "rtwin";
  const int threads = media::RenderThreads(0);
  std::printf("\nvideos: peer = one thread (and the workspace cloud as sphere geoms); "
              "rtwin = %d threads, the cloud as meshes\n",
              threads);
  std::printf("%-44s %9s %9s %8s %7s\n", "video (frames)", "peer fps", "fps", "ratio", "goal");
  for (media::Quality q : {media::Quality::kFast, media::Quality::kFull}) {
    const bool fast = q == media::Quality::kFast;
    media::WorkspaceOptions w;
    w.scene = media::kScene;
    w.arm = "right";
    w.quality = q;
    w.fps = 30;
    w.duration = fast ? 1.0 : 0.3;
    w.out = tmp + "/ws.mp4";
    w.threads = 1;
    w.drawing = media::CloudDrawing::kSpheres;
    const media::WorkspaceResult peer = media::RenderWorkspace(w);
    w.threads = 0;
    w.drawing = media::CloudDrawing::kMesh;
    const media::WorkspaceResult now = media::RenderWorkspace(w);
    media::Row(fmt::format("workspace orbit 640x480 {} ({})", fast ? "fast" : "full", now.frames),
               media::Fps(peer.frames, peer.render_seconds, peer.encode_seconds),
               media::Fps(now.frames, now.render_seconds, now.encode_seconds), fast ? 30 : 8);
  }
  const std::string replay = tmp + "/replay";
  const std::string cmd = fmt::format("{} replay {}/data/trials/synth_target1_seed1.csv --no-plots --out {} >/dev/null 2>&1",
                                      rtwin, RTW_SOURCE_DIR, replay);
  if (std::system(cmd.c_str()) != 0) {
    std::printf("%s failed: no render rows\n", cmd.c_str());
  } else {
    for (media::Quality q : {media::Quality::kFast, media::Quality::kFull}) {
      const bool fast = q == media::Quality::kFast;
      media::RenderOptions o;
      o.scene = media::kScene;
      o.replay = replay;
      o.camera = media::RenderCameraFromWord("both");
      o.width = 480;
      o.height = 360;
      o.fps = 15;
      o.duration = fast ? 6.0 : 1.0;
      o.quality = q;
      o.out = tmp + "/render.mp4";
      o.threads = 1;
      const media::RenderResult peer = media::RenderVideo(o);
      o.threads = 0;
      const media::RenderResult now = media::RenderVideo(o);
      media::Row(fmt::format("render --camera both 960x360 {} ({})", fast ? "fast" : "full", now.frames),
                 media::Fps(peer.frames, peer.render_seconds, peer.encode_seconds),
                 media::Fps(now.frames, now.render_seconds, now.encode_seconds), fast ? 100 : 20);
    }
  }
  std::filesystem::remove_all(tmp);
  return 0;
}
