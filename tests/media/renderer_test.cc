#include "rtwin/media/renderer.h"

#include <cmath>

#include <gtest/gtest.h>

#include "rtwin/twin/model.h"
#include "tests/test_support.h"

namespace rtw::media {
namespace {

const std::string kMjcf = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/";

struct Scene {
  twin::ModelPtr model;
  twin::DataPtr data;
};

Scene Home(const std::string& file) {
  Scene s{twin::LoadModel(kMjcf + file), nullptr};
  s.data = twin::MakeData(s.model.get());
  mj_resetDataKeyframe(s.model.get(), s.data.get(), mj_name2id(s.model.get(), mjOBJ_KEY, "home"));
  mj_forward(s.model.get(), s.data.get());
  return s;
}

TEST(RendererTest, FramesHaveTheSizeAndAreNotBlank) {
  Scene s = Home("scene_training_box.xml");
  Renderer r(s.model.get(), 160, 120);
  Image img;
  std::vector<float> depth;
  r.Render(s.data.get(), FixedCamera(s.model.get(), "laparoscope"), &img, nullptr, nullptr, &depth);
  ASSERT_EQ(img.width, 160);
  ASSERT_EQ(img.height, 120);
  ASSERT_EQ(img.rgb.size(), 160u * 120u * 3u);
  double mean = 0, var = 0;
  for (auto c : img.rgb) mean += c;
  mean /= img.rgb.size();
  for (auto c : img.rgb) var += (c - mean) * (c - mean);
  EXPECT_GT(std::sqrt(var / img.rgb.size()), 20.0) << "a flat image";
  // Depth: the target (image centre) is about 0.21 m from the laparoscope.
  const float centre = depth[60 * 160 + 80];
  EXPECT_GT(centre, 0.1f);
  EXPECT_LT(centre, 0.4f);
}

// Segmentation: the pad (its flex patch and rigid surround) and both robots
// cover a good part of the laparoscope's view.
TEST(RendererTest, TheRobotAndThePadAreVisible) {
  Scene s = Home("scene_training_box.xml");
  const mjModel* m = s.model.get();
  Renderer r(s.model.get(), 160, 120);
  std::vector<int> ids, types;
  r.RenderSegmentation(s.data.get(), FixedCamera(m, "laparoscope"), &ids, &types);
  int pad = 0, flex = 0, left = 0, right = 0;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (types[i] == mjOBJ_FLEX) {
      ++pad;
      ++flex;
    }
    if (types[i] == mjOBJ_GEOM) {
      const char* body = mj_id2name(m, mjOBJ_BODY, m->geom_bodyid[ids[i]]);
      const std::string b = body ? body : "";
      left += b.rfind("left_", 0) == 0;
      right += b.rfind("right_", 0) == 0;
      pad += b == "pad_surround";  // the rigid part of the pad around the flex patch
    }
  }
  const double n = static_cast<double>(ids.size());
  EXPECT_GT(pad / n, 0.03) << "pad pixels " << pad;
  EXPECT_GT(flex, 20) << "flex patch pixels";
  EXPECT_GT(left / n, 0.02) << "left arm pixels " << left;
  EXPECT_GT(right / n, 0.02) << "right arm pixels " << right;
}

TEST(RendererTest, FastQualityCoarsensShapesAndStillDrawsTheScene) {
  Scene s = Home("scene_training_box.xml");
  twin::ModelPtr full_model = twin::LoadModel(kMjcf + "scene_training_box.xml");
  const mjVisual defaults = full_model->vis;
  ASSERT_GT(defaults.quality.numslices, kFastSlices) << "the test needs finer defaults";
  Renderer fast(s.model.get(), 160, 120, 20000, Quality::kFast);
  EXPECT_EQ(s.model->vis.quality.numslices, kFastSlices);
  EXPECT_EQ(s.model->vis.quality.numstacks, kFastStacks);
  EXPECT_EQ(s.model->vis.quality.offsamples, 0);
  Renderer full(full_model.get(), 160, 120, 20000, Quality::kFull);
  EXPECT_EQ(full_model->vis.quality.numslices, defaults.quality.numslices);
  EXPECT_EQ(full_model->vis.quality.numstacks, defaults.quality.numstacks);
  // The same view in both qualities: different pixels (no shadows, facets),
  // the same objects where they were (segmentation ids agree almost
  // everywhere; only silhouettes of the coarser shapes move).
  const mjvCamera cam = FixedCamera(s.model.get(), "laparoscope");
  Image a, b;
  fast.Render(s.data.get(), cam, &a);
  full.Render(s.data.get(), cam, &b);
  ASSERT_EQ(a.rgb.size(), b.rgb.size());
  EXPECT_NE(a.rgb, b.rgb);
  std::vector<int> ids_fast, ids_full, types;
  fast.RenderSegmentation(s.data.get(), cam, &ids_fast, &types);
  full.RenderSegmentation(s.data.get(), cam, &ids_full, &types);
  ASSERT_EQ(ids_fast.size(), ids_full.size());
  std::size_t same = 0;
  for (std::size_t i = 0; i < ids_fast.size(); ++i) same += ids_fast[i] == ids_full[i];
  EXPECT_GT(static_cast<double>(same) / ids_fast.size(), 0.97);
}

TEST(RendererTest, SameStateGivesIdenticalFrames) {
  Scene s = Home("scene_bimanual.xml");
  Renderer r(s.model.get(), 128, 96);
  Image a, b;
  r.Render(s.data.get(), FixedCamera(s.model.get(), "overview"), &a);
  r.Render(s.data.get(), FixedCamera(s.model.get(), "overview"), &b);
  EXPECT_EQ(a.rgb, b.rgb);
  Renderer r2(s.model.get(), 128, 96);
  Image c;
  r2.Render(s.data.get(), FixedCamera(s.model.get(), "overview"), &c);
  EXPECT_EQ(a.rgb, c.rgb) << "a second renderer draws the same";
}

TEST(RendererTest, OverlayChangesTheFrame) {
  Scene s = Home("scene_bimanual.xml");
  Renderer r(s.model.get(), 200, 150);
  Image plain, marked;
  const mjvCamera cam = FixedCamera(s.model.get(), "laparoscope");
  r.Render(s.data.get(), cam, &plain);
  Overlay o;
  o.text.left_top = "t = 1.00 s";
  o.text.left_bottom = "yaw singularity";
  o.text.warning = true;
  o.bars.push_back({"yaw", 0.1, true});
  r.Render(s.data.get(), cam, &marked, nullptr, &o);
  int changed = 0, reddish = 0;
  for (int y = 0; y < 150; ++y) {
    for (int x = 0; x < 200; ++x) {
      const auto* p = plain.pixel(x, y);
      const auto* q = marked.pixel(x, y);
      changed += p[0] != q[0] || p[1] != q[1] || p[2] != q[2];
      reddish += y > 130 && q[0] > 120 && q[1] < 60 && q[2] < 60;
    }
  }
  EXPECT_GT(changed, 200);
  EXPECT_GT(reddish, 100) << "the red warning band at the bottom";
}

// An arrow added by a decorator is drawn in its colour where it points, and
// nothing is added for a zero-length arrow or a full scene.
TEST(RendererTest, DecoratorArrowIsDrawnInItsColour) {
  Scene s = Home("scene_bimanual.xml");
  const mjModel* m = s.model.get();
  Renderer r(s.model.get(), 200, 150);
  const mjvCamera cam = FixedCamera(m, "laparoscope");
  // From the left tool tip 40 mm towards the camera's right and up.
  const int tip = mj_name2id(m, mjOBJ_SITE, "left_tool_tip");
  ASSERT_GE(tip, 0);
  const double* from = s.data->site_xpos + 3 * tip;
  const double to[3] = {from[0] + 0.03, from[1], from[2] + 0.03};
  const float magenta[4] = {1.0f, 0.0f, 1.0f, 1.0f};
  Image plain, arrow, none;
  r.Render(s.data.get(), cam, &plain);
  bool added = false;
  r.Render(s.data.get(), cam, &arrow, [&](mjvScene* scn) { added = AddArrow(scn, from, to, 0.003, magenta); });
  EXPECT_TRUE(added);
  r.Render(s.data.get(), cam, &none, [&](mjvScene* scn) { added = AddArrow(scn, from, from, 0.003, magenta); });
  EXPECT_FALSE(added) << "a zero-length arrow";
  EXPECT_EQ(none.rgb, plain.rgb);
  auto count = [](const Image& img) {
    int n = 0;
    for (int y = 0; y < img.height; ++y) {
      for (int x = 0; x < img.width; ++x) {
        const auto* p = img.pixel(x, y);
        n += p[0] > 120 && p[2] > 120 && p[1] < 60;  // lit magenta
      }
    }
    return n;
  };
  EXPECT_EQ(count(plain), 0) << "the scene itself has no magenta";
  EXPECT_GT(count(arrow), 30);
  mjvScene full = r.scene();
  full.ngeom = full.maxgeom;
  EXPECT_FALSE(AddArrow(&full, from, to, 0.003, magenta));
  EXPECT_EQ(full.ngeom, full.maxgeom);
}

TEST(RendererTest, UnknownCameraIsAClearError) {
  Scene s = Home("rtw_arm.xml");
  RTW_EXPECT_THROWS_MESSAGE(FixedCamera(s.model.get(), "endoscope"), std::invalid_argument,
                            R"(^the model has no camera 'endoscope' \(it has: arm_view\)$)");
}

TEST(RendererTest, GaugeStatesFollowTheLimits) {
  PanelGauge g{"yaw", 45, 0, 90, "deg", 1};
  EXPECT_EQ(GaugeStateOf(g), GaugeState::kInside);
  g.value = 85;
  EXPECT_EQ(GaugeStateOf(g), GaugeState::kNearLimit);
  g.value = 91;
  EXPECT_EQ(GaugeStateOf(g), GaugeState::kBeyond);
  g.value = std::nan("");
  EXPECT_EQ(GaugeStateOf(g), GaugeState::kBeyond);
  g.value = 91;
  g.limits = false;  // a scale only
  EXPECT_EQ(GaugeStateOf(g), GaugeState::kInside);
}

// The panel: its size, text on its background, a red bar for a value beyond
// its range and none for one inside.
TEST(RendererTest, PanelDrawsTextAndGauges) {
  Scene s = Home("scene_training_box.xml");
  Renderer r(s.model.get(), 64, 120, 100, Quality::kFast, 200);
  Panel p;
  p.text = "t = 1.00 s\nreplay x";
  p.gauges = {{"inside", 45, 0, 90, "deg", 1}, {"beyond", 120, 0, 90, "deg", 1}};
  Image img;
  r.RenderPanel(p, 200, &img);
  ASSERT_EQ(img.width, 200);
  ASSERT_EQ(img.height, 120);
  int bright = 0, red_rows_top = 0;
  for (int y = 0; y < 120; ++y) {
    int red = 0;
    for (int x = 0; x < 200; ++x) {
      const std::uint8_t* c = img.pixel(x, y);
      bright += c[0] > 200 && c[1] > 200 && c[2] > 200;
      red += c[0] > 150 && c[1] < 40 && c[2] < 40;
    }
    if (red > 100) red_rows_top = red_rows_top == 0 ? y : red_rows_top;
  }
  EXPECT_GT(bright, 50) << "no text";
  // Rows from the top: 2 text lines, then the inside gauge, then the beyond
  // one: the red bar is the fourth row.
  EXPECT_GT(red_rows_top, 40);
  EXPECT_THROW(r.RenderPanel(p, 201, &img), std::invalid_argument);
}

}  // namespace
}  // namespace rtw::media
