#include "rtwin/experiments/flex_tissue.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "tests/test_support.h"

#include "rtwin/control/state_space.h"
#include "rtwin/experiments/indentation.h"
#include "rtwin/twin/model.h"

namespace rtw::experiments {
namespace {

TEST(FlexTissue, DefaultPadIsTheFormerScenePad) {
  // The stand-alone pad is the scene's former trilinear patch: the
  // scene's vertex grid (17 x 17 x 3), 7 x 7 x 2 free nodes.
  const twin::ModelPtr scene = twin::LoadModel(std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/scene_training_box.xml");
  const int f = twin::RequireId(scene.get(), mjOBJ_FLEX, "pad");
  const FlexPad pad({}, 1e-3);
  EXPECT_EQ(pad.vertices(), scene->flex_vertnum[f]);
  EXPECT_EQ(pad.vertices(), 17 * 17 * 3);
  EXPECT_EQ(pad.dofs(), 3 * 7 * 7 * 2);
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
  const double hertz = haptics::HertzForce(o.young_pa, o.poisson, o.probe_radius_m, 2e-3);
  const double bonded = haptics::BondedLayerForce(o.young_pa, o.poisson, o.probe_radius_m, o.thickness_m, 2e-3);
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
  haptics::MultirateOptions o;
  o.model_rate_hz = 20;
  o.duration_s = 0.8;
  const auto runs = RunFlexMultirate(pad, o, {haptics::MultirateParadigm::kZoh, haptics::MultirateParadigm::kLpf, haptics::MultirateParadigm::kLocal});
  ASSERT_EQ(runs.size(), 3u);
  const haptics::MultirateRun &zoh = runs[0], &lpf = runs[1], &local = runs[2];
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
  for (const haptics::MultirateRun* r : {&zoh, &lpf, &local}) {
    EXPECT_GT(r->snr_normal_db, 3.0);
    EXPECT_TRUE(std::isfinite(r->lag_normal_ms));
  }
  EXPECT_LT(zoh.full_updates * zoh.full_update_s, 0.5 * 800 * zoh.reference_step_s);
  FlexReducedOptions bad_reduced;
  bad_reduced.rel_tol = 0;
  RTW_EXPECT_THROWS_MESSAGE(FlexMultirateModel(pad, 1000, 20, haptics::MultirateParadigm::kReduced, bad_reduced), std::invalid_argument,
      "rel_tol: must be in \\(0, 1\\) \\(got 0\\)");
  FlexPadOptions bad = pad;
  bad.poisson = 0.5;
  RTW_EXPECT_THROWS_MESSAGE(FlexPad(bad, 1e-3), std::invalid_argument, "poisson: must be in \\[0, 0\\.5\\)");
  haptics::MultirateOptions deep = o;
  deep.depth_m = 9e-3;
  RTW_EXPECT_THROWS_MESSAGE(RunFlexMultirate(pad, deep, {haptics::MultirateParadigm::kZoh}), std::invalid_argument,
      "depth_m: depth \\+ amplitude must stay below 80% of the pad's thickness");
}

// The small pad pressed 2 mm into it at 1 kHz and held.
FlexPad PressedPad(const FlexPadOptions& o, double depth, Eigen::Vector3d* p) {
  FlexPad pad(o, 1e-3);
  for (int n = 1; n <= 500; ++n) {
    *p = Eigen::Vector3d(0, 0, o.probe_radius_m - depth * std::min(1.0, n / 300.0));
    pad.Step(*p);
  }
  return pad;
}

// The 4-cell pad pressed 2 mm, linearised there.
struct Pressed {
  FlexPadOptions options;
  Eigen::Vector3d p;
  FlexPad pad;
  FlexLinearization lin;
};
Pressed PressedAndLinearized() {
  FlexPadOptions o;
  o.cells = 4;
  Eigen::Vector3d p;
  FlexPad pad = PressedPad(o, 2e-3, &p);
  FlexLinearization lin = pad.Linearize(p);
  return {o, p, std::move(pad), std::move(lin)};
}

TEST(FlexTissue, LinearizationPredictsThePad) {
  // The linearised one-step map (mjd_transitionFD for the state, mocap
  // differences for the probe) run on a small probe motion against the pad
  // itself: the force deviation over 100 steps.
  Pressed pr = PressedAndLinearized();
  FlexPad& pad = pr.pad;
  const Eigen::Vector3d p = pr.p;
  const FlexLinearization& lin = pr.lin;
  const control::StateSpace& g = lin.system;
  EXPECT_EQ(g.states(), 2 * pad.dofs());
  EXPECT_EQ(g.inputs(), 3);
  EXPECT_EQ(g.outputs(), 3);
  EXPECT_DOUBLE_EQ(g.sample_time, 1e-3);
  EXPECT_GT(lin.contacts, 0);
  EXPECT_TRUE(control::IsStable(g));
  // The operating force is the pad's own (Linearize leaves the state alone).
  const Eigen::Vector3d f0 = lin.force;
  EXPECT_GT(f0.z(), 0.3);
  // D: the direct contact stiffness; pushing in raises the normal force.
  EXPECT_LT(g.D(2, 2), 0);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(g.states());
  double err = 0, scale = 0;
  for (int n = 0; n < 100; ++n) {
    const double s = std::sin(2 * std::numbers::pi * n / 100.0);
    const Eigen::Vector3d du(3e-5 * s, 0, -5e-5 * s);  // 0.05 mm deeper and back, 0.03 mm sideways
    const Eigen::Vector3d y_lin = g.C * x + g.D * du;
    x = g.A * x + g.B * du;
    const Eigen::Vector3d y = pad.Step(p + du) - f0;
    err = std::max(err, (y - y_lin).norm());
    scale = std::max(scale, y.norm());
  }
  // 13 % measured: the contact's impedance bends within 0.01 mm (a 0.01 mm
  // step gives 16 % less force than D says), and friction adds some (2 %
  // without it); the linearisation is exact to first order only.
  std::printf("linearisation: max |dF| %.4f N, max error %.5f N\n", scale, err);
  EXPECT_GT(scale, 0.05);
  EXPECT_LT(err, 0.2 * scale);
}

TEST(FlexTissue, ReductionOfTheLinearisedPad) {
  Pressed pr = PressedAndLinearized();
  FlexPad& pad = pr.pad;
  const FlexPadOptions& o = pr.options;
  const FlexLinearization& lin = pr.lin;
  const FlexReduction r = ReduceFlexLinearization(lin, 0, 1e-3);
  std::printf("reduction: full %d, reduced %d, bound %.3g N/m of %.4g N/m\n", r.full_order, r.reduced.states(),
              r.error_bound, r.gain);
  EXPECT_EQ(r.full_order, lin.system.states());
  EXPECT_GT(r.reduced.states(), 0);
  EXPECT_LT(r.reduced.states(), r.full_order / 3);
  EXPECT_LE(r.error_bound, 1e-3 * r.gain);
  EXPECT_TRUE(r.reduced.discrete());
  EXPECT_TRUE(control::IsStable(r.reduced));
  // The bound holds on the unit circle, and the reduced model keeps the
  // static stiffness.
  const control::FrequencyResponse full(lin.system), red(r.reduced);
  for (double theta : {0.0, 0.01, 0.1, 0.5, 1.5, 3.14159}) {
    const double e = (full.At(std::polar(1.0, theta)) - red.At(std::polar(1.0, theta))).jacobiSvd().singularValues()(0);
    EXPECT_LE(e, r.error_bound * (1 + 1e-6) + 1e-9) << theta;
  }
  // A lower order by request; a pad out of contact reduces to nothing.
  EXPECT_EQ(ReduceFlexLinearization(lin, 4, 1e-3).reduced.states(), 4);
  FlexPad free(o, 1e-3);
  const FlexLinearization none = free.Linearize(Eigen::Vector3d(0, 0, 0.01));
  EXPECT_EQ(none.contacts, 0);
  EXPECT_EQ(ReduceFlexLinearization(none, 0, 1e-3).reduced.states(), 0);
  EXPECT_TRUE(r.ok);
  EXPECT_LE(r.spectral_radius, 1.01);
  // Poles far outside the unit circle (contacts switching within a
  // difference step) are reported, not reduced.
  FlexLinearization unstable = lin;
  unstable.system.A *= 1.5 / r.spectral_radius;
  const FlexReduction u = ReduceFlexLinearization(unstable, 0, 1e-3);
  EXPECT_FALSE(u.ok);
  EXPECT_NEAR(u.spectral_radius, 1.5, 1e-6);
  EXPECT_EQ(u.reduced.states(), 0);
  RTW_EXPECT_THROWS_MESSAGE(ReduceFlexLinearization(lin, -1, 1e-3), std::invalid_argument,
      "order: must be in \\[0, [-+0-9.eE]+\\], 0: by rel_tol \\(got -1\\)");
  RTW_EXPECT_THROWS_MESSAGE(pad.Linearize(Eigen::Vector3d(0, 0, NAN)), std::invalid_argument,
      "FlexPad::Linearize: non-finite probe position");
}

TEST(FlexTissue, ReducedModelPredictsBetweenUpdates) {
  // Thesis 6.2: between two updates of the full model, the 1 kHz reduced
  // model of its linearisation carries the force on; the nonlinear pad at
  // 1 kHz is the truth, the held force (zoh) the baseline.
  FlexPadOptions o;
  o.cells = 4;
  FlexPad pad(o, 1e-3);
  auto position = [&](int n) {
    const double t = n * 1e-3, r = std::min(1.0, t / 0.25);
    return Eigen::Vector3d(0, 0, o.probe_radius_m - r * (3e-3 + 2e-3 * std::sin(2 * std::numbers::pi * 2 * t)));
  };
  int n = 1;
  for (; n <= 300; ++n) pad.Step(position(n));
  const Eigen::Vector3d p0 = position(n);
  const FlexLinearization lin = pad.Linearize(p0);
  const FlexReduction red = ReduceFlexLinearization(lin, 0, 1e-3);
  ASSERT_GT(red.reduced.states(), 0);
  const control::StateSpace& g = red.reduced;
  Eigen::VectorXd z = Eigen::VectorXd::Zero(g.states());
  double e_red = 0, e_zoh = 0;
  for (int k = 0; k < 50; ++k, ++n) {  // one 20 Hz update interval
    const Eigen::Vector3d du = position(n) - p0;
    const Eigen::Vector3d f_red = lin.force + g.C * z + g.D * du;
    z = g.A * z + g.B * du;
    const Eigen::Vector3d f = pad.Step(position(n));
    e_red += (f - f_red).squaredNorm();
    e_zoh += (f - lin.force).squaredNorm();
  }
  std::printf("over one 50 ms interval: rms error reduced (order %d) %.4f N, held %.4f N\n", g.states(),
              std::sqrt(e_red / 50), std::sqrt(e_zoh / 50));
  EXPECT_LT(e_red, 0.36 * e_zoh);  // rms error at most 0.6 of the held force's (0.49 measured)
}

TEST(FlexTissue, ReducedMultirateOnThePad) {
  FlexPadOptions pad;
  pad.cells = 4;
  haptics::MultirateOptions o;
  o.model_rate_hz = 20;
  o.duration_s = 0.8;
  FlexReducedOptions ro;
  ro.relinearize_every = 4;
  const auto runs = RunFlexMultirate(pad, o, {haptics::MultirateParadigm::kZoh, haptics::MultirateParadigm::kReduced}, {}, ro);
  const haptics::MultirateRun &zoh = runs[0], &red = runs[1];
  std::printf("zoh %.2f dB %.1f ms, reduced %.2f dB %.1f ms (order %d, %d linearisations, %.3f s each)\n",
              zoh.snr_normal_db, zoh.lag_normal_ms, red.snr_normal_db, red.lag_normal_ms, red.local_states,
              red.linearizations, red.linearize_s);
  // Linearised at the first update after contact, then every 4th of the 16.
  EXPECT_GE(red.linearizations, 3);
  EXPECT_LE(red.linearizations, 5);
  EXPECT_GT(red.local_states, 0);
  EXPECT_GT(red.linearize_s, 0);
  // The correction restarts at each update, and the tissue only pushes.
  for (int n = 0; n < 800; n += 50) EXPECT_TRUE(red.multirate_n[n].isApprox(red.model_n[n], 1e-12)) << n;
  for (const auto& f : red.multirate_n) EXPECT_GE(f.y(), 0);
  // The slow pad's own contact bounds both (docs/haptics.md); the reduced
  // model does not make it worse.
  EXPECT_GT(red.snr_normal_db, zoh.snr_normal_db - 1);
}

}  // namespace
}  // namespace rtw::experiments
