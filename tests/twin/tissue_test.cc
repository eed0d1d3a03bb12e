// The suturing pad: pressing the gripper into it gives a contact force that
// rises with depth, and the pad returns to rest after release.
#include <gtest/gtest.h>

#include "rtwin/src/training_box.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/simulation.h"
#include "tests/test_support.h"

namespace rtw::twin {
namespace {

using testing::kMjcf;

// Force of the flex on the arm's bodies [first_body, last_body], world frame
// (N); *count receives the number of contacts.
Eigen::Vector3d PadForceVector(const mjModel* m, const mjData* d, int first_body, int last_body,
                               int* count) {
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  *count = 0;
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    const int geom = c.geom[0] >= 0 ? c.geom[0] : c.geom[1];
    const bool flex = c.flex[0] >= 0 || c.flex[1] >= 0;
    if (!flex || geom < 0) continue;
    const int body = m->geom_bodyid[geom];
    if (body < first_body || body > last_body) continue;
    mjtNum f[6];
    mj_contactForce(m, d, i, f);
    Eigen::Vector3d f_W = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      f_W += f[k] * Eigen::Vector3d(c.frame[3 * k], c.frame[3 * k + 1], c.frame[3 * k + 2]);
    }
    // Along +normal on geom[1].
    total += c.geom[1] == geom ? f_W : Eigen::Vector3d(-f_W);
    ++*count;
  }
  return total;
}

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
  // point of the pad's flex patch clear of the right grasper.
  const auto joints_at = [&](double z_S, Arm arm = Arm::kLeft) {
    const Pose<double> X_ST = Pose<double>::Make(
        PortFrameInTarget(arm).R,
        arm == Arm::kLeft ? Eigen::Vector3d(-0.005, -0.005, z_S) : Eigen::Vector3d(0, 0, z_S));
    const Pose<double> X_FE = PortFrameInTarget(arm).inverse() * X_ST *
                              Pose<double>::Translation(Eigen::Vector3d(0, 0, g.wrist_to_tip));
    IkOptions options;
    options.check_limits = false;
    const IkSolution<double> ik = SolveIk(g, X_FE, options);
    EXPECT_EQ(ik.status, Status::kOk);
    return ActuatedFromIk(ik.q);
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
  // The right grasper (above the target at home) moves further up.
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

// The closed left grasper pressed 3 mm into the patch and dragged 12 mm across
// it at 20 mm/s: it keeps contact at every step, and the pad's force on it
// points out of the tissue (it is not pulled in).
TEST(TissueTest, GrasperDraggedAtDepthKeepsContactAndIsPushedOut) {
  ModelPtr m = LoadModel(kMjcf + "scene_training_box.xml");
  DataPtr d = MakeData(m.get());
  mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
  const ArmBinding left = BindArm(m.get(), "left_");
  const ArmBinding right = BindArm(m.get(), "right_");
  const SlaveGeometry g = GeometryFromModel(m.get(), left);
  const int jaw_l = RequireId(m.get(), mjOBJ_BODY, "left_jaw_left");
  const int jaw_r = RequireId(m.get(), mjOBJ_BODY, "left_jaw_right");
  const int lo = std::min(jaw_l, jaw_r), hi = std::max(jaw_l, jaw_r);
  const auto joints_at = [&](double x_S, double z_S) {
    const Pose<double> X_ST = Pose<double>::Make(PortFrameInTarget(Arm::kLeft).R,
                                                 Eigen::Vector3d(x_S, 0, z_S));
    const Pose<double> X_FE = PortFrameInTarget(Arm::kLeft).inverse() * X_ST *
                              Pose<double>::Translation(Eigen::Vector3d(0, 0, g.wrist_to_tip));
    IkOptions options;
    options.check_limits = false;
    const IkSolution<double> ik = SolveIk(g, X_FE, options);
    EXPECT_EQ(ik.status, Status::kOk);
    return ActuatedFromIk(ik.q);
  };
  const double depth = 0.003, x0 = -0.006, x1 = 0.006, speed = 0.02;
  const double t_drag = 1.5, t_end = t_drag + (x1 - x0) / speed;
  ArmTrajectory drag;
  drag.samples.push_back({0.0, joints_at(x0, 0.01)});
  drag.samples.push_back({0.5, joints_at(x0, 0.01)});
  drag.samples.push_back({1.0, joints_at(x0, -depth)});
  drag.samples.push_back({t_drag, joints_at(x0, -depth)});
  drag.samples.push_back({t_end, joints_at(x1, -depth)});
  SimulationOptions options;
  options.duration = t_end;
  const Eigen::Matrix3d R_WS = Eigen::Matrix3d::Identity();  // target 1: S = W
  int lost = 0, samples = 0;
  double least_normal = 1e9, at_start = 0;
  Simulate(m.get(), d.get(), {left, right}, {g, GeometryFromModel(m.get(), right)}, {drag, {}},
           options, [&](const ArmStepRecord& r) {
             if (r.arm != 0) return;
             int count = 0;
             const Eigen::Vector3d f_S = R_WS.transpose() * PadForceVector(m.get(), d.get(), lo, hi, &count);
             if (r.t > t_drag - 0.1 && r.t <= t_drag) at_start = f_S.z();
             if (r.t <= t_drag + 0.01) return;
             ++samples;
             if (count == 0) ++lost;
             least_normal = std::min(least_normal, f_S.z());
           });
  std::printf("grasper drag at 3 mm: normal force %.3f N before, least %.3f N during; %d of %d "
              "steps without contact\n", at_start, least_normal, lost, samples);
  EXPECT_GT(samples, 500);
  EXPECT_EQ(lost, 0);
  EXPECT_GT(at_start, 0.2);
  EXPECT_GT(least_normal, 0.2 * at_start);
}

}  // namespace
}  // namespace rtw::twin
