// Headless rendering speed on the CPU (OSMesa / llvmpipe): frames per second
// at 640x480 for the bimanual training box with the pad, render only and
// render + H.264 encode, at the fast and full qualities.
//
//   build/bench/media_bench
#include <benchmark/benchmark.h>

#include <unistd.h>

#include "media/renderer.h"
#include "media/video.h"
#include "twin/model.h"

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

}  // namespace
}  // namespace rtw::media

BENCHMARK_MAIN();
