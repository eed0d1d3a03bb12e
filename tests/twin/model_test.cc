#include "rtwin/twin/model.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "rtwin/src/kinematics.h"
#include "rtwin/twin/arm_binding.h"
#include "tests/mujoco_warnings.h"
#include "tests/test_support.h"

namespace rtw::twin {
namespace {

using testing::kMjcf;

// The loadable models (Menagerie's convention): the robot files rtw_*.xml and
// the scenes scene*.xml. The other .xml files are shared parts the scenes
// <include> (training_box*.xml, palpation_*.xml), not models of their own.
bool IsModelFile(const std::filesystem::path& p) {
  const std::string name = p.filename().string();
  return p.extension() == ".xml" && (name.rfind("rtw_", 0) == 0 || name.rfind("scene", 0) == 0);
}

std::vector<std::string> AllModels() {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(kMjcf)) {
    if (IsModelFile(e.path())) out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Every shared part is included by a scene or by another part (no orphans;
// the scenes are thin, mjcf/rtw/README.md). That they load is
// EveryModelSteps...'s job.
TEST(ModelTest, EverySharedPartIsIncluded) {
  std::vector<std::string> files, parts;
  for (const auto& e : std::filesystem::directory_iterator(kMjcf)) {
    if (e.path().extension() != ".xml") continue;
    files.push_back(e.path().string());
    if (!IsModelFile(e.path())) parts.push_back(e.path().filename().string());
  }
  // world.xml, training_box{,_walls,_arms}.xml, palpation_{block,gel}.xml
  ASSERT_GE(parts.size(), 6u);
  for (const std::string& part : parts) {
    int includers = 0;
    for (const std::string& file : files) {
      includers += ReadText(file).find("<include file=\"" + part + "\"/>") != std::string::npos;
    }
    EXPECT_GT(includers, 0) << part << " is not included by any scene";
  }
}

// scene.xml, the CLI's default scene, is the training box at target 1.
TEST(ModelTest, DefaultSceneIsTheTrainingBoxAtTarget1) {
  const ModelPtr a = LoadModel(kMjcf + "scene.xml");
  const ModelPtr b = LoadModel(kMjcf + "scene_training_box.xml");
  const mjModel* m = a.get();
  const mjModel* n = b.get();
  ASSERT_EQ(m->nbody, n->nbody);
  ASSERT_EQ(m->ngeom, n->ngeom);
  ASSERT_EQ(m->njnt, n->njnt);
  ASSERT_EQ(m->nv, n->nv);
  ASSERT_EQ(m->nflexvert, n->nflexvert);
  ASSERT_EQ(m->nkey, n->nkey);
  const auto same = [](const mjtNum* x, const mjtNum* y, int size) {
    return std::equal(x, x + size, y);
  };
  EXPECT_TRUE(same(m->body_pos, n->body_pos, 3 * m->nbody));
  EXPECT_TRUE(same(m->body_quat, n->body_quat, 4 * m->nbody));
  EXPECT_TRUE(same(m->geom_size, n->geom_size, 3 * m->ngeom));
  EXPECT_TRUE(same(m->geom_pos, n->geom_pos, 3 * m->ngeom));
  EXPECT_TRUE(same(m->jnt_range, n->jnt_range, 2 * m->njnt));
  EXPECT_TRUE(same(m->site_pos, n->site_pos, 3 * m->nsite));
  EXPECT_TRUE(same(m->flex_vert, n->flex_vert, 3 * m->nflexvert));
  EXPECT_TRUE(same(m->key_qpos, n->key_qpos, m->nkey * m->nq));
  EXPECT_EQ(m->opt.timestep, n->opt.timestep);
  EXPECT_EQ(m->opt.integrator, n->opt.integrator);
  EXPECT_EQ(mj_name2id(m, mjOBJ_SITE, "target"), mj_name2id(n, mjOBJ_SITE, "target"));
}

// Model CI (as MuJoCo Menagerie's model_test): every model compiles without a
// warning and steps 2 s under random controls within ctrlrange with none.
// Every target's pad has all its free nodes: the 3 x 3 x 1 quadratic cell
// patch (7 x 7 x 3 nodes) pinned at its bottom and sides leaves 5 x 5 x 2 = 50
// node bodies with 3 dofs each, however the target is turned (MuJoCo pinned 10
// more of a flexcomp turned about its normal, so targets 5 and 6 had a partly
// rigid pad).
TEST(ModelTest, EveryTargetsPadHasAllItsFreeNodes) {
  for (int target = 1; target <= 6; ++target) {
    const std::string file =
        target == 1 ? "scene_training_box.xml" : "scene_training_box_target" + std::to_string(target) + ".xml";
    const ModelPtr m = LoadModel(kMjcf + file);
    int nodes = 0, dofs = 0;
    for (int b = 0; b < m->nbody; ++b) {
      const char* name = mj_id2name(m.get(), mjOBJ_BODY, b);
      if (name == nullptr || std::string(name).rfind("pad_", 0) != 0 || std::string(name) == "pad_surround" ||
          std::string(name) == "pad_frame") {
        continue;
      }
      ++nodes;
      dofs += m->body_dofnum[b];
    }
    EXPECT_EQ(nodes, 50) << file;
    EXPECT_EQ(dofs, 3 * 50) << file;
  }
}

TEST(ModelTest, EveryModelStepsUnderRandomControlsWithoutWarnings) {
  const auto models = AllModels();
  ASSERT_GE(models.size(), 8u);  // arm, 6 targets, bimanual
  for (const std::string& path : models) {
    std::vector<std::string> compile_warnings;
    ModelPtr m = LoadModel(path, &compile_warnings);
    EXPECT_TRUE(compile_warnings.empty()) << path << " warned while compiling: " << compile_warnings.front();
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
    for (int i = 0; i < mjNWARNING; ++i) EXPECT_EQ(d->warning[i].number, 0) << path << ", warning " << i;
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

// Layout: the arms stand on opposite sides of the box,
// mirrored: the right base is the left one turned 180 deg about the vertical
// through the target, and each is outside the box on its own side.
TEST(LayoutTest, ArmsStandMirroredOnOppositeSidesOfTheBox) {
  for (const char* scene : {"scene_bimanual.xml", "scene_training_box.xml"}) {
    ModelPtr m = LoadModel(kMjcf + scene);
    const Pose<double> X_WL = BaseInWorld(m.get(), BindArm(m.get(), "left_"));
    const Pose<double> X_WR = BaseInWorld(m.get(), BindArm(m.get(), "right_"));
    EXPECT_LT(X_WL.p.x(), -0.1525) << scene << ": left base not left of the box";
    EXPECT_GT(X_WR.p.x(), 0.1525) << scene << ": right base not right of the box";
    const Pose<double> Rz = Pose<double>::Make(
        Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
        Eigen::Vector3d::Zero());
    const Pose<double> mirrored = Rz * X_WL;
    EXPECT_LT((mirrored.p - X_WR.p).norm(), 1e-9) << scene;
    EXPECT_LT(RotationDistance(mirrored.R, X_WR.R), 1e-9) << scene;
  }
}

// Contacts between a geom of the left arm and one of the right arm.
std::vector<std::pair<std::string, std::string>> ArmArmContacts(const mjModel* m,
                                                                const mjData* d) {
  std::vector<std::pair<std::string, std::string>> out;
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    if (c.geom[0] < 0 || c.geom[1] < 0 || c.dist > 0) continue;
    std::string a = mj_id2name(m, mjOBJ_BODY, m->geom_bodyid[c.geom[0]]);
    std::string b = mj_id2name(m, mjOBJ_BODY, m->geom_bodyid[c.geom[1]]);
    if (a.rfind("right_", 0) == 0) std::swap(a, b);
    if (a.rfind("left_", 0) == 0 && b.rfind("right_", 0) == 0) out.emplace_back(a, b);
  }
  return out;
}

// Both arms' configurations for tool tips at p_left and p_right (world), each
// shaft through its port; false when either is out of reach.
bool AimTips(const mjModel* m, mjData* d, const Eigen::Vector3d& p_left,
             const Eigen::Vector3d& p_right) {
  DataPtr scratch = MakeData(m);
  std::vector<double> q(m->qpos0, m->qpos0 + m->nq);
  for (const char* prefix : {"left_", "right_"}) {
    const ArmBinding arm = BindArm(m, prefix);
    const SlaveGeometry g = GeometryFromModel(m, arm);
    const Pose<double> X_WF = BaseInWorld(m, arm) * g.X_BF;
    const Eigen::Vector3d tip = prefix[0] == 'l' ? p_left : p_right;
    const Eigen::Vector3d z = (X_WF.p - tip).normalized();  // shaft, out of the body
    const Eigen::Vector3d x = (X_WF.R.col(0) - X_WF.R.col(0).dot(z) * z).normalized();
    Eigen::Matrix3d R;
    R << x, z.cross(x), z;
    const Pose<double> X_WE = Pose<double>::Make(R, tip + g.wrist_to_tip * z);
    const IkSolution<double> ik = SolveIk(g, X_WF.inverse() * X_WE);
    if (ik.status != Status::kOk) return false;
    const ActuatedJoints j = ActuatedFromIk(ik.q);
    if (FullQpos(m, scratch.get(), arm, g, j, q.data()) != Status::kOk) return false;
  }
  mju_copy(d->qpos, q.data(), m->nq);
  mj_forward(m, d);
  return true;
}

// Arm-arm collisions are detected: tools brought to one point inside the box
// touch each other, and stages driven towards each other (each tool swung
// out, its holder and motor pack over the middle of the box) touch with their
// outer parts. Apart, nothing of one arm touches the other.
TEST(LayoutTest, ArmsDrivenIntoEachOtherCollide) {
  ModelPtr m = LoadModel(kMjcf + "scene_bimanual.xml");
  DataPtr d = MakeData(m.get());
  ASSERT_TRUE(AimTips(m.get(), d.get(), {-0.03, 0, 0.03}, {0.03, 0, 0.03}));
  EXPECT_TRUE(ArmArmContacts(m.get(), d.get()).empty()) << "tips 6 cm apart";
  ASSERT_TRUE(AimTips(m.get(), d.get(), {0, 0, 0.03}, {0, 0, 0.03}));
  EXPECT_FALSE(ArmArmContacts(m.get(), d.get()).empty()) << "tips at one point";
  // Stages: swing both tools out until their outer ends meet over the box.
  bool stages = false;
  std::string which;
  for (double x = 0.10; x <= 0.20 && !stages; x += 0.005) {
    if (!AimTips(m.get(), d.get(), {-x, 0, 0.03}, {x, 0, 0.03})) continue;
    for (const auto& [a, b] : ArmArmContacts(m.get(), d.get())) {
      const bool tip_part = a.find("jaw") != std::string::npos ||
                            a.find("wrist") != std::string::npos ||
                            b.find("jaw") != std::string::npos ||
                            b.find("wrist") != std::string::npos;
      if (!tip_part) {
        stages = true;
        which = a + " / " + b;
      }
    }
  }
  EXPECT_TRUE(stages) << "no contact between the arms' outer parts";
  RecordProperty("stage_contact", which);
}

// The 30 deg laparoscope is a body through its own port in the box top, and
// the `laparoscope` camera sits at its tip inside the box, 30 deg off the
// shaft, with the target at the centre of its view.
TEST(LayoutTest, LaparoscopeEntersThroughItsPortWithTheCameraInside) {
  for (const std::string& path : AllModels()) {
    // The training-box scenes; the palpation rig (scene_palpation*) is a gel
    // well on a bench, viewed by a fixed camera.
    if (path.find("scene_") == std::string::npos) continue;
    if (path.find("scene_palpation") != std::string::npos) continue;
    ModelPtr m = LoadModel(path);
    DataPtr d = MakeData(m.get());
    mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
    mj_forward(m.get(), d.get());
    const int cam = RequireId(m.get(), mjOBJ_CAMERA, "laparoscope");
    const int body = RequireId(m.get(), mjOBJ_BODY, "laparoscope");
    EXPECT_EQ(m->cam_bodyid[cam], body) << path;
    const Eigen::Vector3d c(d->cam_xpos + 3 * cam);
    // Inside the box: walls at x +-0.15, y +-0.12 (inner faces 2.5 mm in),
    // floor top at -0.012, top cover at the ports' height.
    const double top = 0.2 * std::cos(kPi / 6);
    EXPECT_LT(std::abs(c.x()), 0.1475) << path;
    EXPECT_LT(std::abs(c.y()), 0.1175) << path;
    EXPECT_GT(c.z(), -0.012) << path;
    EXPECT_LT(c.z(), top - 0.01) << path;
    // The shaft passes through the port in the box top.
    const int port = RequireId(m.get(), mjOBJ_SITE, "laparoscope_port");
    const Eigen::Vector3d p(d->site_xpos + 3 * port);
    EXPECT_NEAR(p.z(), top, 1e-9) << path;
    EXPECT_LT(std::abs(p.x()), 0.15) << path;
    EXPECT_LT(std::abs(p.y()), 0.12) << path;
    const int shaft = RequireId(m.get(), mjOBJ_GEOM, "laparoscope_shaft");
    EXPECT_EQ(m->geom_bodyid[shaft], body) << path;
    const Eigen::Vector3d axis(d->geom_xmat[9 * shaft + 2], d->geom_xmat[9 * shaft + 5],
                               d->geom_xmat[9 * shaft + 8]);
    const Eigen::Vector3d centre(d->geom_xpos + 3 * shaft);
    const double half = m->geom_size[3 * shaft + 1];
    const auto off_axis = [&](const Eigen::Vector3d& x) {
      const Eigen::Vector3d r = x - centre;
      return (r - r.dot(axis) * axis).norm();
    };
    EXPECT_LT(off_axis(p), 1e-9) << path << ": the shaft misses its port";
    EXPECT_LT(off_axis(c), 1e-9) << path << ": the camera is not on the shaft";
    const double s_port = (p - centre).dot(axis), s_cam = (c - centre).dot(axis);
    EXPECT_LT(std::abs(s_port), half) << path << ": the port is not along the shaft";
    EXPECT_NEAR(std::abs(s_cam), half, 1e-9) << path << ": the camera is not at the tip";
    EXPECT_GT(std::abs(s_cam - s_port), 0.02) << path;
    // 30 deg optics, aimed at the target (origin).
    const Eigen::Vector3d view(-d->cam_xmat[9 * cam + 2], -d->cam_xmat[9 * cam + 5],
                               -d->cam_xmat[9 * cam + 8]);
    const Eigen::Vector3d inwards = (c - p).normalized();
    EXPECT_NEAR(std::acos(view.dot(inwards)) * 180 / kPi, 30.0, 1e-6) << path;
    EXPECT_LT(std::acos(std::min(1.0, view.dot(-c.normalized()))), 1e-6) << path;
  }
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
  RTW_EXPECT_THROWS_MESSAGE(LoadModel("/nonexistent/scene.xml"), std::invalid_argument,
                            "^/nonexistent/scene\\.xml: cannot load MuJoCo model");
  RTW_EXPECT_THROWS_MESSAGE(
      LoadModelFromString("<mujoco><worldbody><geom type='sphere'/></worldbody>", "inline"),
      std::invalid_argument, "^inline: cannot load MuJoCo model");
}

TEST(ModelTest, InstabilityStopsTheRunWithWhatAndWhen) {
  const testing::ExpectMujocoWarnings expected;  // the test raises one
  ModelPtr m = LoadModelFromString(R"(<mujoco><option timestep="0.001"/>
      <worldbody><body><joint type="slide"/>
      <geom type="sphere" size="0.1"/></body></worldbody></mujoco>)");
  DataPtr d = MakeData(m.get());
  mj_step(m.get(), d.get());
  d->qvel[0] = std::nan("");
  // MuJoCo resets the data (time 0) after a bad qvel: the time named is the
  // step's, 2 ms (SimulationError's what() is its fault's time and cause).
  RTW_EXPECT_THROWS_MESSAGE(StepChecked(m.get(), d.get()), SimulationError,
                            "^at t = 0\\.0020 s: MuJoCo warning: bad qvel");
}

// A compiler warning belongs to its compile: returned to a caller that asks
// for it, an error naming the model for one that does not, and never left
// for the next test (the fixture would fail this one).
TEST(ModelTest, CompilerWarningsBelongToTheirCompile) {
  constexpr char kXml[] = R"(<mujoco>
  <worldbody>
    <flexcomp name="sheet" type="grid" count="3 3 1" spacing="0.05 0.05 0.05" dim="2" radius="0.005"/>
  </worldbody>
</mujoco>)";
  std::vector<std::string> warnings;
  ModelPtr m = LoadModelFromString(kXml, "sheet.xml", &warnings);
  ASSERT_NE(m, nullptr);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("flex 'sheet'"), std::string::npos) << warnings[0];
  RTW_EXPECT_THROWS_MESSAGE(LoadModelFromString(kXml, "sheet.xml"), std::invalid_argument,
                            "^sheet\\.xml: MuJoCo compiler warning: flex 'sheet'");
}

}  // namespace
}  // namespace rtw::twin
