// The palpation scene (thesis 4.6): geometry read from the model as the MJCF
// says, the probe's force sensor against the contact forces, the Cartesian
// slave in free space, and the gel against physics: stiffer over the rod than
// away from it, near the bonded elastic layer away from it, stable at 1 kHz,
// and no tunnelling.
#include "rtwin/twin/palpation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "rtwin/haptics/contact_mechanics.h"
#include "rtwin/twin/stepping_loop.h"
#include "tests/test_support.h"

namespace rtw::twin {
namespace {

const std::filesystem::path kScenes = testing::kMjcf;

TEST(PalpationTest, ScenePathsAndBadInput) {
  EXPECT_EQ(PalpationScenePath(kScenes, 12).filename(), "scene_palpation_12.xml");
  RTW_EXPECT_THROWS_MESSAGE(PalpationScenePath(kScenes, 9), std::invalid_argument,
      "palpation sample 9 mm: the samples are 8, 10, 12 and 14 mm");
  RTW_EXPECT_THROWS_MESSAGE(PalpationScenePath(kScenes, -8), std::invalid_argument,
      "palpation sample -8 mm: the samples are 8, 10, 12 and 14 mm");
  // The training box is no palpation scene: the message names the file.
  RTW_EXPECT_THROWS_MESSAGE(LoadPalpationScene(kScenes / "scene_training_box.xml"), std::invalid_argument,
                            "scene_training_box\\.xml.*probe");
  RTW_EXPECT_THROWS_MESSAGE(LoadPalpationScene(kScenes / "no_such_scene.xml"), std::invalid_argument,
      ".*no_such_scene\\.xml: cannot load MuJoCo model: ParseXML: Error opening file '.*no_such_scene\\.xml'");
}

// What the generator wrote (spec teleop.md 7): a 120 x 45 x 18 mm well, a
// 6.35 mm rod across the width 30 mm from the -x end wall, its top 8-14 mm
// deep; a 20 mm hemisphere whose lowest point is the tool tip.
TEST(PalpationTest, GeometryReadFromTheModelIsTheSample) {
  for (int depth : kPalpationDepthsMm) {
    const PalpationScene s = LoadPalpationScene(PalpationScenePath(kScenes, depth));
    const GelGeometry& g = s.gel;
    EXPECT_NEAR(g.length, 0.120, 1e-12);
    EXPECT_NEAR(g.width, 0.045, 1e-12);
    EXPECT_NEAR(g.depth, 0.018, 1e-12);
    EXPECT_NEAR(g.rod_radius, 0.00635 / 2, 1e-12);
    EXPECT_NEAR(g.rod_top_depth, depth * 1e-3, 1e-12);
    EXPECT_EQ(g.rod_side, -1);
    EXPECT_NEAR(g.rod_offset, -0.060 + 0.030, 1e-9);  // 30 mm from the end wall
    EXPECT_NEAR((g.p_WoRod_W - g.p_WoGel_W).dot(g.normal_W), -(depth * 1e-3 + g.rod_radius), 1e-9);
    EXPECT_NEAR(std::abs(g.rod_axis_W.dot(Eigen::Vector3d::UnitY())), 1.0, 1e-12);
    EXPECT_NEAR(g.long_axis_W.dot(Eigen::Vector3d::UnitX()), 1.0, 1e-12);
    EXPECT_NEAR(g.normal_W.dot(Eigen::Vector3d::UnitZ()), 1.0, 1e-12);
    EXPECT_GT(g.young, 1e3);
    EXPECT_LT(g.young, 1e6);
    EXPECT_NEAR(g.poisson, 0.45, 1e-12);
    EXPECT_NEAR(s.probe.radius, 0.010, 1e-12);
    EXPECT_EQ(s.arm.prefix, "right_");
    EXPECT_NEAR(s.geometry.wrist_to_tip, 0.05, 1e-12);
    // The tip is the sphere's lowest point when the probe points down (home).
    DataPtr d = MakeData(s.model.get());
    ResetPalpation(s, d.get());
    const Eigen::Vector3d c(d->geom_xpos + 3 * s.probe.geom);
    const Eigen::Vector3d tip = ProbeTipPosition(s.probe, d.get());
    EXPECT_NEAR((tip - (c - s.probe.radius * g.normal_W)).norm(), 0, 1e-9);
    EXPECT_NEAR((ProbeTipPosition(s.model.get(), d.get()) - tip).norm(), 0, 0);
    // Home: 20 mm above the gel centre, nothing touching, sensor tared.
    EXPECT_NEAR((tip - g.p_WoGel_W).dot(g.normal_W), 0.020, 1e-6);
    EXPECT_NEAR((tip - g.p_WoGel_W).head<2>().norm(), 0, 1e-6);
    EXPECT_EQ(d->ncon, 0);
  }
}

// The modulus is K_e = 0.35 N/mm (thesis eq. 4.50) through the bonded layer:
// the tangent stiffness of the analytic layer at 3 mm.
TEST(PalpationTest, ModulusIsTheNominalEnvironmentStiffness) {
  const PalpationScene s = LoadPalpationScene(kScenes / "scene_palpation.xml");
  EXPECT_NEAR(s.gel.rod_top_depth, kDefaultPalpationDepthMm * 1e-3, 1e-12);
  const GelGeometry& g = s.gel;
  const double h = 1e-6;
  const double k = (haptics::BondedLayerForce(g.young, g.poisson, s.probe.radius, g.depth, 0.003 + h) -
                    haptics::BondedLayerForce(g.young, g.poisson, s.probe.radius, g.depth, 0.003 - h)) /
                   (2 * h);
  EXPECT_NEAR(k, 350.0, 0.5);
}

// The sensor path (MuJoCo force sensor, tared, plus the contact sensor for the
// flex) agrees with the sum of the contact forces on the probe, in free space
// (zero but for the probe's inertia) and pressed into the gel.
TEST(PalpationTest, ProbeForceIsTheContactForce) {
  const PalpationScene s = LoadPalpationScene(kScenes / "scene_palpation_10.xml");
  PalpationPressOptions o;
  o.offset = 0.02;
  o.max_depth = 0.003;
  const PalpationPress p = PressProbe(s, o);
  ASSERT_FALSE(p.curve.empty());
  double worst = 0, peak = 0;
  for (const PalpationPressSample& x : p.curve) {
    worst = std::max(worst, std::abs(x.force - x.contact_force));
    peak = std::max(peak, x.contact_force);
  }
  std::printf("peak contact force %.3f N, |sensor - contacts| <= %.4f N\n", peak, worst);
  EXPECT_GT(peak, 0.3);
  // The difference is the 2.5 g probe's inertia: m a, about 10 mN here.
  EXPECT_LT(worst, 0.02);
}

// Force at 3 mm over the rod against away from it (the mirror point in the
// other half), every sample: stiffer over the rod by a clear margin that
// shrinks as the rod goes deeper; away from it the gel is the bonded elastic
// layer of its modulus within the discretisation's stiffening.
TEST(PalpationTest, GelOverTheRodIsStifferThanAwayFromIt) {
  double away = 0;
  {
    const PalpationScene s = LoadPalpationScene(PalpationScenePath(kScenes, 10));
    PalpationPressOptions o;
    o.offset = -s.gel.rod_offset;
    const PalpationPress p = PressProbe(s, o);
    away = p.force_at_max;
    const double analytic =
        haptics::BondedLayerForce(s.gel.young, s.gel.poisson, s.probe.radius, s.gel.depth, p.tip_depth_at_max);
    std::printf("away from the rod: %.3f N at %.3f mm; bonded layer %.3f N (x%.2f)\n", away,
                p.tip_depth_at_max * 1e3, analytic, away / analytic);
    EXPECT_NEAR(p.tip_depth_at_max, 0.003, 0.0003);
    // docs/palpation.md: the flex's element modulus takes its cells'
    // stiffening out; within x0.8-1.25 of the layer.
    EXPECT_GT(away, 0.8 * analytic);
    EXPECT_LT(away, 1.25 * analytic);
  }
  double previous = 1e9;
  for (int depth : kPalpationDepthsMm) {
    const PalpationScene s = LoadPalpationScene(PalpationScenePath(kScenes, depth));
    PalpationPressOptions o;
    o.offset = s.gel.rod_offset;
    const PalpationPress p = PressProbe(s, o);
    const double over = p.force_at_max;
    std::printf("sample %d mm: over the rod %.3f N at %.3f mm, away %.3f N: ratio %.3f\n", depth,
                over, p.tip_depth_at_max * 1e3, away, over / away);
    EXPECT_EQ(p.refused, 0);
    EXPECT_NEAR(p.tip_depth_at_max, 0.003, 0.0003);
    // Measurably stiffer: at least 1.5% (the 14 mm sample, 2.5 % in the
    // finite-element reference, docs/palpation.md).
    EXPECT_GT(over, 1.015 * away) << depth;
    // Deeper rods are felt less.
    EXPECT_LT(over, previous) << depth;
    previous = over;
  }
}

// MeasureStiffnessContrast is the two presses above, mirrored about the
// centre.
TEST(PalpationTest, StiffnessContrastOfASample) {
  const PalpationScene s = LoadPalpationScene(PalpationScenePath(kScenes, 12));
  const StiffnessContrast c = MeasureStiffnessContrast(s, 0.003);
  std::printf("12 mm: over %.3f N (%.1f N/m), away %.3f N (%.1f N/m), ratio %.3f\n", c.force_over,
              c.stiffness_over, c.force_away, c.stiffness_away, c.ratio);
  EXPECT_GT(c.ratio, 1.03);
  EXPECT_NEAR(c.ratio, c.force_over / c.force_away, 1e-12);
  EXPECT_NEAR(c.stiffness_away, c.force_away / c.tip_depth_away, 1e-9);
  EXPECT_NEAR(c.tip_depth_over, 0.003, 0.0003);
  EXPECT_NEAR(c.tip_depth_away, 0.003, 0.0003);
}

// Held at 3 mm for 1 s at 1 kHz: no MuJoCo warning (PressProbe throws), the
// force settles and does not oscillate more at the end than early in the hold.
TEST(PalpationTest, ContactIsStableAtOneKilohertz) {
  const PalpationScene s = LoadPalpationScene(PalpationScenePath(kScenes, 8));
  PalpationPressOptions o;
  o.offset = s.gel.rod_offset;
  o.hold = 1.0;
  const PalpationPress p = PressProbe(s, o);
  const double t_end = p.curve.back().t;
  const auto window = [&](double from, double to, double* mean, double* spread) {
    double sum = 0, lo = 1e9, hi = -1e9;
    int n = 0;
    for (const PalpationPressSample& x : p.curve) {
      if (x.t < from || x.t > to) continue;
      sum += x.force;
      lo = std::min(lo, x.force);
      hi = std::max(hi, x.force);
      ++n;
    }
    *mean = sum / n;
    *spread = hi - lo;
  };
  double early_mean, early_spread, late_mean, late_spread;
  window(t_end - 0.8, t_end - 0.5, &early_mean, &early_spread);
  window(t_end - 0.3, t_end, &late_mean, &late_spread);
  std::printf("hold: %.4f N (spread %.4f N) then %.4f N (spread %.4f N)\n", early_mean,
              early_spread, late_mean, late_spread);
  EXPECT_GT(late_mean, 0.5);
  EXPECT_LT(late_spread, 0.01 * late_mean);              // settled: within 1%
  EXPECT_LE(late_spread, early_spread + 1e-3 * late_mean);  // no growing oscillation
  // The 8 x 2 x 1 quadratic gel still relaxes slowly here (2.2 % from the
  // early to the late window, measured, with the spread shrinking).
  EXPECT_NEAR(late_mean, early_mean, 0.03 * late_mean);
}

// Pressed 1 mm deeper than the rod's top (over the rod) and than the gel's
// bottom (away from it), with the servo's full effort: going deeper never
// lowers the force (a drop while the tip is at or below the depth of the
// force's peak), and the probe ends above the rod and the gel's bottom with
// a large force (ten times the palpation forces).
TEST(PalpationTest, ProbeCannotTunnel) {
  const PalpationScene s = LoadPalpationScene(PalpationScenePath(kScenes, 8));
  for (const auto& [offset, limit, label] :
       {std::tuple{s.gel.rod_offset, s.gel.rod_top_depth, "over the rod"},
        std::tuple{-s.gel.rod_offset, s.gel.depth, "away from the rod"}}) {
    PalpationPressOptions o;
    o.offset = offset;
    o.max_depth = limit + 0.001;
    o.speed = 0.02;
    o.hold = 0.05;
    const PalpationPress p = PressProbe(s, o);
    // Mean force per 0.5 mm of tip depth: it must not fall from one bin to
    // the next (at the stop the force rings about its level in one bin).
    std::vector<double> sum(64, 0.0);
    std::vector<int> count(64, 0);
    double peak = 0, deepest = 0;
    for (const PalpationPressSample& x : p.curve) {
      if (x.tip_depth <= 0) continue;
      const int b = std::min(63, static_cast<int>(x.tip_depth / 0.0005));
      sum[b] += x.force;
      ++count[b];
      peak = std::max(peak, x.force);
      deepest = std::max(deepest, x.tip_depth);
    }
    double drop = 0, last = -1e9, drop_at = 0;
    for (int b = 0; b < 64; ++b) {
      if (count[b] == 0) continue;
      const double mean = sum[b] / count[b];
      if (last - mean > drop) {
        drop = last - mean;
        drop_at = b * 0.5;
      }
      last = std::max(last, mean);
    }
    std::printf("%s: peak %.2f N, deepest tip %.3f mm (limit %.2f mm), largest drop going "
                "deeper %.4f N at %.1f mm\n",
                label, peak, deepest * 1e3, limit * 1e3, drop, drop_at);
    EXPECT_GT(peak, 15.0) << label;
    // At most the rigid contact's penetration (0.1 mm) beyond the rod's top.
    EXPECT_LT(deepest, limit + 1e-4) << label;
    EXPECT_LT(drop, 0.01 * peak) << label;
  }
}

// The slave follows a commanded tip path in free space (10 mm above the gel,
// a scan along the long axis at 20 mm/s, then a hold) through the IK and the
// servo: within 0.5 mm rms and 2 mm at worst while scanning (the servo's
// lag at the turns; measured 0.29 and 1.18 mm), within 0.2 mm when held.
TEST(PalpationTest, CartesianSlaveTracksInFreeSpace) {
  const PalpationScene s = LoadPalpationScene(kScenes / "scene_palpation.xml");
  const mjModel* m = s.model.get();
  DataPtr data = MakeData(m);
  mjData* d = data.get();
  ResetPalpation(s, d);
  const GelGeometry& g = s.gel;
  const Eigen::Vector3d start = ProbeTipPosition(s.probe, d);
  const Eigen::Vector3d centre = g.p_WoGel_W + 0.010 * g.normal_W;
  const double scan_end = 0.5 + 0.12 / 0.020, t_end = scan_end + 0.5;
  const auto path = [&](double t) -> Eigen::Vector3d {
    if (t < 0.5) return start + (t / 0.5) * (centre - start);
    // From the centre to -30 mm, to +30 mm and back, at 20 mm/s; then held.
    const double u = std::min(t - 0.5, scan_end - 0.5) * 0.020;
    const double x = u < 0.03 ? -u : u < 0.09 ? -0.03 + (u - 0.03) : 0.03 - (u - 0.09);
    return centre + x * g.long_axis_W;
  };
  CartesianSlave slave(s);
  Status worst_status = Status::kOk;
  FunctionController c([&](double t, std::span<ServoTarget> targets) {
    const Status st = slave.Command(m, d, path(t), targets);
    if (st != Status::kOk) worst_status = st;
  });
  SteppingLoop loop(m, d, {s.arm}, &c);
  loop.StartHere();
  double sq = 0, worst = 0, held = 0;
  int n = 0;
  while (loop.time() < t_end - 0.5 * m->opt.timestep) {
    loop.Step();
    if (loop.time() < 0.8) continue;  // after the move to the scan line
    const double e = (ProbeTipPosition(s.probe, d) - path(loop.time())).norm();
    if (loop.time() <= scan_end) {
      sq += e * e;
      worst = std::max(worst, e);
      ++n;
    } else if (loop.time() > t_end - 0.2) {
      held = std::max(held, e);
    }
  }
  const double rms = std::sqrt(sq / n);
  std::printf("free-space tracking: scan rms %.3f mm, max %.3f mm over %d steps; held %.3f mm\n",
              rms * 1e3, worst * 1e3, n, held * 1e3);
  EXPECT_EQ(worst_status, Status::kOk);
  EXPECT_EQ(slave.refused(), 0);
  EXPECT_LT(rms, 0.5e-3);
  EXPECT_LT(worst, 2.0e-3);
  EXPECT_LT(held, 0.2e-3);
  EXPECT_EQ(d->ncon, 0);  // stayed in free space
}

// Beyond the arm's reach the slave refuses the command and holds the last
// reachable target.
TEST(PalpationTest, CartesianSlaveHoldsTheLastReachableTarget) {
  const PalpationScene s = LoadPalpationScene(kScenes / "scene_palpation.xml");
  const mjModel* m = s.model.get();
  DataPtr d = MakeData(m);
  ResetPalpation(s, d.get());
  CartesianSlave slave(s);
  std::vector<ServoTarget> targets(1);
  const Eigen::Vector3d ok = s.gel.p_WoGel_W + 0.01 * s.gel.normal_W;
  ASSERT_EQ(slave.Command(m, d.get(), ok, targets), Status::kOk);
  const ActuatedJoints held = targets[0].position;
  // Above the port, and far to the side: unreachable.
  for (const Eigen::Vector3d& bad :
       {Eigen::Vector3d(s.gel.p_WoGel_W + 0.5 * s.gel.normal_W),
        Eigen::Vector3d(s.gel.p_WoGel_W + Eigen::Vector3d(0.6, 0, 0)),
        Eigen::Vector3d(std::nan(""), 0, 0)}) {
    EXPECT_NE(slave.Command(m, d.get(), bad, targets), Status::kOk);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(targets[0].position.l[i], held.l[i]);
    EXPECT_EQ(targets[0].position.t6, held.t6);
  }
  EXPECT_EQ(slave.refused(), 3);
  EXPECT_EQ((slave.last_tip() - ok).norm(), 0);
}

}  // namespace
}  // namespace rtw::twin
