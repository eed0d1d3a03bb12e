// The synthetic open-suturing model: frames, determinism, the needle-driving
// geometry, human bandwidth and speeds, and the thesis's qualitative
// findings when the trials are replayed in the training box.
#include "rtwin/replay/synthetic_trial.h"

#include <algorithm>
#include <complex>
#include <string>

#include <gtest/gtest.h>

#include "rtwin/replay/placement.h"
#include "rtwin/replay/replay.h"
#include "rtwin/twin/model.h"
#include "tests/replay/test_util.h"
#include "tests/test_support.h"

namespace rtw::replay {
namespace {

using testing::Exactly;

SynthOptions Clean(int target, std::uint64_t seed) {
  SynthOptions o;
  o.target = target;
  o.seed = seed;
  o.position_noise = 0;
  o.rotation_noise = 0;
  o.drift = false;
  return o;
}

const SynthPhase& Phase(const SynthResult& r, const std::string& name) {
  for (const SynthPhase& p : r.phases) {
    if (p.name == name) return p;
  }
  ADD_FAILURE() << "no phase " << name;
  return r.phases.front();
}

// TargetSurfaceFrame comes from mjcf/rtw/suturing_targets.json (the file the
// MJCF generator reads too); it is, bit for bit, the frame its hard-coded
// rotations gave before (pinned here), so synthetic trials are unchanged.
TEST(SynthTrialTest, TargetFramesFromTheJsonAreTheOldOnes) {
  const double deg = kPi / 180.0, tilt = 45.0 * deg;
  const Eigen::Matrix3d along = RotZ(90.0 * deg), across = RotZ(180.0 * deg);
  const Eigen::Matrix3d before[6] = {along,
                                     across,
                                     RotX(tilt) * along,
                                     RotX(tilt) * across,
                                     RotZ(-45.0 * deg) * RotX(tilt) * along,
                                     RotZ(45.0 * deg) * RotX(tilt) * along};
  for (int k = 1; k <= 6; ++k) {
    const Pose<double> X_SP = TargetSurfaceFrame(k);
    for (int i = 0; i < 9; ++i) {
      EXPECT_EQ(X_SP.R.data()[i], before[k - 1].data()[i]) << "target " << k << " entry " << i;
    }
    EXPECT_TRUE(X_SP.p.isZero(0.0)) << k;
  }
  RTW_EXPECT_THROWS_MESSAGE(TargetSurfaceFrame(0), std::exception,
                            Exactly("target: must be 1..6 (kinematics.md), got 0"));
}

// The MJCF scenes pose the same targets (both from suturing_targets.json):
// the site `target` of scene k is P_k turned -90 deg about the normal
// (R_SG = R_SP Rz(-90 deg), docs/kinematics.md), the suture points 5 mm
// before and after the target along the stitch y_P.
TEST(SynthTrialTest, TheScenesPoseTheSameTargets) {
  for (int k = 1; k <= 6; ++k) {
    const std::string file =
        k == 1 ? "scene_training_box.xml" : "scene_training_box_target" + std::to_string(k) + ".xml";
    const twin::ModelPtr model = twin::LoadModel(std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/" + file);
    const mjModel* m = model.get();
    twin::DataPtr d = twin::MakeData(m);
    mj_forward(m, d.get());
    const auto site = [&](const char* name) {
      const int id = mj_name2id(m, mjOBJ_SITE, name);
      EXPECT_GE(id, 0) << file << " " << name;
      return std::max(id, 0);
    };
    const int target = site("target");
    Eigen::Matrix3d R_SG;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) R_SG(r, c) = d->site_xmat[9 * target + 3 * r + c];
    }
    const Pose<double> X_SP = TargetSurfaceFrame(k);
    EXPECT_LT((R_SG - X_SP.R * RotZ(-90.0 * kDeg)).norm(), 1e-9) << file;
    const Eigen::Vector3d y_P = X_SP.R.col(1);
    const int entry = site("entry"), exit = site("exit");
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(d->site_xpos[3 * target + i], 0.0, 1e-12) << file;
      EXPECT_NEAR(d->site_xpos[3 * entry + i], -0.005 * y_P[i], 1e-9) << file;
      EXPECT_NEAR(d->site_xpos[3 * exit + i], 0.005 * y_P[i], 1e-9) << file;
    }
  }
}

