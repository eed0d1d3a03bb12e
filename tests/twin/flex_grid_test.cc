// twin::AddTrilinearGrid against the MJCF flexcomp it stands for: the same
// compiled model (nodes, masses, dofs) and the same motion, bit for bit,
// under a probe pressed into it; and its options checked.
#include "rtwin/twin/flex_grid.h"

#include <cstring>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "rtwin/twin/model.h"
#include "tests/test_support.h"

namespace rtw::twin {
namespace {

struct Case {
  int vertices_xy, vertices_z, cells_xy, cells_z;
  bool pin_sides;  // bottom and sides (the flex pad), else bottom only (the tissue rig)
};

constexpr double kSide = 0.024, kThickness = 0.010, kMass = 0.0576, kRadius = 0.005;

// The flexcomp with <pin> elements, as MJCF: the reference.
std::string FlexcompXml(const Case& c) {
  const double sp = kSide / (c.vertices_xy - 1), sz = kThickness / (c.vertices_z - 1);
  std::string pins = fmt::format(R"(<pin gridrange="0 0 0 {0} {0} 0"/>)", c.cells_xy);
  if (c.pin_sides) {
    pins += fmt::format(R"(<pin gridrange="0 0 0 0 {0} {1}"/><pin gridrange="{0} 0 0 {0} {0} {1}"/>
                           <pin gridrange="0 0 0 {0} 0 {1}"/><pin gridrange="0 {0} 0 {0} {0} {1}"/>)",
                        c.cells_xy, c.cells_z);
  }
  return fmt::format(R"(<mujoco>
  <option timestep="0.001" integrator="discrete"/>
  <worldbody>
    <flexcomp name="pad" type="grid" dim="3" count="{nxy} {nxy} {nz}" spacing="{sp:.17g} {sp:.17g} {sz:.17g}"
              pos="0 0 {zc:.17g}" radius="0.00005" mass="{mass:.17g}" dof="trilinear" cellcount="{cxy} {cxy} {cz}">
      <edge equality="false"/>
      <elasticity young="60000" poisson="0.45" damping="0.01"/>
      <contact condim="3" solref="-250000 -1000" selfcollide="none" contype="1" conaffinity="2"/>
      {pins}
    </flexcomp>
    <body name="probe" mocap="true" pos="0 0 0.006">
      <geom type="sphere" size="{r}" contype="2" conaffinity="1" condim="1" solref="-250000 -1000"/>
    </body>
  </worldbody>
</mujoco>)",
                     fmt::arg("nxy", c.vertices_xy), fmt::arg("nz", c.vertices_z), fmt::arg("sp", sp),
                     fmt::arg("sz", sz), fmt::arg("zc", -kThickness / 2), fmt::arg("mass", kMass),
                     fmt::arg("cxy", c.cells_xy), fmt::arg("cz", c.cells_z), fmt::arg("pins", pins),
                     fmt::arg("r", kRadius));
}

// The same model through mjSpec.
ModelPtr FromSpec(const Case& c) {
  SpecPtr spec(mj_makeSpec());
  spec->option.timestep = 0.001;
  spec->option.integrator = mjINT_DISCRETE;
  mjsBody* world = mjs_findBody(spec.get(), "world");
  TrilinearGrid g;
  g.name = "pad";
  g.vertices = {c.vertices_xy, c.vertices_xy, c.vertices_z};
  g.cells = {c.cells_xy, c.cells_xy, c.cells_z};
  g.spacing_m = Eigen::Vector3d(kSide / (c.vertices_xy - 1), kSide / (c.vertices_xy - 1),
                                kThickness / (c.vertices_z - 1));
  g.center_m = Eigen::Vector3d(0, 0, -kThickness / 2);
  g.radius_m = 0.00005;
  g.mass_kg = kMass;
  const int n = c.cells_xy;
  mjsFlex* f = AddTrilinearGrid(spec.get(), world, g, [&](int i, int j, int k) {
    return k == 0 || (c.pin_sides && (i == 0 || i == n || j == 0 || j == n));
  });
  f->young = 60000;
  f->poisson = 0.45;
  f->damping = 0.01;
  f->condim = 3;
  f->solref[0] = -250000;
  f->solref[1] = -1000;
  f->selfcollide = mjFLEXSELF_NONE;
  f->contype = 1;
  f->conaffinity = 2;
  mjsBody* probe = mjs_addBody(world, nullptr);
  mjs_setName(probe->element, "probe");
  probe->mocap = 1;
  probe->pos[2] = 0.006;
  mjsGeom* s = mjs_addGeom(probe, nullptr);
  s->type = mjGEOM_SPHERE;
  s->size[0] = kRadius;
  s->contype = 2;
  s->conaffinity = 1;
  s->condim = 1;
  s->solref[0] = -250000;
  s->solref[1] = -1000;
  return CompileSpec(spec.get(), "flex grid test");
}

