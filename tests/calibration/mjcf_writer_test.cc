// The calibrated MJCF: written through mjSpec, it loads, reads back the
// calibrated geometry, agrees with the analytic FK, simulates without
// warnings, and reproduces the recording it was calibrated from.
#include "rtwin/calibration/mjcf_writer.h"

#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "rtwin/calibration/kinematic_calibration.h"
#include "rtwin/twin/simulation.h"
#include "tests/calibration/calibration_test_util.h"
#include "tests/test_support.h"

namespace rtw::calibration {
namespace {

using testing::kArmXml;
using testing::LoadTwin;
using testing::SynthFor;

TEST(MjcfWriterTest, NominalRoundTripIsExact) {
  const testing::Twin twin = LoadTwin();
  MjcfCalibration c;
  c.geometry = twin.geometry;
  c.coupling = twin.coupling.topRows<2>();
  const twin::ModelPtr m = twin::LoadModelFromString(CalibratedMjcf(kArmXml, "", c));
  const MjcfCheck check = CheckCalibratedModel(m.get(), "", twin.geometry);
  EXPECT_TRUE(check.ok);
  EXPECT_LT(check.geometry_error, 1e-12);
  EXPECT_LT(check.wrist_error, 1e-9);
  EXPECT_LT(check.equality_residual, 1e-9);
  EXPECT_GE(check.samples, 40);
}

TEST(MjcfWriterTest, PerturbedGeometryCouplingAndOffsetsAreWrittenBack) {
  const testing::Twin twin = LoadTwin();
  const SynthResult synth = SynthesizeRecording(SynthFor(twin, 3, 20));
  MjcfCalibration c;
  c.geometry = synth.truth.geometry;
  c.coupling = synth.truth.coupling;
  c.joint_offsets = std::array<double, 7>{1e-3, -2e-3, 3e-3, 0.01, 0.02, 0, 0};
  c.joints.push_back({"leg1", 41.0, 0.5, 9.5});
  c.actuator_gear.push_back({"leg2", 1.05});
  c.cable_timeconst = 0.005;
  const std::string path = rtw::testing::TempPath("calibrated_arm.xml");
  WriteCalibratedMjcf(kArmXml, "", c, path);
  const MjcfCheck check = CheckCalibratedMjcf(path, "", synth.truth.geometry, 80, 7);
  std::printf("geometry %.3g m, wrist %.3g m, equality residual %.3g\n", check.geometry_error,
              check.wrist_error, check.equality_residual);
  EXPECT_TRUE(check.ok);
  EXPECT_LT(check.wrist_error, 1e-6);
  // The fulcrum's sleeve is placed by FullQpos along the tool z axis, not the
  // (slightly tilted) shaft: a residual of order tilt^2 * insertion.
  EXPECT_LT(check.equality_residual, 2e-4);

  const twin::ModelPtr m = twin::LoadModel(path);
  const twin::ArmBinding arm = twin::BindArm(m.get(), "");
  for (int r = 0; r < 2; ++r) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(arm.coupling(r, k), synth.truth.coupling(r, k), 1e-12);
    }
  }
  EXPECT_NEAR(arm.coupling(2, 2), twin.coupling(2, 2), 1e-15) << "the grip row stays";
  const int offsets = twin::RequireId(m.get(), mjOBJ_NUMERIC, "joint_offset");
  EXPECT_EQ(m->numeric_size[offsets], 7);
  EXPECT_DOUBLE_EQ(m->numeric_data[m->numeric_adr[offsets] + 3], 0.01);
  const int leg1 = twin::RequireId(m.get(), mjOBJ_JOINT, "leg1");
  EXPECT_DOUBLE_EQ(m->dof_damping[m->jnt_dofadr[leg1]], 41.0);
  EXPECT_DOUBLE_EQ(m->dof_frictionloss[m->jnt_dofadr[leg1]], 0.5);
  EXPECT_DOUBLE_EQ(m->dof_armature[m->jnt_dofadr[leg1]], 9.5);
  EXPECT_DOUBLE_EQ(m->actuator_gear[6 * twin::RequireId(m.get(), mjOBJ_ACTUATOR, "leg2")], 1.05);
  EXPECT_DOUBLE_EQ(m->eq_solref[2 * twin::RequireId(m.get(), mjOBJ_EQUALITY, "roll_cable")], 0.005);

  // home is the new zero configuration: every constraint satisfied.
  twin::DataPtr d = twin::MakeData(m.get());
  mj_resetDataKeyframe(m.get(), d.get(), mj_name2id(m.get(), mjOBJ_KEY, "home"));
  EXPECT_LT(twin::MaxEqualityResidual(m.get(), d.get()), 1e-12);

