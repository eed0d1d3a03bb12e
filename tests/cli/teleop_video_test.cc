// The video of `rtwin teleop run --video`: what its view shows.
#include "cli/teleop_video.h"

#include <cstdlib>
#include <functional>
#include <string>

#include <gtest/gtest.h>

#include "rtwin/media/renderer.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/palpation.h"

namespace rtw::cli {
namespace {

// Pixels whose colour changes by more than 30 (sum over R, G, B).
int Changed(const media::Image& a, const media::Image& b) {
  int n = 0;
  for (std::size_t i = 0; i < a.rgb.size(); i += 3) {
    n += std::abs(a.rgb[i] - b.rgb[i]) + std::abs(a.rgb[i + 1] - b.rgb[i + 1]) +
             std::abs(a.rgb[i + 2] - b.rgb[i + 2]) > 30;
  }
  return n;
}

// The laparoscope's view of the video's model: removing the rod, the probe
// or the gel from the drawn scene changes the frame (each is visible; the
// rod through the translucent gel, on the shallowest and the deepest sample).
TEST(TeleopVideoTest, TheRodTheProbeAndTheGelAreVisible) {
  for (int depth : {8, 14}) {
    const twin::PalpationScene scene =
        twin::LoadPalpationScene(twin::PalpationScenePath(std::string(RTW_SOURCE_DIR) + "/mjcf/rtw", depth));
    twin::ModelPtr copy(mj_copyModel(nullptr, scene.model.get()));
    PrepareVideoModel(scene, copy.get());
    twin::DataPtr data = twin::MakeData(scene.model.get());
    twin::ResetPalpation(scene, data.get());
    const int rod = mj_name2id(copy.get(), mjOBJ_GEOM, "rod");
    ASSERT_GE(rod, 0);
    media::Renderer r(copy.get(), 320, 240);
    const mjvCamera cam = media::FixedCamera(copy.get(), "laparoscope");
    // Draws the scene without the geoms `drop` selects.
    auto without = [&](const std::function<bool(const mjvGeom&)>& drop) {
      media::Image img;
      r.Render(data.get(), cam, &img, [&](mjvScene* scn) {
        int k = 0;
        for (int i = 0; i < scn->ngeom; ++i) {
          if (!drop(scn->geoms[i])) scn->geoms[k++] = scn->geoms[i];
        }
        scn->ngeom = k;
      });
      return img;
    };
    const media::Image all = without([](const mjvGeom&) { return false; });
    const media::Image no_rod = without([&](const mjvGeom& g) { return g.objtype == mjOBJ_GEOM && g.objid == rod; });
    const media::Image no_probe = without([&](const mjvGeom& g) {
      return g.objtype == mjOBJ_GEOM && copy->geom_bodyid[g.objid] == scene.probe.body;
    });
    const media::Image no_gel = without([](const mjvGeom& g) { return g.objtype == mjOBJ_FLEX; });
    EXPECT_GT(Changed(all, no_rod), 80) << depth << " mm: the rod does not show through the gel";
    EXPECT_GT(Changed(all, no_probe), 40) << depth << " mm: the probe";
    EXPECT_GT(Changed(all, no_gel), 1000) << depth << " mm: the gel";
  }
}

}  // namespace
}  // namespace rtw::cli