class FlexGridTest : public ::testing::TestWithParam<Case> {};

TEST_P(FlexGridTest, EqualsTheMjcfFlexcompStepByStep) {
  const Case c = GetParam();
  ModelPtr a = LoadModelFromString(FlexcompXml(c), "flexcomp");
  ModelPtr b = FromSpec(c);
  ASSERT_EQ(a->nq, b->nq);
  ASSERT_EQ(a->nv, b->nv);
  ASSERT_EQ(a->nbody, b->nbody);
  ASSERT_EQ(a->nflexnode, b->nflexnode);
  ASSERT_EQ(a->nflexvert, b->nflexvert);
  double free_mass = 0;
  for (int i = 0; i < a->nv; ++i) {
    EXPECT_EQ(a->dof_M0[i], b->dof_M0[i]) << "dof " << i;
    if (i % 3 == 0) free_mass += b->body_mass[b->dof_bodyid[i]];
  }
  EXPECT_NEAR(free_mass, kMass, 1e-15);  // the whole mass on the free nodes
  for (int i = 0; i < 3 * a->nflexnode; ++i) EXPECT_EQ(a->flex_node[i], b->flex_node[i]) << i;
  for (int i = 0; i < a->nflexnode; ++i) EXPECT_EQ(a->flex_nodebodyid[i], b->flex_nodebodyid[i]) << i;

  DataPtr da = MakeData(a.get()), db = MakeData(b.get());
  int touching = 0;
  for (int t = 0; t < 300; ++t) {
    // Down 1.5 mm into the pad with a sideways wobble.
    const double z = 0.006 - 2.5e-5 * t, x = 3e-4 * std::sin(0.05 * t);
    da->mocap_pos[0] = db->mocap_pos[0] = x;
    da->mocap_pos[2] = db->mocap_pos[2] = z;
    StepChecked(a.get(), da.get());
    StepChecked(b.get(), db.get());
    touching += da->ncon > 0;
    ASSERT_EQ(da->ncon, db->ncon) << "step " << t;
    ASSERT_EQ(0, std::memcmp(da->qpos, db->qpos, sizeof(mjtNum) * a->nq)) << "step " << t;
  }
  EXPECT_GT(touching, 50);  // the probe pressed in for most of the run
}

INSTANTIATE_TEST_SUITE_P(Pads, FlexGridTest,
                         ::testing::Values(Case{17, 3, 8, 2, true},    // the flex pad's grid
                                           Case{7, 5, 3, 2, false},    // the tissue rig's, sides free
                                           Case{9, 3, 4, 1, false}));  // one layer of cells

TEST(FlexGridOptionsTest, RangesNameTheField) {
  SpecPtr spec(mj_makeSpec());
  mjsBody* world = mjs_findBody(spec.get(), "world");
  TrilinearGrid g;
  g.name = "pad";
  g.vertices = {1, 2, 2};
  RTW_EXPECT_THROWS_MESSAGE(AddTrilinearGrid(spec.get(), world, g), std::invalid_argument,
                            "^flex grid pad: vertices\\[0\\]: 1 is not in \\[2, 1000\\]$");
  g.vertices = {3, 3, 3};
  g.mass_kg = -1;
  RTW_EXPECT_THROWS_MESSAGE(AddTrilinearGrid(spec.get(), world, g), std::invalid_argument,
                            "mass_kg: must be > 0");
  g.mass_kg = 1;
  g.spacing_m.y() = std::nan("");
  RTW_EXPECT_THROWS_MESSAGE(AddTrilinearGrid(spec.get(), world, g), std::invalid_argument,
                            "spacing_m\\[1\\]: must be > 0");
  g.spacing_m.y() = 0.01;
  RTW_EXPECT_THROWS_MESSAGE(AddTrilinearGrid(spec.get(), world, g, [](int, int, int) { return true; }),
                            std::invalid_argument, "^flex grid pad: every node is pinned$");
  g.cells = {0, 0, 0};
  RTW_EXPECT_THROWS_MESSAGE(AddTrilinearGrid(spec.get(), world, g, [](int, int, int k) { return k == 0; }),
                            std::invalid_argument, "no pins");
}

}  // namespace
}  // namespace rtw::twin