  // The servo holds a pose for half a second without any MuJoCo warning.
  const SlaveGeometry g = twin::GeometryFromModel(m.get(), arm);
  twin::ArmTrajectory hold;
  twin::JointSample s;
  s.q.l = {0.40, 0.41, 0.39};
  s.q.m5 = 0.5;
  hold.samples.push_back(s);
  twin::SimulationOptions so;
  so.duration = 0.5;
  mj_resetData(m.get(), d.get());
  EXPECT_NO_THROW(twin::Simulate(m.get(), d.get(), {arm}, {g}, {hold}, so, nullptr));
}

TEST(MjcfWriterTest, CalibratedModelReproducesTheRecording) {
  const testing::Twin twin = LoadTwin();
  const SynthOptions so = SynthFor(twin, 9, 250);
  const SynthResult synth = SynthesizeRecording(so);
  KinematicCalibrationOptions o;
  o.nominal = so.nominal;
  const KinematicCalibrationResult r = CalibrateKinematics(synth.recording, o);
  MjcfCalibration c;
  c.geometry = r.calibrated.geometry;
  c.coupling = r.calibrated.coupling;
  const twin::ModelPtr m = twin::LoadModelFromString(CalibratedMjcf(kArmXml, "", c));
  const twin::ArmBinding arm = twin::BindArm(m.get(), "");
  const SlaveGeometry g = twin::GeometryFromModel(m.get(), arm);
  twin::DataPtr d = twin::MakeData(m.get());
  twin::DataPtr scratch = twin::MakeData(m.get());
  const Pose<double> X_BW = twin::BaseInWorld(m.get(), arm).inverse();
  double sum = 0;
  int n = 0;
  for (const RecordingSample& s : synth.recording.samples) {
    if (std::find(r.outlier_lines.begin(), r.outlier_lines.end(), s.line) !=
        r.outlier_lines.end()) {
      continue;
    }
    // Joints of the calibrated model (readings + offsets, coupling), through
    // the MJCF: FullQpos and MuJoCo's own kinematics, then the tracker.
    const ModelJoints j = JointsOf(r.calibrated, s);
    twin::ActuatedJoints a;
    a.l = j.l;
    a.t6 = j.t6;
    a.m5 = j.m5;
    a.m6 = j.m6;
    mj_resetData(m.get(), d.get());
    ASSERT_EQ(twin::FullQpos(m.get(), scratch.get(), arm, g, a, d->qpos), Status::kOk);
    mj_kinematics(m.get(), d.get());
    Pose<double> X_WE;
    X_WE.p = Eigen::Vector3d(d->site_xpos + 3 * arm.site_wrist);
    for (int i = 0; i < 3; ++i) {
      for (int k = 0; k < 3; ++k) X_WE.R(i, k) = d->site_xmat[9 * arm.site_wrist + 3 * i + k];
    }
    const Pose<double> X_XM = r.calibrated.X_XB * X_BW * X_WE * r.calibrated.X_EM;
    sum += (X_XM.p - s.X_XM->p).squaredNorm();
    ++n;
  }
  const double rms = std::sqrt(sum / n);
  std::printf("MJCF reproduces %d samples with position rms %.4g m (calibration: fit %.4g, "
              "held out %.4g)\n",
              n, rms, r.fit_after.rms_position, r.heldout_after.rms_position);
  EXPECT_LT(rms, 1.2 * std::sqrt(3.0) * so.sigma_position);
}

TEST(MjcfWriterTest, BadModelOrMissingElementIsAnError) {
  MjcfCalibration c;
  RTW_EXPECT_THROWS_MESSAGE(CalibratedMjcf("/nonexistent.xml", "", c), std::invalid_argument,
                            "cannot load MuJoCo model");
  const std::string scene = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/scene_training_box.xml";
  RTW_EXPECT_THROWS_MESSAGE(CalibratedMjcf(scene, "middle_", c), std::invalid_argument, "middle_");
}

TEST(MjcfWriterTest, OneArmOfTheTrainingBoxScene) {
  const std::string scene = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw/scene_training_box.xml";
  const twin::ModelPtr m0 = twin::LoadModel(scene);
  SlaveGeometry g = twin::GeometryFromModel(m0.get(), twin::BindArm(m0.get(), "left_"));
  g.d4 += 0.002;
  g.X_BF.p += Eigen::Vector3d(0.001, -0.002, 0.001);
  g.p_BoA_B[1].x() -= 0.001;
  MjcfCalibration c;
  c.geometry = g;
  const twin::ModelPtr m = twin::LoadModelFromString(CalibratedMjcf(scene, "left_", c));
  EXPECT_TRUE(CheckCalibratedModel(m.get(), "left_", g, 30).ok);
  // The right arm is untouched.
  const SlaveGeometry right = twin::GeometryFromModel(m.get(), twin::BindArm(m.get(), "right_"));
  EXPECT_TRUE(CheckCalibratedModel(
                  m.get(), "right_",
                  twin::GeometryFromModel(m0.get(), twin::BindArm(m0.get(), "right_")), 10)
                  .ok);
  EXPECT_EQ(m->nflex, m0->nflex);
  (void)right;
}

}  // namespace
}  // namespace rtw::calibration
