// Placement files: parsing, defaults, errors, centring of trials recorded
// elsewhere.
#include "rtwin/replay/placement.h"

#include <cmath>

#include <gtest/gtest.h>

#include "rtwin/replay/trial.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/training_box.h"
#include "tests/replay/test_util.h"
#include "tests/test_support.h"

namespace rtw::replay {
namespace {

using nlohmann::json;
using testing::Exactly;
using testing::RegexQuote;
using testing::TempDir;
using testing::WriteFile;

Trial TwoStreams(const std::string& format, const std::string& a, const std::string& b) {
  Trial t;
  t.name = "t";
  t.format = format;
  for (const std::string& name : {a, b}) {
    Stream s;
    s.name = name;
    for (int i = 0; i < 5; ++i) {
      s.t.push_back(0.1 * i);
      s.X.push_back(Pose<double>::Make(RotZ(0.1 * i), Eigen::Vector3d(0.10 + 0.01 * i, -0.1, -0.12)));
    }
    t.streams.push_back(s);
  }
  return t;
}

TEST(PlacementTest, DefaultsAreTheTrainingBox) {
  const SlaveGeometry g = ReferenceGeometry();
  const Trial trial = TwoStreams("rtwin", "left", "right");
  const auto r = ResolvePlacement(DefaultPlacement(), trial, g);
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const ResolvedArm& a = r[static_cast<int>(arm)];
    EXPECT_TRUE(a.active);
    EXPECT_EQ(a.stream, ArmName(arm));
    EXPECT_LT((a.X_SF.matrix() - PortFrameInTarget(arm).matrix()).norm(), 1e-15);
    EXPECT_LT((a.X_SX.matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-15);
    // Tracked frame = grasper tip: E is wrist_to_tip up the grasper axis.
    EXPECT_LT((a.X_tool_E.p - Eigen::Vector3d(0, 0, g.wrist_to_tip)).norm(), 1e-15);
  }
  // d-lfd: arm1 (the needle) drives the right arm.
  const auto d = ResolvePlacement(DefaultPlacement(), TwoStreams("dlfd", "arm1", "arm2"), g);
  EXPECT_EQ(d[static_cast<int>(Arm::kRight)].stream, "arm1");
  EXPECT_EQ(d[static_cast<int>(Arm::kLeft)].stream, "arm2");
  // A stream missing by default leaves the arm out.
  Trial lone = TwoStreams("rtwin", "left", "x");
  EXPECT_FALSE(ResolvePlacement(DefaultPlacement(), lone, g)[1].active);
}

TEST(PlacementTest, ParsesEveryField) {
  const json j = json::parse(R"({
    "comment": "test",
    "limits": "next_generation",
    "X_SX": {"p": [0.01, 0.02, 0.03], "rpy_deg": [0, 0, 90]},
    "streams": {"b": {"X_SX": {"q": [1, 0, 0, 0]}}},
    "arms": {
      "left": {"stream": "b", "X_tool_E": "identity"},
      "right": {"stream": "a", "X_SF": {"p": [0.1, 0, 0.2], "R": [[1,0,0],[0,-1,0],[0,0,-1]]},
                "X_tool_E": {"p": [0, 0, -0.05], "rpy_deg": [180, 0, 0]}, "enabled": true}
    }})");
  const Placement p = PlacementFromJson(j, "p.json");
  ASSERT_TRUE(p.limits.has_value());
  EXPECT_EQ(*p.limits, LimitSet::kNextGeneration);
  EXPECT_LT((p.X_SX.R - RotZ(kPi / 2)).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(p.X_SX.p.z(), 0.03);
  const auto r = ResolvePlacement(p, TwoStreams("rtwin", "a", "b"), ReferenceGeometry());
  const ResolvedArm& left = r[0];
  const ResolvedArm& right = r[1];
  EXPECT_EQ(left.stream, "b");
  EXPECT_LT((left.X_SX.matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-15);  // per stream
  EXPECT_LT((left.X_tool_E.matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-15);
  EXPECT_LT((right.X_SX.matrix() - p.X_SX.matrix()).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(right.X_SF.p.z(), 0.2);
  EXPECT_LT((right.X_tool_E.R - RotX(kPi)).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(right.X_tool_E.p.z(), -0.05);
  // X_FX = X_FS X_SX.
  EXPECT_LT((right.X_FX().matrix() - (right.X_SF.inverse() * right.X_SX).matrix()).norm(), 1e-15);
}

TEST(PlacementTest, ErrorsNameTheField) {
  const auto expect = [](const std::string& text, const std::string& message) {
    SCOPED_TRACE(text);
    RTW_EXPECT_THROWS_MESSAGE(PlacementFromJson(json::parse(text), "p.json"), InputError,
                              Exactly(message));
  };
  expect(R"({"limit": "as_built"})", "p.json: field 'limit': unknown field");
  expect(R"({"limits": "big"})",
         "p.json: field 'limits': expected \"as_built\", \"next_generation\" or \"geometry\", "
         "got \"big\"");
  expect(R"({"X_SX": {"p": [0, 0]}})",
         "p.json: field 'X_SX.p': expected an array of 3 numbers, got [0,0]");
  expect(R"({"X_SX": {"R": [[1,0,0],[0,1,0],[0,0.1,1]]}})",
         "p.json: field 'X_SX.R': not a rotation: |R^T R - I| = 0.142, det = 1");
  expect(R"({"X_SX": {"q": [1, 0, 0, 0.01]}})",
         "p.json: field 'X_SX.q': quaternion norm 1.00005 is off unit by more than 1e-06");
  expect(R"({"X_SX": {"q": [1, 0, 0, 0], "rpy_deg": [0, 0, 0]}})",
         "p.json: field 'X_SX': give at most one of R, q, rpy_deg");
  expect(R"({"arms": {"middle": {}}})", "p.json: field 'arms.middle': unknown field");
  expect(R"({"arms": {"left": {"stream": 3}}})",
         "p.json: field 'arms.left.stream': expected a stream name, got 3");
  expect(R"({"streams": {"a": {"centre": {"mode": "port"}}}})",
         "p.json: field 'streams.a.centre.arm': missing (mode \"port\" needs the arm whose "
         "port to use)");
  expect(R"({"streams": {"a": {"centre": {"mode": "middle"}}}})",
         "p.json: field 'streams.a.centre.mode': expected \"none\", \"translate\" or \"port\", "
         "got \"middle\"");
  // A named stream that the trial lacks.
  const Placement p =
      PlacementFromJson(json::parse(R"({"arms": {"left": {"stream": "zz"}}})"), "p.json");
  RTW_EXPECT_THROWS_MESSAGE(
      ResolvePlacement(p, TwoStreams("rtwin", "left", "right"), ReferenceGeometry()),
      std::exception,
      Exactly("p.json: field 'arms.left.stream': stream 'zz' is not in trial t (it has: left, "
              "right)"));
  // Syntax errors name line and column.
  const std::string dir = TempDir("placement");
  const std::string path = WriteFile(dir + "/bad.json", "{\n  \"limits\": as_built\n}\n");
  RTW_EXPECT_THROWS_MESSAGE(LoadPlacement(path), InputError,
                            "^" + RegexQuote(path + ":2:13: invalid JSON:"));
}

TEST(PlacementTest, CentringMovesTheMeanOntoTheTarget) {
  const SlaveGeometry g = ReferenceGeometry();
  const Trial trial = TwoStreams("dlfd", "arm1", "arm2");
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Pose<double>& X : trial.streams[0].X) mean += X.p;
  mean /= 5;
  // translate: R_SX kept, the mean lands on the point.
  Placement p = PlacementFromJson(json::parse(R"({
      "streams": {"arm1": {"X_SX": {"rpy_deg": [0, 0, 30]},
                           "centre": {"mode": "translate", "point": [0.0, 0.01, 0.02]}},
                  "arm2": {"centre": {"mode": "port", "arm": "left", "point": [-0.01, 0, 0],
                                      "spin_deg": 20}}}})"),
                                  "p.json");
  const auto r = ResolvePlacement(p, trial, g);
  const ResolvedArm& right = r[static_cast<int>(Arm::kRight)];
  EXPECT_LT((right.X_SX.R - RotZ(kPi / 6)).norm(), 1e-15);
  EXPECT_LT((right.X_SX * mean - Eigen::Vector3d(0.0, 0.01, 0.02)).norm(), 1e-15);
  // port: the tracker origin (a remote centre of motion) sits on the left
  // port, and the mean position is on the line from the port to the point.
  const ResolvedArm& left = r[static_cast<int>(Arm::kLeft)];
  const Pose<double> X_SF = PortFrameInTarget(Arm::kLeft);
  EXPECT_LT((left.X_SX.p - X_SF.p).norm(), 1e-15);
  const Eigen::Vector3d aim = (Eigen::Vector3d(-0.01, 0, 0) - X_SF.p).normalized();
  const Eigen::Vector3d got = (left.X_SX * mean - X_SF.p).normalized();
  EXPECT_NEAR(got.dot(aim), 1.0, 1e-12);
  EXPECT_NEAR((left.X_SX * mean - X_SF.p).norm(), mean.norm(), 1e-15);  // a rigid motion
  // The spin turns about the aim line: a different R_SX, the same aim.
  Placement q = p;
  q.streams["arm2"].centring.spin = 0;
  const ResolvedArm unspun = ResolvePlacement(q, trial, g)[static_cast<int>(Arm::kLeft)];
  EXPECT_NEAR(RotationDistance(unspun.X_SX.R, left.X_SX.R), 20.0 * kPi / 180, 1e-9);
}

// JIGSAWS tips at the pooled means of the sampled suturing trials in X, with
// their mean jaw directions (docs/replay.md, "The JIGSAWS placement").
TEST(PlacementTest, JigsawsPlacementAimsTheShaftsAtThePorts) {
  const SlaveGeometry g = ReferenceGeometry();
  struct Tool {
    const char* name;
    Eigen::Vector3d p_X, jaw_X;
  };
  const Tool tools[] = {{"left", {0.0403, 0.0377, -0.0056}, {0.528, 0.530, 0.664}},
                        {"right", {0.0815, 0.0410, -0.0523}, {-0.505, 0.313, 0.804}}};
  Trial trial;
  trial.name = "Suturing_B001";
  trial.format = "jigsaws";
  for (const Tool& tool : tools) {
    Stream s;
    s.name = tool.name;
    const Eigen::Matrix3d R =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), tool.jaw_X).toRotationMatrix();
    for (int i = 0; i < 3; ++i) {  // mean = p_X
      s.t.push_back(i / 30.0);
      s.X.push_back(Pose<double>::Make(R, tool.p_X + Eigen::Vector3d(0.01 * (i - 1), 0, 0)));
    }
    trial.streams.push_back(s);
  }
  const Placement p = JigsawsPlacement();
  EXPECT_EQ(p.source, kJigsawsPlacementSource);
  ASSERT_TRUE(p.limits.has_value());
  EXPECT_EQ(*p.limits, LimitSet::kAsBuilt);
  const auto r = ResolvePlacement(p, trial, g);
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const ResolvedArm& a = r[static_cast<int>(arm)];
    const Tool& tool = tools[static_cast<int>(arm)];
    SCOPED_TRACE(ArmName(arm));
    ASSERT_TRUE(a.active);
    EXPECT_EQ(a.stream, ArmName(arm));
    // One rotation for both streams (one frame); each mean 2 cm over the target.
    EXPECT_LT((a.X_SX.R - r[0].X_SX.R).norm(), 1e-15);
    const double side = arm == Arm::kLeft ? -1.0 : 1.0;
    EXPECT_LT((a.X_SX * tool.p_X - Eigen::Vector3d(0.025 * side, 0, 0.02)).norm(), 1e-12);
    // The jaws point down and inwards; the shaft behind them (wrist straight)
    // runs to within 10 deg of this arm's RTW port.
    const Eigen::Vector3d jaw_S = a.X_SX.R * tool.jaw_X.normalized();
    EXPECT_LT(jaw_S.z(), -0.8);
    EXPECT_LT(side * jaw_S.x(), -0.4);
    const Eigen::Vector3d tip_S = a.X_SX * tool.p_X;
    const Eigen::Vector3d to_port = (PortPositionInTarget(arm) - tip_S).normalized();
    EXPECT_GT((-jaw_S).dot(to_port), std::cos(10.0 * kPi / 180)) << jaw_S.transpose();
    // E: its -z along the jaws, 5 cm behind the tip.
    const Pose<double> X_SE = a.X_SX * trial.streams[static_cast<int>(arm)].X[1] * a.X_tool_E;
    EXPECT_LT((-X_SE.R.col(2) - jaw_S).norm(), 1e-12);
    EXPECT_LT((tip_S - X_SE.p - 0.05 * jaw_S).norm(), 1e-12);
  }
}

}  // namespace
}  // namespace rtw::replay