TEST(SynthTrialTest, TargetFramesAreTheDocumentedOnes) {
  for (int k = 1; k <= 6; ++k) {
    const Eigen::Matrix3d R = TargetSurfaceFrame(k).R;
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-15) << k;
    EXPECT_NEAR(R.determinant(), 1.0, 1e-15);
    EXPECT_LT(TargetSurfaceFrame(k).p.norm(), 1e-15);  // surface through the target
  }
  const Eigen::Vector3d x(1, 0, 0), y(0, 1, 0), z(0, 0, 1);
  // 1 and 2 horizontal; incision (x_P) along / across the optical axis y_S.
  EXPECT_LT((TargetSurfaceFrame(1).R.col(2) - z).norm(), 1e-15);
  EXPECT_LT((TargetSurfaceFrame(1).R.col(0) - y).norm(), 1e-15);
  EXPECT_LT((TargetSurfaceFrame(2).R.col(0) + x).norm(), 1e-15);
  // 3 and 4 tilted 45 deg towards the surgeon (-y_S).
  const Eigen::Vector3d n34(0, -std::sqrt(0.5), std::sqrt(0.5));
  EXPECT_LT((TargetSurfaceFrame(3).R.col(2) - n34).norm(), 1e-15);
  EXPECT_LT((TargetSurfaceFrame(4).R.col(2) - n34).norm(), 1e-15);
  EXPECT_LT((TargetSurfaceFrame(4).R.col(0) + x).norm(), 1e-15);
  // 5 and 6: the tilted surface turned -45 / +45 deg about the vertical.
  EXPECT_LT((TargetSurfaceFrame(5).R.col(2) - RotZ(-kPi / 4) * n34).norm(), 1e-15);
  EXPECT_LT((TargetSurfaceFrame(6).R.col(2) - RotZ(kPi / 4) * n34).norm(), 1e-15);
  RTW_EXPECT_THROWS_MESSAGE(TargetSurfaceFrame(7), std::exception,
                            Exactly("target: must be 1..6 (kinematics.md), got 7"));
}

TEST(SynthTrialTest, SeededAndSizedAsAsked) {
  SynthOptions o;
  o.seed = 5;
  o.target = 3;
  const SynthResult a = SynthesizeTrial(o);
  const SynthResult b = SynthesizeTrial(o);
  o.seed = 6;
  const SynthResult c = SynthesizeTrial(o);
  ASSERT_EQ(a.trial.streams.size(), 2u);
  EXPECT_EQ(a.trial.streams[0].name, "left");
  EXPECT_EQ(a.trial.streams[1].name, "right");
  const Stream& s = a.trial.streams[1];
  ASSERT_EQ(s.t.size(), 6001u);  // 60 s at 100 Hz
  EXPECT_DOUBLE_EQ(s.t.back(), 60.0);
  double diff = 0;
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    ASSERT_EQ(s.X[i].p, b.trial.streams[1].X[i].p);
    ASSERT_EQ(s.X[i].R, b.trial.streams[1].X[i].R);
    diff = std::max(diff, (s.X[i].p - c.trial.streams[1].X[i].p).norm());
  }
  EXPECT_GT(diff, 1e-3);  // another seed, another motion
  EXPECT_GT(a.nominal_duration, 30.0);
  EXPECT_LT(a.nominal_duration, 60.0);
  // Phases are in order and cover the trial.
  EXPECT_DOUBLE_EQ(a.phases.front().t_start, 0.0);
  EXPECT_DOUBLE_EQ(a.phases.back().t_end, 60.0);
  for (std::size_t k = 1; k < a.phases.size(); ++k) {
    EXPECT_DOUBLE_EQ(a.phases[k].t_start, a.phases[k - 1].t_end);
  }
  // Other durations and rates.
  SynthOptions d = o;
  d.duration = 0;
  d.rate = 50;
  const SynthResult nominal = SynthesizeTrial(d);
  EXPECT_NEAR(nominal.trial.streams[0].t.back(), nominal.nominal_duration, 0.02);
  d.duration = 10;
  RTW_EXPECT_THROWS_MESSAGE(SynthesizeTrial(d), std::invalid_argument,
                            "^duration: 10 s is too short for the task with seed 6");
}

