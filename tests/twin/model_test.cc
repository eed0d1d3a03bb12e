#include "twin/model.h"

#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "twin/arm_binding.h"

namespace rtw::twin {
namespace {

const std::string kMjcf = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/";

std::vector<std::string> AllModels() {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(kMjcf)) {
    if (e.path().extension() == ".xml") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Model CI (as MuJoCo Menagerie's model_test): every model compiles without a
// warning and steps 2 s under random controls within ctrlrange with none.
TEST(ModelTest, EveryModelStepsUnderRandomControlsWithoutWarnings) {
  const auto models = AllModels();
  ASSERT_GE(models.size(), 8u);  // arm, 6 targets, bimanual
  for (const std::string& path : models) {
    TakeWarningMessages();
    ModelPtr m = LoadModel(path);
    EXPECT_TRUE(TakeWarningMessages().empty()) << path << " warned while compiling";
    DataPtr d = MakeData(m.get());
    const int key = mj_name2id(m.get(), mjOBJ_KEY, "home");
    ASSERT_GE(key, 0) << path << " has no home keyframe";
    mj_resetDataKeyframe(m.get(), d.get(), key);
    std::mt19937_64 rng(53);
    const int steps = static_cast<int>(2.0 / m->opt.timestep);
    for (int k = 0; k < steps; ++k) {
      if (k % 20 == 0) {  // a new random command every 20 ms
        for (int i = 0; i < m->nu; ++i) {
          std::uniform_real_distribution<double> u(m->actuator_ctrlrange[2 * i],
                                                   m->actuator_ctrlrange[2 * i + 1]);
          d->ctrl[i] = u(rng);
        }
      }
      ASSERT_NO_THROW(StepChecked(m.get(), d.get())) << path << " at step " << k;
    }
    EXPECT_TRUE(TakeWarningMessages().empty()) << path;
  }
}

TEST(ModelTest, HomeKeyframesSatisfyEveryConstraint) {
  for (const std::string& path : AllModels()) {
    ModelPtr m = LoadModel(path);
    DataPtr d = MakeData(m.get());
    mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
    EXPECT_LT(MaxEqualityResidual(m.get(), d.get()), 1e-12) << path;
  }
}

// At home nothing touches: every contact MuJoCo finds is farther apart than
// its force margin (found ahead of touching, carrying no force), in every model.
TEST(ModelTest, AtHomeNothingTouches) {
  for (const std::string& path : AllModels()) {
    ModelPtr m = LoadModel(path);
    DataPtr d = MakeData(m.get());
    mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
    mj_forward(m.get(), d.get());
    for (int i = 0; i < d->ncon; ++i) {
      const mjContact& c = d->contact[i];
      EXPECT_GT(c.dist, c.includemargin)
          << path << ": geoms " << c.geom[0] << " and " << c.geom[1] << " (flex " << c.flex[0]
          << ", " << c.flex[1] << ") at " << c.dist << " m";
    }
  }
}

TEST(ModelTest, NamingContract) {
  ModelPtr m = LoadModel(kMjcf + "scene_training_box.xml");
  for (const char* arm : {"left_", "right_"}) {
    for (const char* j : {"leg1", "leg2", "leg3"}) {
      const int id = RequireId(m.get(), mjOBJ_JOINT, std::string(arm) + j);
      EXPECT_EQ(m->jnt_type[id], mjJNT_SLIDE);
      // qpos is the leg length: ref = the U-joint distance at zero configuration.
      EXPECT_NEAR(m->qpos0[m->jnt_qposadr[id]], 0.400, 2e-4);
    }
    for (const char* j : {"gross_rotation", "wrist_yaw", "wrist_roll"}) {
      EXPECT_EQ(m->jnt_type[RequireId(m.get(), mjOBJ_JOINT, std::string(arm) + j)], mjJNT_HINGE);
    }
    for (const char* s : {"fulcrum", "wrist_center", "tool_tip"}) {
      RequireId(m.get(), mjOBJ_SITE, std::string(arm) + s);
    }
  }
  RequireId(m.get(), mjOBJ_CAMERA, "laparoscope");
  RequireId(m.get(), mjOBJ_CAMERA, "overview");
  EXPECT_EQ(m->nflex, 1);
  EXPECT_GE(m->nflexvert, 500);
}

TEST(ModelTest, MeetsTheTable21ActuatorGoals) {
  ModelPtr m = LoadModel(kMjcf + "rtw_arm.xml");
  const ArmBinding arm = BindArm(m.get(), "");
  // Joint torques/forces the wrist motors can deliver alone, through the
  // coupling: tau_motor = C^T tau_joint.
  Eigen::Vector3d limit;
  for (int k = 0; k < 3; ++k) limit[k] = m->actuator_ctrlrange[2 * arm.act_motor[k] + 1];
  const auto feasible = [&](const Eigen::Vector3d& tau_joint) {
    const Eigen::Vector3d tau_motor = arm.coupling.transpose() * tau_joint;
    return (tau_motor.cwiseAbs().array() <= limit.array()).all();
  };
  EXPECT_TRUE(feasible({0.300, 0.0, 0.0}));   // yaw 300 N mm
  EXPECT_TRUE(feasible({0.0, 0.100, 0.0}));   // roll 100 N mm
  EXPECT_TRUE(feasible({0.0, 0.0, 40.0}));    // grip 40 N
  EXPECT_TRUE(feasible({0.300, 0.100, 40.0}));  // all at once
  const int jaw = RequireId(m.get(), mjOBJ_JOINT, "jaw_left");
  EXPECT_GE(2 * m->jnt_range[2 * jaw + 1], 0.008);  // opening >= 8 mm
}

TEST(ModelTest, LoadErrorsNameTheFile) {
  try {
    LoadModel("/nonexistent/scene.xml");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/scene.xml: cannot load MuJoCo model"),
              std::string::npos);
  }
  try {
    LoadModelFromString("<mujoco><worldbody><geom type='sphere'/></worldbody>", "inline");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("inline: cannot load MuJoCo model"), std::string::npos);
  }
}

TEST(ModelTest, InstabilityStopsTheRunWithWhatAndWhen) {
  ModelPtr m = LoadModelFromString(R"(<mujoco><option timestep="0.001"/>
      <worldbody><body><joint type="slide"/>
      <geom type="sphere" size="0.1"/></body></worldbody></mujoco>)");
  DataPtr d = MakeData(m.get());
  mj_step(m.get(), d.get());
  d->qvel[0] = std::nan("");
  try {
    StepChecked(m.get(), d.get());
    FAIL();
  } catch (const SimulationError& e) {
    // MuJoCo resets the data (time 0) after a bad qvel: the time named is the
    // step's, 2 ms.
    EXPECT_EQ(std::string(e.what()).rfind("at t = 0.0020 s: MuJoCo warning: bad qvel", 0), 0u)
        << e.what();
    EXPECT_NEAR(e.fault().time_s, 0.002, 1e-12);
    EXPECT_NE(e.fault().cause.find("bad qvel"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace rtw::twin
