// The three trial readers: good files, and every malformed case pinned by its
// exact message (file:line:column: column: what).
#include "rtwin/replay/trial.h"

#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "rtwin/src/base/csv.h"
#include "tests/replay/test_util.h"
#include "tests/test_support.h"

namespace rtw::replay {
namespace {

using testing::Exactly;
using testing::RegexQuote;
namespace fs = std::filesystem;
using testing::ReadFile;
using testing::TempDir;
using testing::WriteFile;

const std::string kHeader = "t,arm,x,y,z,qw,qx,qy,qz\n";

std::string DlfdDir() { return std::string(RTW_SOURCE_DIR) + "/data/trials/dlfd"; }

TEST(RtwinTrialTest, ReadsStreamsUnitsAndComments) {
  const std::string dir = TempDir("rtwin_ok");
  const double c = std::cos(0.25), s = std::sin(0.25);  // 0.5 rad about z
  const std::string text = "# a note\n# units: mm\n" + kHeader +
                           fmt::format("0.0,left,10,20,30,1,0,0,0\n"
                                       "0.0,right,-10,0,5,{:.17g},0,0,{:.17g}\n"
                                       "0.01,left,11,20,30,1,0,0,0\n",
                                       c, s);
  const Trial t = ReadRtwinTrial(WriteFile(dir + "/trial.csv", text));
  EXPECT_EQ(t.name, "trial");
  EXPECT_EQ(t.format, "rtwin");
  ASSERT_EQ(t.streams.size(), 2u);
  const Stream* left = t.Find("left");
  const Stream* right = t.Find("right");
  ASSERT_NE(left, nullptr);
  ASSERT_NE(right, nullptr);
  ASSERT_EQ(left->t.size(), 2u);
  EXPECT_DOUBLE_EQ(left->t[1], 0.01);
  EXPECT_NEAR(left->X[1].p.x(), 0.011, 1e-15);  // mm -> m
  EXPECT_NEAR(right->X[0].p.z(), 0.005, 1e-15);
  EXPECT_NEAR(RotationDistance(right->X[0].R, RotZ(0.5)), 0.0, 1e-12);
  ASSERT_EQ(t.comments.size(), 1u);
  EXPECT_EQ(t.comments[0], "a note");
}

TEST(RtwinTrialTest, WriteThenReadRoundTrips) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n;
  Trial trial;
  trial.comments = {"round trip"};
  trial.streams = {Stream{"left", {}, {}}, Stream{"right", {}, {}}};
  for (int i = 0; i < 50; ++i) {
    for (Stream& s : trial.streams) {
      const Eigen::Quaterniond q = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
      s.t.push_back(0.01 * i);
      s.X.push_back(PoseFromQuaternion(Eigen::Vector3d(n(rng), n(rng), n(rng)) * 0.1, q));
    }
  }
  std::ostringstream out;
  WriteRtwinTrial(trial, out);
  const std::string dir = TempDir("rtwin_round_trip");
  const Trial back = ReadRtwinTrial(WriteFile(dir + "/t.csv", out.str()));
  ASSERT_EQ(back.streams.size(), 2u);
  for (const Stream& s : trial.streams) {
    const Stream* b = back.Find(s.name);
    ASSERT_NE(b, nullptr);
    ASSERT_EQ(b->t.size(), s.t.size());
    for (std::size_t i = 0; i < s.t.size(); ++i) {
      EXPECT_NEAR(b->t[i], s.t[i], 1e-9);
      EXPECT_LT((b->X[i].p - s.X[i].p).norm(), 1e-8);
      EXPECT_LT(RotationDistance(b->X[i].R, s.X[i].R), 1e-10);
    }
  }
}

TEST(RtwinTrialTest, MalformedInputIsPinnedByItsMessage) {
  const std::string dir = TempDir("rtwin_bad");
  struct Case {
    const char* name;
    std::string text;
    std::string message;  // after "<path>:"
  };
  const Case cases[] = {
      {"columns", kHeader + "0,left,0,0,0,1,0,0,0\n0.1,left,0,0\n",
       "3:1: expected 9 fields (as the header), found 4"},
      {"non_numeric", kHeader + "0,left,0,abc,0,1,0,0,0\n",
       "2:10: column 'y': expected a number, got 'abc'"},
      {"nan", kHeader + "0,left,0,0,nan,1,0,0,0\n", "2:12: column 'z': NaN is not allowed"},
      {"time", kHeader + "0,left,0,0,0,1,0,0,0\n0.1,right,0,0,0,1,0,0,0\n"
                         "0.1,left,0,0,0,1,0,0,0\n0.05,left,0,0,0,1,0,0,0\n",
       "5:1: column 't': time 0.05 s is not after the previous sample of arm 'left' "
       "(0.1 s at line 4)"},
      {"equal_time", kHeader + "0,left,0,0,0,1,0,0,0\n0,left,0,0,0,1,0,0,0\n",
       "3:1: column 't': time 0 s is not after the previous sample of arm 'left' (0 s at "
       "line 2)"},
      {"quaternion", kHeader + "0,left,0,0,0,1.00001,0,0,0\n",
       "2:14: column 'qw': quaternion (qw,qx,qy,qz) has norm 1.00001, off unit by 1e-05 > "
       "1e-06"},
      {"arm", kHeader + "0,middle,0,0,0,1,0,0,0\n",
       "2:3: column 'arm': expected left or right, got 'middle'"},
      {"units", "# units: ft\n" + kHeader + "0,left,0,0,0,1,0,0,0\n",
       "1:1: unknown units 'ft' (expected m or mm)"},
      {"units_late", kHeader + "# units: mm\n0,left,0,0,0,1,0,0,0\n",
       "2:1: '# units:' must come before the header"},
      {"missing", "t,arm,x,y,z,qw,qx,qz\n0,left,0,0,0,1,0,0\n",
       "1: missing column 'qy' (header is 't,arm,x,y,z,qw,qx,qz')"},
      {"empty_rows", "# nothing\n" + kHeader, " no samples in the file"},
      // Regression: these used to be accepted silently.
      {"units_twice", "# units: mm\n# units: m\n" + kHeader + "0,left,0,0,0,1,0,0,0\n",
       "2:1: a second '# units:' line (the first is line 1); give the units once"},
      {"hex", kHeader + "0,left,0x1p-3,0,0,1,0,0,0\n",
       "2:8: column 'x': expected a number, got '0x1p-3'"},
      {"duplicate_column", "t,arm,x,y,z,qw,qx,qy,qz,x\n0,left,0,0,0,1,0,0,0,1\n",
       "1:25: duplicate column 'x' in the header (first at column 7)"},
  };
  for (const Case& c : cases) {
    const std::string path = WriteFile(fmt::format("{}/{}.csv", dir, c.name), c.text);
    SCOPED_TRACE(c.name);
    RTW_EXPECT_THROWS_MESSAGE(ReadRtwinTrial(path), InputError, Exactly(path + ":" + c.message));
  }
  // The error type is InputError (exit status 2 in the CLI).
  RTW_EXPECT_THROWS_MESSAGE(ReadRtwinTrial(dir + "/nan.csv"), InputError,
      ".*nan\\.csv:2:12: column 'z': NaN is not allowed");
  RTW_EXPECT_THROWS_MESSAGE(
      ReadRtwinTrial(dir + "/absent.csv"), std::exception,
      Exactly(dir + "/absent.csv: cannot open file: No such file or directory"));
}

// A JIGSAWS kinematics row: 38 master columns, then per tool position,
// rotation (row-major), 6 velocities, gripper angle.
std::string JigsawsRow(const Eigen::Vector3d& p_left, const Eigen::Matrix3d& R_left,
                       const Eigen::Vector3d& p_right, const Eigen::Matrix3d& R_right) {
  std::string row;
  for (int k = 0; k < 38; ++k) row += fmt::format("{:.6e} ", 0.001 * k);
  for (const auto& [p, R] : {std::pair{p_left, R_left}, std::pair{p_right, R_right}}) {
    for (int k = 0; k < 3; ++k) row += fmt::format("{:.9e} ", p[k]);
    for (int k = 0; k < 9; ++k) row += fmt::format("{:.9e} ", R(k / 3, k % 3));
    for (int k = 0; k < 6; ++k) row += "1.0e-02 ";
    row += "-2.0e-01 ";
  }
  row.back() = '\n';
  return "   " + row;  // JIGSAWS lines start with spaces
}

TEST(JigsawsTrialTest, ReadsBothToolsAndRepairsRotations) {
  const std::string dir = TempDir("jigsaws_ok");
  std::string text;
  Eigen::Matrix3d off = RotZ(0.3) * RotX(0.2);
  off(0, 1) += 0.004;  // a few 1e-3 off orthonormal, as JIGSAWS files are
  off(2, 2) *= 1.003;
  for (int i = 0; i < 4; ++i) {
    text += JigsawsRow(Eigen::Vector3d(0.01 * i, 0.02, -0.03), i == 2 ? off : RotY(0.1 * i),
                       Eigen::Vector3d(-0.05, 0.01 * i, 0.1), RotZ(-0.2 * i));
  }
  const Trial t = ReadJigsawsTrial(WriteFile(dir + "/Suturing_B001.txt", text));
  EXPECT_EQ(t.name, "Suturing_B001");
  EXPECT_EQ(t.format, "jigsaws");
  ASSERT_EQ(t.streams.size(), 2u);
  const Stream& left = *t.Find("left");
  const Stream& right = *t.Find("right");
  ASSERT_EQ(left.t.size(), 4u);
  EXPECT_NEAR(left.t[3], 3.0 / 30.0, 1e-15);
  EXPECT_NEAR(left.X[3].p.x(), 0.03, 1e-12);
  EXPECT_NEAR(right.X[2].p.y(), 0.02, 1e-12);
  EXPECT_NEAR(RotationDistance(right.X[3].R, RotZ(-0.6)), 0.0, 1e-9);
  // The repaired rotation is orthonormal and close to the stored matrix.
  const Eigen::Matrix3d& R = left.X[2].R;
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_GT(R.determinant(), 0.0);
  EXPECT_LT((R - off).norm(), 0.01);
  const double error = (off.transpose() * off - Eigen::Matrix3d::Identity()).norm();
  EXPECT_NEAR(t.notes.max_orthonormality_error, error, 1e-8);
  EXPECT_NEAR(t.notes.mean_orthonormality_error, error / 8.0, 1e-8);
  EXPECT_NEAR(t.notes.max_rotation_correction, (R - off).norm(), 1e-8);
  EXPECT_EQ(t.notes.repaired_rotations, 1);
  // --rate changes the time stamps.
  EXPECT_NEAR(ReadJigsawsTrial(dir + "/Suturing_B001.txt", 10.0).streams[0].t[3], 0.3, 1e-15);
}

// Regression: a CSV with a UTF-8 BOM (Excel writes one) failed with "missing
// column 't'", the BOM invisible in the message.
TEST(RtwinTrialTest, ByteOrderMarkIsAccepted) {
  const std::string dir = TempDir("rtwin_bom");
  const std::string path =
      WriteFile(dir + "/bom.csv", "\xEF\xBB\xBF" + kHeader + "0,left,0,0,0,1,0,0,0\r\n");
  const Trial t = ReadRtwinTrial(path);
  ASSERT_EQ(t.streams.size(), 1u);
}

// Regression: `--rate nan` was taken as 30 Hz.
TEST(JigsawsTrialTest, RateMustBePositive) {
  const std::string dir = TempDir("jigsaws_rate");
  const Eigen::Vector3d p(0, 0, 0);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const std::string path = WriteFile(dir + "/t.txt", JigsawsRow(p, I, p, I));
  RTW_EXPECT_THROWS_MESSAGE(
      ReadTrial(path, TrialFormat::kJigsaws, std::nan("")), std::exception,
      Exactly("rate: must be 0 (the format's) or a positive number of Hz, got nan"));
  RTW_EXPECT_THROWS_MESSAGE(
      ReadTrial(path, TrialFormat::kJigsaws, -5), std::exception,
      Exactly("rate: must be 0 (the format's) or a positive number of Hz, got -5"));
  EXPECT_EQ(ReadTrial(path, TrialFormat::kJigsaws, 0).streams[0].t.size(), 1u);  // 0: default
}

TEST(JigsawsTrialTest, MalformedInputIsPinnedByItsMessage) {
  const std::string dir = TempDir("jigsaws_bad");
  const Eigen::Vector3d p(0, 0, 0);
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const std::string good = JigsawsRow(p, I, p, I);
  // 75 columns.
  std::string short_row = good.substr(0, good.rfind(' ')) + "\n";
  const std::string f1 = WriteFile(dir + "/short.txt", short_row);
  RTW_EXPECT_THROWS_MESSAGE(
      ReadJigsawsTrial(f1), std::exception,
      Exactly(f1 +
              ":1:1: expected 76 whitespace-separated columns (JIGSAWS kinematics), found 75"));
  const std::string f2 = WriteFile(dir + "/ragged.txt", good + short_row);
  RTW_EXPECT_THROWS_MESSAGE(ReadJigsawsTrial(f2), std::exception,
                            Exactly(f2 + ":2:1: expected 76 fields, found 75"));
  // Column 42 (the left tool's R11) not a number.
  std::string text = good;
  std::istringstream in(good);
  std::vector<std::string> fields;
  for (std::string f; in >> f;) fields.push_back(f);
  fields[41] = "x1";
  std::string bad;
  for (const std::string& f : fields) bad += f + " ";
  const std::string f3 = WriteFile(dir + "/nonnum.txt", bad + "\n");
  const int col42 = static_cast<int>(bad.find("x1")) + 1;
  RTW_EXPECT_THROWS_MESSAGE(
      ReadJigsawsTrial(f3), std::exception,
      Exactly(fmt::format("{}:1:{}: column 42: expected a number, got 'x1'", f3, col42)));
  // Far from orthonormal, and a reflection (right tool, columns 61-69).
  const std::string f4 = WriteFile(dir + "/skew.txt", good + JigsawsRow(p, 1.2 * I, p, I));
  RTW_EXPECT_THROWS_MESSAGE(
      ReadJigsawsTrial(f4), InputError,
      RegexQuote(f4 + ":2:") + ".*" +
          RegexQuote(": column 42: rotation (columns 42-50) is not orthonormal: |R^T R - I| = "
                      "0.762 > 0.1"));
  Eigen::Matrix3d mirror = I;
  mirror(2, 2) = -1;
  const std::string f5 = WriteFile(dir + "/mirror.txt", JigsawsRow(p, I, p, mirror));
  RTW_EXPECT_THROWS_MESSAGE(
      ReadJigsawsTrial(f5), InputError,
      RegexQuote(": column 61: rotation (columns 61-69) has determinant -1: not a rotation"));
  RTW_EXPECT_THROWS_MESSAGE(ReadJigsawsTrial(WriteFile(dir + "/empty.txt", "\n")), std::exception,
                            Exactly(dir + "/empty.txt: no samples in the file"));
  // Regression: the master columns (1-38) were not checked, though the docs
  // say they are.
  fields = {};
  std::istringstream in2(good);
  for (std::string f; in2 >> f;) fields.push_back(f);
  fields[4] = "master?";
  std::string bad_master;
  for (const std::string& f : fields) bad_master += f + " ";
  const std::string f6 = WriteFile(dir + "/master.txt", bad_master + "\n");
  RTW_EXPECT_THROWS_MESSAGE(
      ReadJigsawsTrial(f6), std::exception,
      Exactly(fmt::format("{}:1:{}: column 5: expected a number, got 'master?'", f6,
                          bad_master.find("master?") + 1)));
}

TEST(DlfdTrialTest, ReadsTheBundledPair) {
  const std::string arm1 = DlfdDir() + "/Arm1_Test_10_CPose.csv";
  const Trial t = ReadDlfdTrial(arm1);
  EXPECT_EQ(t.name, "Test_10");
  EXPECT_EQ(t.format, "dlfd");
  ASSERT_EQ(t.streams.size(), 2u);
  const Stream& a1 = *t.Find("arm1");
  const Stream& a2 = *t.Find("arm2");
  ASSERT_EQ(a1.t.size(), 183u);
  ASSERT_EQ(a2.t.size(), 183u);
  EXPECT_DOUBLE_EQ(a1.t[20], 1.0);  // 20 Hz by default
  // First row of Arm1: qx, qy, qz, qw, x, y, z.
  EXPECT_NEAR(a1.X[0].p.x(), 0.13443, 1e-15);
  EXPECT_NEAR(a1.X[0].p.z(), -0.10303, 1e-15);
  const Eigen::Quaterniond q(0.698696629777704, 0.48535567697458104, -0.33329872338545724,
                             0.40640478264342395);
  EXPECT_LT(RotationDistance(a1.X[0].R, q.toRotationMatrix()), 1e-12);
  // The rotation agrees with the source's own matrix file (Test10_c row 1).
  EXPECT_NEAR(a1.X[0].R(0, 1), -0.89144, 1e-4);
  EXPECT_NEAR(a2.X[0].p.y(), 0.078166, 1e-15);
  // Either file names the pair; ReadTrials reads a pair once.
  EXPECT_EQ(ReadDlfdTrial(DlfdDir() + "/Arm2_Test_10_CPose.csv", 10.0).Find("arm1")->t[1], 0.1);
  const std::vector<Trial> both = ReadTrials(
      {arm1, DlfdDir() + "/Arm2_Test_10_CPose.csv"}, TrialFormat::kAuto);
  EXPECT_EQ(both.size(), 1u);
  EXPECT_EQ(DetectTrialFormat(arm1), TrialFormat::kDlfd);
  EXPECT_EQ(DetectTrialFormat("x/Suturing_B001.txt"), TrialFormat::kJigsaws);
  EXPECT_EQ(DetectTrialFormat("trial.csv"), TrialFormat::kRtwin);
}

TEST(DlfdTrialTest, LoneFileAndMalformedInput) {
  const std::string dir = TempDir("dlfd");
  fs::copy_file(DlfdDir() + "/Arm1_Test_10_CPose.csv", dir + "/Arm1_Test_10_CPose.csv");
  const Trial lone = ReadDlfdTrial(dir + "/Arm1_Test_10_CPose.csv");
  ASSERT_EQ(lone.streams.size(), 1u);
  EXPECT_EQ(lone.streams[0].name, "arm1");

  const std::string f1 = WriteFile(dir + "/Arm1_a.csv", "0,0,0,1,0.1,0.2,0.3\n0,0,0,1,0.1,0.2\n");
  RTW_EXPECT_THROWS_MESSAGE(ReadDlfdTrial(f1), std::exception,
                            Exactly(f1 + ":2:1: expected 7 fields, found 6"));
  const std::string f2 = WriteFile(dir + "/Arm1_b.csv", "0,0,1,0.1,0.2,0.3\n");
  RTW_EXPECT_THROWS_MESSAGE(
      ReadDlfdTrial(f2), std::exception,
      Exactly(f2 +
              ":1:1: expected 7 comma-separated values qx,qy,qz,qw,x,y,z (d-lfd CPose), found 6"));
  const std::string f3 = WriteFile(dir + "/Arm1_c.csv", "0,0,0.1,1,0.1,0.2,0.3\n");
  RTW_EXPECT_THROWS_MESSAGE(
      ReadDlfdTrial(f3), std::exception,
      Exactly(f3 + ":1:1: column 1: quaternion (qx,qy,qz,qw) has norm 1.00498756, off unit by "
                   "0.00499 > 1e-06"));
  const std::string f4 = WriteFile(dir + "/Arm1_d.csv", "0,0,0,1,0.1,inf,0.3\n");
  RTW_EXPECT_THROWS_MESSAGE(ReadDlfdTrial(f4), std::exception,
                            Exactly(f4 + ":1:13: column 6: number out of range: 'inf'"));
  const std::string f5 = WriteFile(dir + "/Test_10.csv", "0,0,0,1,0,0,0\n");
  RTW_EXPECT_THROWS_MESSAGE(
      ReadDlfdTrial(f5), std::exception,
      Exactly(f5 + ": not a d-lfd file name (expected Arm1_<trial>.csv or Arm2_<trial>.csv)"));
  RTW_EXPECT_THROWS_MESSAGE(ReadDlfdTrial(f1, 0.0), std::exception,
                            Exactly("rate: must be a positive number of Hz for the dlfd reader, got 0"));
  RTW_EXPECT_THROWS_MESSAGE(
      TrialFormatFromWord("csv"), std::exception,
      Exactly("unknown trial format 'csv' (expected auto, rtwin, jigsaws or dlfd)"));
}

}  // namespace
}  // namespace rtw::replay