TEST(SynthTrialTest, TheDriverRotatesAboutTheNeedleCentre) {
  for (int target : {1, 4, 6}) {
    const SynthResult r = SynthesizeTrial(Clean(target, 3));
    const Pose<double> X_SP = TargetSurfaceFrame(target);
    const double radius = 0.026 / kPi;
    const Eigen::Vector3d centre =
        X_SP * Eigen::Vector3d(0, 0, std::sqrt(radius * radius - 0.005 * 0.005));
    const Eigen::Vector3d a = X_SP.R.col(0);
    const SynthPhase& drive = Phase(r, "drive");
    const Stream& right = *r.trial.Find("right");
    const auto i0 = static_cast<std::size_t>(std::ceil(drive.t_start * 100 + 1e-9));
    const auto i1 = static_cast<std::size_t>(std::floor(drive.t_end * 100 - 1e-9));
    ASSERT_GT(i1, i0 + 100);
    double turned = 0;
    for (std::size_t i = i0; i <= i1; ++i) {
      EXPECT_NEAR((right.X[i].p - centre).norm(), radius, 1e-9) << target;
      // The tip stays in the needle's plane (normal a through the centre).
      EXPECT_NEAR((right.X[i].p - centre).dot(a), 0.0, 1e-9);
      const Eigen::AngleAxisd d(right.X[i].R * right.X[i0].R.transpose());
      if (d.angle() > 1e-6) {
        EXPECT_NEAR(std::abs(d.axis().dot(a)), 1.0, 1e-9);
      }
      turned = std::max(turned, d.angle());
    }
    // The drive turns the needle 100-120 deg: the tip enters 1 cm from the exit
    // and comes out of it (74 deg of arc under the surface).
    EXPECT_GT(turned, 95 * kDeg);
    EXPECT_LT(turned, 121 * kDeg);
  }
}

// Velocity power of the right hand above `hz`, as a fraction of the total.
double PowerAbove(const Stream& s, double rate, double hz) {
  const std::size_t n = s.t.size() - 1;
  double above = 0, total = 0;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = (s.X[i + 1].p[axis] - s.X[i].p[axis]) * rate;
    for (std::size_t k = 1; k <= n / 2; ++k) {
      std::complex<double> sum = 0;
      const std::complex<double> w = std::polar(1.0, -2.0 * kPi * k / n);
      std::complex<double> e = 1;
      for (std::size_t i = 0; i < n; ++i, e *= w) sum += v[i] * e;
      const double p = std::norm(sum);
      total += p;
      if (k * rate / n > hz) above += p;
    }
  }
  return above / total;
}

TEST(SynthTrialTest, IntentionalMotionStaysBelowTenHertz) {
  SynthOptions o = Clean(2, 4);
  o.drift = true;  // the drift is intentional-band too (0.1-1.5 Hz)
  o.duration = 0;
  o.rate = 50;  // keeps the naive DFT short
  const SynthResult clean = SynthesizeTrial(o);
  EXPECT_LT(PowerAbove(*clean.trial.Find("right"), o.rate, 10.0), 1e-4);
  // Tracker noise is broadband: with it, much more power sits above 10 Hz.
  o.position_noise = 0.2e-3;
  const SynthResult noisy = SynthesizeTrial(o);
  EXPECT_GT(PowerAbove(*noisy.trial.Find("right"), o.rate, 10.0), 0.05);
}

TEST(SynthTrialTest, HandSpeedsAreHumanOnes) {
  for (int target = 1; target <= 6; ++target) {
    const SynthResult r = SynthesizeTrial(Clean(target, 2));
    for (const Stream& s : r.trial.streams) {
      double peak = 0, peak_w = 0, sum = 0;
      for (std::size_t i = 1; i < s.t.size(); ++i) {
        const double dt = s.t[i] - s.t[i - 1];
        const double v = (s.X[i].p - s.X[i - 1].p).norm() / dt;
        peak = std::max(peak, v);
        peak_w = std::max(peak_w, RotationDistance(s.X[i - 1].R, s.X[i].R) / dt);
        sum += v * dt;
      }
      const double mean = sum / s.t.back();
      // Fine surgical hand motion: peaks of tens of cm/s, means of a few.
      EXPECT_LT(peak, 0.6) << s.name << " target " << target;
      EXPECT_GT(peak, 0.05);
      EXPECT_GT(mean, 0.005);
      EXPECT_LT(mean, 0.1);
      EXPECT_LT(peak_w, 12.0);  // rad/s; forearm rotation peaks near 10 rad/s
    }
  }
}

TEST(SynthTrialTest, IdleRemovalFindsTheRests) {
  SynthOptions o;
  o.seed = 4;
  o.target = 2;
  const SynthResult r = SynthesizeTrial(o);
  IdleOptions idle;
  idle.speed = 0.01;  // above the tracker-noise floor of ~3 mm/s
  for (const Stream& s : r.trial.streams) {
    std::vector<Segment> found;
    const std::vector<bool> mask = IdleMask(s, idle, &found);
    ASSERT_FALSE(found.empty());
    for (const SynthPhase& p : r.phases) {
      double covered = 0;
      for (std::size_t i = 0; i < s.t.size(); ++i) {
        if (s.t[i] >= p.t_start && s.t[i] < p.t_end && mask[i]) covered += 0.01;
      }
      const double length = p.t_end - p.t_start;
      if ((p.name == "idle" || p.name == "pause") && length > 1.5) {
        EXPECT_GT(covered, 0.7 * length) << s.name << " " << p.name << " at " << p.t_start;
      }
      // The needle drive is work, not rest (only its slow start may join the
      // pause before it).
      if (p.name == "drive" && s.name == "right") {
        EXPECT_LT(covered, 0.15 * length);
      }
    }
  }
}

