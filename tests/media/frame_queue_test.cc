// FrameQueue (media/frame_queue.h): frames rendered on several OSMesa
// contexts come back in submission order and equal to the one-thread render;
// a job's exception reaches the caller.
#include "rtwin/media/frame_queue.h"

#include <stdexcept>

#include <fmt/format.h>

#include <gtest/gtest.h>

#include "rtwin/twin/model.h"
#include "tests/test_support.h"

namespace rtw::media {
namespace {

// The training box from an orbit of 12 azimuths, each frame's data its own.
std::vector<Image> Orbit(int threads) {
  twin::ModelPtr m = twin::LoadModel(testing::kMjcf + "scene_training_box.xml");
  twin::DataPtr d = twin::MakeData(m.get());
  mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
  mj_forward(m.get(), d.get());
  std::vector<Image> frames;
  FrameQueue q(
      threads, [&] { return std::make_unique<Renderer>(m.get(), 64, 48, 2000, Quality::kFast); },
      [&](const Image& f) { frames.push_back(f); });
  const double lookat[3] = {0, 0, 0.1};
  for (int f = 0; f < 12; ++f) {
    const mjvCamera cam = OrbitCamera(lookat, 0.8, -25, 30.0 * f);
    q.Submit([&, cam](Renderer& r, Image* out) { r.Render(d.get(), cam, out); });
  }
  q.Finish();
  return frames;
}

TEST(FrameQueueTest, ThreadsGiveTheOneThreadFramesInOrder) {
  const std::vector<Image> one = Orbit(1), three = Orbit(3);
  ASSERT_EQ(one.size(), 12u);
  ASSERT_EQ(three.size(), 12u);
  for (std::size_t f = 0; f < one.size(); ++f) {
    EXPECT_EQ(one[f].rgb, three[f].rgb) << "frame " << f;
    if (f > 0) {
      EXPECT_NE(one[f].rgb, one[f - 1].rgb) << "the orbit moves";
    }
  }
}

TEST(FrameQueueTest, AJobsErrorReachesTheCaller) {
  twin::ModelPtr m = twin::LoadModel(testing::kMjcf + "scene_training_box.xml");
  int sunk = 0;
  FrameQueue q(
      2, [&] { return std::make_unique<Renderer>(m.get(), 32, 32, 100, Quality::kFast); },
      [&](const Image&) { ++sunk; });
  EXPECT_EQ(q.capacity(), 4);
  const auto fail = [](Renderer&, Image*) { throw std::runtime_error("frame failed"); };
  EXPECT_THROW(
      {
        for (int i = 0; i < 8; ++i) q.Submit(fail);
        q.Finish();
      },
      std::runtime_error);
  EXPECT_EQ(sunk, 0);
  EXPECT_EQ(RenderThreads(3), 3);
  EXPECT_GE(RenderThreads(0), 1);
}

// Contexts on several threads at once: Debian 12's OSMesa crashed inside
// libOSMesa (mjr_render, mjr_readPixels, the panel's text) about one
// `render --camera both` in three to five before the Renderer serialized its
// GL calls. A crash here is a segfault of the test binary: without the lock
// this test crashed in 6 runs of 6, within 1-5 s. Each job draws the scene
// twice and the panel, as `render --camera both` does.
TEST(FrameQueueTest, ContextsOnSeveralThreadsDrawSafely) {
  twin::ModelPtr m = twin::LoadModel(testing::kMjcf + "scene_training_box.xml");
  twin::DataPtr d = twin::MakeData(m.get());
  mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
  mj_forward(m.get(), d.get());
  constexpr int kFrames = 600;
  int sunk = 0;
  FrameQueue q(
      3,
      [&] { return std::make_unique<Renderer>(m.get(), 96, 72, 2000, Quality::kFast, 96); },
      [&](const Image& f) {
        EXPECT_EQ(f.width, 96);
        ++sunk;
      });
  const double lookat[3] = {0, 0, 0.1};
  for (int f = 0; f < kFrames; ++f) {
    const mjvCamera a = OrbitCamera(lookat, 0.8, -25, 1.5 * f);
    const mjvCamera b = OrbitCamera(lookat, 0.6, -60, -1.5 * f);
    q.Submit([&, a, b, f](Renderer& r, Image* out) {
      Image other, panel;
      r.Render(d.get(), a, out);
      r.Render(d.get(), b, &other);
      Panel p;
      p.text = fmt::format("frame {}\nsecond line", f);
      p.gauges.push_back({"gauge", 0.1 * f, 0, 30, "mm", 1});
      r.RenderPanel(p, 96, &panel);
    });
  }
  q.Finish();
  EXPECT_EQ(sunk, kFrames);
}

}  // namespace
}  // namespace rtw::media
