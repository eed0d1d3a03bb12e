// The suturing pad: pressing the gripper into it gives a contact force that
// rises with depth, and the pad returns to rest after release.
#include <gtest/gtest.h>

#include "src/training_box.h"
#include "twin/arm_binding.h"
#include "twin/model.h"
#include "twin/simulation.h"

namespace rtw::twin {
namespace {

const std::string kMjcf = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/";

// Normal force between the arm's bodies and the flex (N).
double PadForce(const mjModel* m, const mjData* d, int first_body, int last_body) {
  double total = 0;
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    const int geom = c.geom[0] >= 0 ? c.geom[0] : c.geom[1];
    const bool flex = c.flex[0] >= 0 || c.flex[1] >= 0;
    if (!flex || geom < 0) continue;
    const int body = m->geom_bodyid[geom];
    if (body < first_body || body > last_body) continue;
    mjtNum f[6];
    mj_contactForce(m, d, i, f);
    total += f[0];
  }
  return total;
}

TEST(TissueTest, ForceRisesWithDepthAndThePadRecovers) {
  ModelPtr m = LoadModel(kMjcf + "scene_training_box.xml");
  DataPtr d = MakeData(m.get());
  mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
  const ArmBinding left = BindArm(m.get(), "left_");
  const ArmBinding right = BindArm(m.get(), "right_");
  const SlaveGeometry g = GeometryFromModel(m.get(), left);
    const int jaw_l = RequireId(m.get(), mjOBJ_BODY, "left_jaw_left");
  const int jaw_r = RequireId(m.get(), mjOBJ_BODY, "left_jaw_right");
  const int lo = std::min(jaw_l, jaw_r), hi = std::max(jaw_l, jaw_r);

  // The left grasper, closed, pointing along the port axis, pressing at a
  // point of the pad clear of the right grasper and the needle (which rest on
  // the target at home).
  const auto joints_at = [&](double z_S, Arm arm = Arm::kLeft) {
    const Pose<double> X_ST = Pose<double>::Make(
        PortFrameInTarget(arm).R,
        arm == Arm::kLeft ? Eigen::Vector3d(-0.02, -0.02, z_S) : Eigen::Vector3d(0, 0, z_S));
    const Pose<double> X_FE = PortFrameInTarget(arm).inverse() * X_ST *
                              Pose<double>::Translation(Eigen::Vector3d(0, 0, g.wrist_to_tip));
    IkOptions options;
    options.check_limits = false;
    const IkSolution<double> ik = SolveIk(g, X_FE, options);
    EXPECT_EQ(ik.status, Status::kOk);
    ActuatedJoints j;
    j.l = ik.q.l;
    j.t6 = ik.q.t[5];
    j.m5 = ik.q.m5;
    j.m6 = ik.q.m6;
    return j;
  };
  // Hold above the pad while it settles, press to 0.5, 1.5, 2.5, 3.5 mm below the
  // surface, then lift off and hold.
  ArmTrajectory press;
  const double depths[] = {0.010, -0.0005, -0.0015, -0.0025, -0.0035, 0.020};
  const double hold = 1.0;
  double t = 0;
  for (double z : depths) {
    press.samples.push_back({t, joints_at(z)});
    press.samples.push_back({t + hold - 0.2, joints_at(z)});
    t += hold;
  }
  // The right grasper (on the target at home) lifts off the pad first.
  ArmTrajectory lift;
  lift.samples.push_back({0.0, joints_at(0.0, Arm::kRight)});
  lift.samples.push_back({0.3, joints_at(0.03, Arm::kRight)});
  SimulationOptions options;
  options.duration = t + 1.5;
  std::vector<double> forces(6, 0.0);
  std::vector<int> counts(6, 0);
  std::vector<double> reference;
  Simulate(m.get(), d.get(), {left, right}, {g, GeometryFromModel(m.get(), right)},
           {press, lift}, options, [&](const ArmStepRecord& r) {
             if (r.arm != 0) return;
             const int phase = std::min(5, static_cast<int>(r.t / hold));
             // Mean force over 0.2 s at the end of each hold (the target moves
             // to the next depth in its last 0.2 s).
             const double in_phase = r.t - phase * hold;
             if (in_phase > hold - 0.4 && in_phase <= hold - 0.2) {
               forces[phase] += PadForce(m.get(), d.get(), lo, hi);
               ++counts[phase];
             }
             if (reference.empty() && r.t >= hold - 0.25) {
               reference.assign(d->flexvert_xpos, d->flexvert_xpos + 3 * m->nflexvert);
             }
           });
  for (int k = 0; k < 6; ++k) forces[k] /= std::max(1, counts[k]);
  EXPECT_NEAR(forces[0], 0.0, 1e-9) << "above the pad";
  for (int k = 2; k < 5; ++k) {
    EXPECT_GT(forces[k], forces[k - 1]) << "depth " << -depths[k] * 1e3 << " mm";
  }
  EXPECT_GT(forces[1], 0.1);
  EXPECT_NEAR(forces[5], 0.0, 1e-9) << "released";
  // Back at rest: every vertex near where it was before the press.
  ASSERT_FALSE(reference.empty());
  double worst = 0;
  for (int i = 0; i < 3 * m->nflexvert; ++i) {
    worst = std::max(worst, std::abs(d->flexvert_xpos[i] - reference[i]));
  }
  EXPECT_LT(worst, 2e-4);
  std::printf("pad force (N) at 0.5, 1.5, 2.5, 3.5 mm: %.3f %.3f %.3f %.3f; recovery %.2g m\n",
              forces[1], forces[2], forces[3], forces[4], worst);
}

}  // namespace
}  // namespace rtw::twin
