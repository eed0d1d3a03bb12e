// The palpation scene (thesis 4.6): geometry read from the model, the probe's
// force sensor, the Cartesian slave, and the gel against physics.
#include "twin/palpation.h"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "twin/stepping_loop.h"

namespace rtw::twin {
namespace {

const std::filesystem::path kMjcf = std::filesystem::path(RTW_SOURCE_DIR) / "mjcf/rtw";

TEST(PalpationTest, PressOverAndAwayFromTheRod) {
  const PalpationScene s = LoadPalpationScene(PalpationScenePath(kMjcf, 8));
  for (double offset : {s.gel.rod_offset, -s.gel.rod_offset}) {
    PalpationPressOptions o;
    o.offset = offset;
    const PalpationPress p = PressProbe(s, o);
    std::printf("last: contact %.3f force %.3f depth %.3f\n", p.curve.back().contact_force, p.curve.back().force, p.curve.back().tip_depth*1e3);
    std::printf("offset %.3f: force %.3f N at tip depth %.3f mm (refused %d, %.2f s, %d steps)\n",
                offset, p.force_at_max, p.tip_depth_at_max * 1e3, p.refused, p.seconds, p.steps);
  }
}

}  // namespace
}  // namespace rtw::twin
