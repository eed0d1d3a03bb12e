// The recording format: round trip, and every validation error names
// file:line:column and the column.
#include "rtwin/calibration/recording.h"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

#include "rtwin/calibration/synthetic_recording.h"
#include "rtwin/src/base/csv.h"
#include "tests/test_support.h"

namespace rtw::calibration {
namespace {

using rtw::testing::WriteTemp;

constexpr char kHeader[] =
    "# rtw_recording: 1\n"
    "t,l1,l2,l3,t6,motor1,motor2,motor3,tracker_x,tracker_y,tracker_z,tracker_qw,tracker_qx,"
    "tracker_qy,tracker_qz\n";

TEST(RecordingTest, ReadsLengthsPosesAndMetadata) {
  const std::string path = WriteTemp(
      "rec_ok.csv", std::string("# tracker_sigma_position: 0.0003\n# arm: left\n") + kHeader +
                        "0,0.40,0.41,0.42,0.1,0.2,0.3,0.4,1,2,3,1,0,0,0\n"
                        "0.5,0.40,0.41,0.42,0.1,0.2,0.3,0.4,,,,,,,\n"
                        "1.0,0.40,0.41,0.42,0.1,0.2,0.3,0.4,1,2,3,0,1,0,0\n");
  const Recording r = ReadRecording(path);
  ASSERT_EQ(r.samples.size(), 3u);
  EXPECT_EQ(r.arm, "left");
  EXPECT_EQ(r.robot, "");
  ASSERT_TRUE(r.sigma_position.has_value());
  EXPECT_DOUBLE_EQ(*r.sigma_position, 0.0003);
  EXPECT_FALSE(r.sigma_orientation.has_value());
  EXPECT_TRUE(r.has_orientation);
  EXPECT_DOUBLE_EQ(r.samples[0].leg[2], 0.42);
  EXPECT_DOUBLE_EQ(r.samples[0].motor[2], 0.4);
  EXPECT_TRUE(r.samples[0].X_XM.has_value());
  EXPECT_FALSE(r.samples[1].X_XM.has_value()) << "empty tracker fields: marker lost";
  EXPECT_NEAR(r.samples[2].X_XM->R(1, 1), -1.0, 1e-15);  // 180 deg about x
  EXPECT_EQ(r.samples[2].line, 7);
}

TEST(RecordingTest, CountsRoundTripThroughTheWriter) {
  Recording r;
  r.leg_units = LegUnits::kCounts;
  r.leg_m_per_count = 1e-6;
  r.leg_zero_m = {0.33, 0.34, 0.35};
  r.sigma_orientation = 0.004;
  for (int k = 0; k < 5; ++k) {
    RecordingSample s;
    s.t = 0.1 * k;
    for (int i = 0; i < 3; ++i) s.leg[i] = r.leg_zero_m[i] + 1e-6 * (1000 * k + 17 * i);
    s.gross_rotation = 0.3 * k - 1;
    s.motor = {0.1 * k, -0.2 * k, 0.05};
    Pose<double> X;
    X.R = Eigen::AngleAxisd(0.3 * k, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    X.p = Eigen::Vector3d(0.1, -0.2 * k, 1.0);
    if (k != 2) s.X_XM = X;
    s.command = std::array<double, 7>{1, 2, 3, 4, 5, 6, 7.5};
    r.samples.push_back(s);
  }
  std::vector<int> lines;
  const std::string csv = RecordingCsv(r, &lines);
  const std::string path = WriteTemp("rec_counts.csv", csv);
  const Recording back = ReadRecording(path);
  ASSERT_EQ(back.samples.size(), r.samples.size());
  EXPECT_EQ(back.leg_units, LegUnits::kCounts);
  for (std::size_t k = 0; k < r.samples.size(); ++k) {
    EXPECT_EQ(back.samples[k].line, lines[k]);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(back.samples[k].leg[i], r.samples[k].leg[i], 1e-12);
    EXPECT_EQ(back.samples[k].X_XM.has_value(), r.samples[k].X_XM.has_value());
    if (r.samples[k].X_XM) {
      EXPECT_LT((back.samples[k].X_XM->R - r.samples[k].X_XM->R).norm(), 1e-10);
      EXPECT_LT((back.samples[k].X_XM->p - r.samples[k].X_XM->p).norm(), 1e-11);
    }
    ASSERT_TRUE(back.samples[k].command.has_value());
    EXPECT_DOUBLE_EQ((*back.samples[k].command)[6], 7.5);
  }
  EXPECT_FALSE(back.sigma_position.has_value());
  EXPECT_DOUBLE_EQ(*back.sigma_orientation, 0.004);
}

// Which robot and arm recorded it: checked against the model by the
// calibrations (jobs.h, CheckSameRobot), so an arm that is no arm is an error.
TEST(RecordingTest, RobotAndArmRoundTripAndAreChecked) {
  Recording r;
  r.robot = "RTW slave #2";
  r.arm = "right";
  RecordingSample s;
  r.samples = {s};
  const std::string csv = RecordingCsv(r);
  EXPECT_NE(csv.find("\n# robot: RTW slave #2\n# arm: right\n"), std::string::npos) << csv;
  const Recording back = ReadRecording(WriteTemp("rec_robot.csv", csv));
  EXPECT_EQ(back.robot, "RTW slave #2");
  EXPECT_EQ(back.arm, "right");
  const std::string row = "0,0.40,0.41,0.42,0.1,0.2,0.3,0.4,1,2,3,1,0,0,0\n";
  const std::string arm = std::string(kHeader).insert(19, "# arm: middle\n") + row;
  RTW_EXPECT_THROWS_MESSAGE(ReadRecording(WriteTemp("rec_arm.csv", arm)), InputError,
                            "rec_arm\\.csv:2: metadata 'arm': 'middle' is not left or right$");
  const std::string robot = std::string(kHeader).insert(19, "# robot:\n") + row;
  RTW_EXPECT_THROWS_MESSAGE(ReadRecording(WriteTemp("rec_robot_empty.csv", robot)), InputError,
                            "rec_robot_empty\\.csv:2: metadata 'robot' is empty$");
}

TEST(RecordingTest, ErrorsNameFileLineAndColumn) {
  // Writes the file, then reads it: the message names it.
  const auto read = [](const std::string& name, const std::string& text) {
    ReadRecording(WriteTemp(name, text));
  };
  const std::string row = "0,0.40,0.41,0.42,0.1,0.2,0.3,0.4,1,2,3,1,0,0,0\n";
  // Not an rtw recording.
  RTW_EXPECT_THROWS_MESSAGE(read("e1.csv", std::string(kHeader).substr(19) + row), InputError,
                            "e1\\.csv:1: not an rtw recording");
  RTW_EXPECT_THROWS_MESSAGE(
      read("e2.csv", std::string("# rtw_recording: 2\n") + (kHeader + 19) + row), InputError,
      "e2\\.csv:1: unsupported recording format version '2'");
  // A non-number, with line, column and column name.
  RTW_EXPECT_THROWS_MESSAGE(
      read("e3.csv", kHeader + row + "0.5,0.40,abc,0.42,0.1,0.2,0.3,0.4,1,2,3,1,0,0,0\n"),
      InputError, "e3\\.csv:4:10: column 'l2': expected a number, got 'abc'");
  RTW_EXPECT_THROWS_MESSAGE(read("e4.csv", kHeader + row + row), InputError,
                            "e4\\.csv:4:1: column 't': time 0 does not increase");
  RTW_EXPECT_THROWS_MESSAGE(
      read("e5.csv", kHeader + row + "1,0.40,0.41,0.42,0.1,0.2,0.3,0.4,1,2,3,1,,0,0\n"), InputError,
      "e5\\.csv:4:42: column 'tracker_qx': empty field in a partly filled tracker pose");
  RTW_EXPECT_THROWS_MESSAGE(
      read("e6.csv", kHeader + std::string("0,0.40,0.41,0.42,0.1,0.2,0.3,0.4,1,2,3,1,1,0,0\n")),
      InputError,
      "e6\\.csv:3:40: column 'tracker_qw': quaternion \\(tracker_qw\\.\\.qz\\) has norm 1\\.41421");
  RTW_EXPECT_THROWS_MESSAGE(
      read("e7.csv", "# rtw_recording: 1\nt,l1,l2,l3,motor1,motor2,motor3\n0,1,1,1,0,0,0\n"),
      InputError, "e7\\.csv:2: missing column 't6'");
  const std::string counts_header =
      "# rtw_recording: 1\nt,leg1_counts,leg2_counts,leg3_counts,t6,motor1,motor2,motor3\n";
  RTW_EXPECT_THROWS_MESSAGE(read("e8.csv", counts_header + "0,1,2,3,0,0,0,0\n"), InputError,
                            "e8\\.csv:2: leg encoder counts need the metadata lines");
  RTW_EXPECT_THROWS_MESSAGE(
      read("e9.csv", "# leg_m_per_count: 1e-6\n# leg_zero_m: 0.33 0.33 0.33\n" + counts_header +
                         "0,1,2.5,3,0,0,0,0\n"),
      InputError, "e9\\.csv:5:5: column 'leg2_counts': encoder counts must be integers");
  RTW_EXPECT_THROWS_MESSAGE(
      read("e10.csv", "# leg_zero_m: 0.33 0.33\n" + counts_header + "0,1,2,3,0,0,0,0\n"),
      InputError, "e10\\.csv:1: metadata 'leg_zero_m': expected 3 number\\(s\\), got 2");
  RTW_EXPECT_THROWS_MESSAGE(read("e11.csv", std::string(kHeader)), InputError,
                            "the recording has no samples");
  RTW_EXPECT_THROWS_MESSAGE(
      read("e12.csv",
           "# rtw_recording: 1\nt,l1,l2,l3,leg1_counts,leg2_counts,leg3_counts,"
           "t6,motor1,motor2,motor3\n0,1,1,1,1,1,1,0,0,0,0\n"),
      InputError, "not both");
}

// The perturbation file of synth-recording --perturb: a sigma above 1 (SI)
// is refused; 1e300 made every tracker quaternion NaN in a recording
// written with exit 0 (the adversarial sweep's "--perturb huge").
TEST(RecordingTest, PerturbationSigmasAreBounded) {
  RTW_EXPECT_THROWS_MESSAGE(LoadPerturbation(WriteTemp("perturb_huge.json", "{\"tool\": 1e300}")),
                            std::invalid_argument, ".*perturb_huge.json: key 'tool': expected a sigma >= 0 and at most 1.*");
  RTW_EXPECT_THROWS_MESSAGE(LoadPerturbation(WriteTemp("perturb_neg.json", "{\"A\": -1}")), std::invalid_argument,
                            ".*key 'A': expected a sigma >= 0.*");
  EXPECT_DOUBLE_EQ(LoadPerturbation(WriteTemp("perturb_one.json", "{\"tool.x\": 1}")).at("tool.x"), 1.0);
}

}  // namespace
}  // namespace rtw::calibration
