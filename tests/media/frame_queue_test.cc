// FrameQueue (media/frame_queue.h): frames rendered on several OSMesa
// contexts come back in submission order and equal to the one-thread render;
// a job's exception reaches the caller.
#include "rtwin/media/frame_queue.h"

#include <stdexcept>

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

}  // namespace
}  // namespace rtw::media
