#include "haptics/flex_tissue.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "twin/indentation.h"
#include "twin/model.h"

namespace rtw::haptics {
namespace {

TEST(FlexTissue, DefaultPadIsTheScenePad) {
  // The stand-alone pad has the scene's flex: same vertices and dofs.
  const twin::ModelPtr scene = twin::LoadModel(std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/scene_training_box.xml");
  const int f = twin::RequireId(scene.get(), mjOBJ_FLEX, "pad");
  const FlexPad pad({}, 1e-3);
  EXPECT_EQ(pad.vertices(), scene->flex_vertnum[f]);
  EXPECT_EQ(pad.vertices(), 17 * 17 * 3);
  // The benchmark's heavier pad: 4x the vertices at least, and it steps at
  // the slow model's 50 ms without a MuJoCo warning (StepChecked throws).
  FlexPadOptions big;
  big.cells = 12;
  big.vertices_per_cell = 3;
  FlexPad heavy(big, 0.05);
  EXPECT_GE(heavy.vertices(), 4 * pad.vertices());
  EXPECT_GT(heavy.dofs(), 2 * pad.dofs());
  for (int n = 1; n <= 10; ++n) heavy.Step(Eigen::Vector3d(0, 0, big.probe_radius_m - 4e-3 * std::min(1.0, n / 5.0)));
  EXPECT_GT(heavy.Force().z(), 0.1);
}

TEST(FlexTissue, IndentationForceAndTangent) {
  FlexPadOptions o;
  o.cells = 4;
  FlexPad pad(o, 1e-3);
  // Press 2 mm quasi-statically (0.4 s ramp, 0.1 s hold).
  Eigen::Vector3d f;
  Eigen::Vector3d p(0, 0, o.probe_radius_m);
  for (int n = 1; n <= 500; ++n) {
    p.z() = o.probe_radius_m - 2e-3 * std::min(1.0, n / 400.0);
    f = pad.Step(p);
  }
  // The tissue pushes the sphere out (+z), without much sideways force.
  EXPECT_GT(f.z(), 0.05);
  EXPECT_LT(std::abs(f.x()), 0.05 * f.z());
  // Physics: between the half-space (Hertz) and the bonded-layer force of
  // the pad's material and thickness, within the coarse mesh's error.
  const double hertz = twin::HertzForce(o.young_pa, o.poisson, o.probe_radius_m, 2e-3);
  const double bonded = twin::BondedLayerForce(o.young_pa, o.poisson, o.probe_radius_m, o.thickness_m, 2e-3);
  EXPECT_GT(f.z(), 0.3 * hertz) << hertz << " " << bonded;
  EXPECT_LT(f.z(), 3.0 * bonded) << hertz << " " << bonded;
  // The finite-difference tangent: pressing deeper (p.z down) raises the
  // normal force, dFz/dpz < 0; repeatable, and the pad's state is left as
  // it was.
  const Eigen::Vector3d before = pad.Force();
  const Eigen::Matrix3d k = pad.TangentStiffness(p);
  EXPECT_LT(k(2, 2), 0.0);
  EXPECT_TRUE(pad.Force().isApprox(before, 1e-12));
  const Eigen::Vector3d f_same = pad.TangentStiffness(p).col(2);
  EXPECT_TRUE(f_same.isApprox(k.col(2), 1e-9));
}

// The pad at 1 kHz under the multirate stimulus (indent 3 +- 2 mm at 2 Hz
// with a tangential wiggle): the contact force is smooth while the sphere
// presses and while it rises. Wherever the force's 21 ms mean exceeds 0.1 N
// no step reads under a fifth of it (the contact once opened and closed
// every few steps on unloading).
TEST(FlexTissue, ContactDoesNotChatterOnUnloading) {
  FlexPad pad(FlexPadOptions{}, 1e-3);
  const double r = FlexPadOptions{}.probe_radius_m;
  std::vector<double> f;
  for (int n = 1; n <= 1500; ++n) {
    const double t = 1e-3 * n, s = std::min(1.0, t / 0.25), ramp = s * s * (3 - 2 * s);
    const double depth = ramp * (3e-3 + 2e-3 * std::sin(2 * M_PI * 2 * t));
    f.push_back(pad.Step(Eigen::Vector3d(1e-3 * std::sin(2 * M_PI * 1.4 * t), 0, r - depth)).z());
  }
  int loaded = 0, dropped = 0;
  for (std::size_t i = 10; i + 10 < f.size(); ++i) {
    double mean = 0;
    for (std::size_t j = i - 10; j <= i + 10; ++j) mean += f[j] / 21;
    if (mean < 0.1) continue;
    ++loaded;
    if (f[i] < 0.2 * mean) ++dropped;
  }
  std::printf("%d of %d loaded steps under a fifth of their 21 ms mean\n", dropped, loaded);
  EXPECT_GT(loaded, 1000);
  EXPECT_EQ(dropped, 0);
}

TEST(FlexTissue, MultirateOnThePad) {
  FlexPadOptions pad;
  pad.cells = 4;
  MultirateOptions o;
  o.model_rate_hz = 20;
  o.duration_s = 0.8;
  const auto runs = RunFlexMultirate(pad, o, {MultirateParadigm::kZoh, MultirateParadigm::kLpf, MultirateParadigm::kLocal});
  ASSERT_EQ(runs.size(), 3u);
  const MultirateRun &zoh = runs[0], &lpf = runs[1], &local = runs[2];
  EXPECT_EQ(zoh.full_updates, 16);
  ASSERT_EQ(zoh.time_s.size(), 800u);
  for (int n = 0; n < 800; ++n) {
    // zoh holds the slow pad's force; local starts from it at each update.
    EXPECT_TRUE(zoh.multirate_n[n].isApprox(zoh.model_n[n], 1e-12)) << n;
    if (n % 50 == 0) {
      EXPECT_TRUE(local.multirate_n[n].isApprox(local.model_n[n], 1e-12)) << n;
    }
    EXPECT_TRUE(zoh.reference_n[n].isApprox(local.reference_n[n], 1e-12)) << n;  // one reference run
  }
  // The slow pad follows the reference in the mean (the SNR, as thesis 6.1
  // defines it, is well above 0 dB) at a fraction of the reference's cost.
  for (const MultirateRun* r : {&zoh, &lpf, &local}) {
    EXPECT_GT(r->snr_normal_db, 3.0);
    EXPECT_TRUE(std::isfinite(r->lag_normal_ms));
  }
  EXPECT_LT(zoh.full_updates * zoh.full_update_s, 0.5 * 800 * zoh.reference_step_s);
  EXPECT_THROW(FlexMultirateModel(pad, 1000, 20, MultirateParadigm::kReduced), std::invalid_argument);
  FlexPadOptions bad = pad;
  bad.poisson = 0.5;
  EXPECT_THROW(FlexPad(bad, 1e-3), std::invalid_argument);
  MultirateOptions deep = o;
  deep.depth_m = 9e-3;
  EXPECT_THROW(RunFlexMultirate(pad, deep, {MultirateParadigm::kZoh}), std::invalid_argument);
}

}  // namespace
}  // namespace rtw::haptics