// Replays targets 1..6 with two seeds in the training box (as-built limits).
struct Findings {
  int yaw_over_90 = 0, yaw_over_135 = 0, roll_over_270 = 0, near_singular_trials = 0;
  std::vector<double> rate_near, rate_far;  // |d t6/dt| + |d m6/dt| (rad/s)
};

Findings Replay12() {
  Findings f;
  const SlaveGeometry g = ReferenceGeometry();
  for (std::uint64_t seed : {1, 2}) {
    for (int target = 1; target <= 6; ++target) {
      SynthOptions o;
      o.seed = seed;
      o.target = target;
      const SynthResult r = SynthesizeTrial(o);
      const auto arms = ResolvePlacement(DefaultPlacement(), r.trial, g);
      const ResolvedArm& right = arms[static_cast<int>(Arm::kRight)];
      const ArmReplay a = ReplayStream(g, right, *r.trial.Find("right"), ReplayOptions{});
      const ArmStats& s = a.stats;
      EXPECT_EQ(s.solved, s.samples);  // the IK solves every sample (as in the thesis)
      f.yaw_over_90 += s.joints[static_cast<int>(Joint::kM5)].max > 90 * kDeg;
      f.yaw_over_135 += s.joints[static_cast<int>(Joint::kM5)].max > 135 * kDeg;
      f.roll_over_270 += s.joints[static_cast<int>(Joint::kM6)].range() > 270 * kDeg;
      f.near_singular_trials += !a.singular_segments.empty();
      for (std::size_t i = 1; i < a.t.size(); ++i) {
        const double dt = a.t[i] - a.t[i - 1];
        const double rate = (std::abs(a.q[i].m6 - a.q[i - 1].m6) +
                             std::abs(a.q[i].t[5] - a.q[i - 1].t[5])) / dt;
        if (a.q[i].m5 < 10 * kDeg) f.rate_near.push_back(rate);
        if (a.q[i].m5 > 30 * kDeg) f.rate_far.push_back(rate);
      }
    }
  }
  return f;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

TEST(SynthTrialTest, ThesisFindingsHoldInTheTrainingBox) {
  const Findings f = Replay12();
  // Yaw and roll ranges exceed the as-built limits (90 deg, 270 deg) on some
  // targets; some trials even exceed the next-generation yaw goal (135 deg).
  EXPECT_GE(f.yaw_over_90, 4);
  EXPECT_GE(f.yaw_over_135, 1);
  EXPECT_LT(f.yaw_over_135, 12);
  EXPECT_GE(f.roll_over_270, 2);
  EXPECT_LT(f.roll_over_270, 12);
  // Some trials come near the wrist singularity, not all.
  EXPECT_GE(f.near_singular_trials, 2);
  EXPECT_LT(f.near_singular_trials, 12);
  // Near zero yaw, roll and gross rotation move several times faster.
  ASSERT_GT(f.rate_near.size(), 100u);
  EXPECT_GT(Median(f.rate_near), 4.0 * Median(f.rate_far));
}

TEST(SynthTrialTest, BundledTrialIsWhatTheGeneratorWrites) {
  const std::string path = std::string(RTW_SOURCE_DIR) + "/data/trials/synth_target1_seed1.csv";
  const Trial bundled = ReadRtwinTrial(path);
  SynthOptions o;  // seed 1, target 1, 60 s, 100 Hz
  const SynthResult r = SynthesizeTrial(o);
  ASSERT_EQ(bundled.streams.size(), 2u);
  for (const Stream& s : r.trial.streams) {
    const Stream* b = bundled.Find(s.name);
    ASSERT_NE(b, nullptr);
    ASSERT_EQ(b->t.size(), s.t.size());
    for (std::size_t i = 0; i < s.t.size(); ++i) {
      ASSERT_NEAR(b->t[i], s.t[i], 1e-9);
      ASSERT_LT((b->X[i].p - s.X[i].p).norm(), 1e-8) << i;
      ASSERT_LT(RotationDistance(b->X[i].R, s.X[i].R), 1e-8) << i;
    }
  }
}

}  // namespace
}  // namespace rtw::replay
