// End-to-end tests of the rtwin executable: real processes, real files.
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtwin/src/base/csv.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/src/workspace_sampling.h"
#include "tests/test_support.h"

namespace rtw {
namespace {

namespace fs = std::filesystem;
using testing::RunResult;
using testing::WriteTemp;

using testing::RunRtwin;
std::string Temp(const std::string& name) { return testing::TempPath(name); }

TEST(RtwinCliTest, HelpOnEverySubcommand) {
  for (const char* sub : {"", "geometry", "ik", "fk", "demo"}) {
    const RunResult r = RunRtwin(std::string(sub) + " --help");
    EXPECT_EQ(r.status, 0) << sub;
    EXPECT_NE(r.out.find("--help"), std::string::npos) << sub;
  }
  const RunResult v = RunRtwin("--version");
  EXPECT_EQ(v.status, 0);
  EXPECT_NE(v.out.find("MuJoCo 4.0.1"), std::string::npos) << v.out;
}

TEST(RtwinCliTest, UnknownSubcommandOrOptionFails) {
  EXPECT_EQ(RunRtwin("fly").status, 2);
  EXPECT_EQ(RunRtwin("ik --bogus").status, 2);
  EXPECT_NE(RunRtwin("").status, 0);
}

TEST(RtwinCliTest, GeometryJsonHasTheDocumentedFields) {
  const RunResult r = RunRtwin("geometry --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  for (const char* k : {"d1", "d2", "d3", "d4", "h", "p_BF", "R_BF", "legs", "limits",
                        "wrist_to_tip"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_DOUBLE_EQ(j["d1"].get<double>(), 0.30);
  ASSERT_EQ(j["legs"].size(), 3u);
  EXPECT_EQ(j["legs"][0]["A"].size(), 3u);
  EXPECT_EQ(j["legs"][2]["stroke"].size(), 2u);
  EXPECT_EQ(j["R_BF"].size(), 3u);
  EXPECT_EQ(j["limits"]["t6"].size(), 2u);
}

TEST(RtwinCliTest, GeometryOptionLoadsAnotherGeometry) {
  const RunResult base = RunRtwin("geometry --json");
  nlohmann::json j = nlohmann::json::parse(base.out);
  j["d4"] = 0.31;
  const std::string path = WriteTemp("other_geometry.json", j.dump(1));
  const RunResult r = RunRtwin("geometry --json --geometry " + path);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_DOUBLE_EQ(nlohmann::json::parse(r.out)["d4"].get<double>(), 0.31);
  j["d4"] = "x";
  WriteTemp("bad_geometry.json", j.dump(1));
  const RunResult bad =
      RunRtwin("ik --in x.csv --out y.csv --geometry " + Temp("bad_geometry.json"));
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("field 'd4': expected a number"), std::string::npos) << bad.err;
}

TEST(RtwinCliTest, UrdfPassesCheckUrdf) {
  const std::string urdf = Temp("millirobot.urdf");
  fs::remove(urdf);
  ASSERT_EQ(RunRtwin("geometry --urdf " + urdf).status, 0);
  ASSERT_TRUE(fs::exists(urdf));
  const int raw = std::system(("check_urdf " + urdf + " >/dev/null 2>&1").c_str());
  EXPECT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0) << "check_urdf rejected " << urdf;
}

TEST(RtwinCliTest, IkFkRoundTripThroughCsv) {
  const SlaveGeometry g = ReferenceGeometry();
  std::mt19937_64 rng(31);
  std::ostringstream poses;
  poses << "# poses of E in F, m\nx,y,z,qw,qx,qy,qz\n";
  std::vector<Pose<double>> truth;
  for (int n = 0; n < 200; ++n) {
    const auto c = SampleConfiguration(g, rng);
    truth.push_back(c.fk.X_FE);
    const Eigen::Quaterniond q = QuaternionFromRotation(c.fk.X_FE.R);
    char line[512];
    std::snprintf(line, sizeof line, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n",
                  c.fk.X_FE.p.x(), c.fk.X_FE.p.y(), c.fk.X_FE.p.z(), q.w(), q.x(), q.y(),
                  q.z());
    poses << line;
  }
  poses << "0,0,0.001,1,0,0,0\n";  // wrist above the port: not reachable
  const std::string in = WriteTemp("poses.csv", poses.str());
  const std::string joints = Temp("joints.csv"), back = Temp("poses_back.csv");
  for (const bool exact : {false, true}) {
    const std::string flag = exact ? " --exact" : "";
    RunResult r = RunRtwin("ik --in " + in + " --out " + joints + flag);
    ASSERT_EQ(r.status, 0) << r.err;
    const CsvTable jt = ReadCsv(joints);
    ASSERT_EQ(jt.header.size(), 13u);
    EXPECT_EQ(jt.header[0], "status");
    EXPECT_EQ(jt.header[12], "m6");
    ASSERT_EQ(jt.rows.size(), 201u);
    EXPECT_NE(jt.rows.back().fields[0], "ok");
    r = RunRtwin("fk --in " + joints + " --out " + back + flag);
    ASSERT_EQ(r.status, 0) << r.err;
    const CsvTable pt = ReadCsv(back);
    ASSERT_EQ(pt.rows.size(), 201u);
    for (int n = 0; n < 200; ++n) {
      const CsvRow& row = pt.rows[n];
      ASSERT_EQ(row.fields[0], "ok") << "row " << n;
      const Eigen::Vector3d p(pt.Number(row, 1), pt.Number(row, 2), pt.Number(row, 3));
      const Eigen::Quaterniond q(pt.Number(row, 4), pt.Number(row, 5), pt.Number(row, 6),
                                 pt.Number(row, 7));
      EXPECT_LT((p - truth[n].p).norm(), 1e-9);
      EXPECT_LT(RotationDistance(q.toRotationMatrix(), truth[n].R), 1e-9);
    }
    EXPECT_NE(pt.rows.back().fields[0], "ok");
  }
}

// Each bad input: exit 2, the message pinned, and no output file.
struct BadInput {
  const char* name;
  const char* text;
  const char* message;  // after "rtwin: error: <file>"
  const char* extra = "";
};

class RtwinBadInputTest : public ::testing::TestWithParam<BadInput> {};

TEST_P(RtwinBadInputTest, FailsCleanly) {
  const BadInput& c = GetParam();
  const std::string in = WriteTemp(std::string(c.name) + ".csv", c.text);
  const std::string out = Temp(std::string(c.name) + "_out.csv");
  fs::remove(out);
  const RunResult r = RunRtwin("ik --in " + in + " --out " + out + " " + c.extra);
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "rtwin: error: " + in + c.message + "\n");
  EXPECT_FALSE(fs::exists(out)) << "no half-written output";
  for (const auto& e : fs::directory_iterator(::testing::TempDir())) {
    EXPECT_EQ(e.path().filename().string().find(std::string(c.name) + "_out.csv.tmp"),
              std::string::npos);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, RtwinBadInputTest,
    ::testing::Values(
        BadInput{"malformed", "x,y,z,qw,qx,qy,qz\n0,0,-0.1,1,0,0,0\n0,0,-0.1,1,0\n",
                 ":3:1: expected 7 fields (as the header), found 5"},
        BadInput{"nan", "x,y,z,qw,qx,qy,qz\n0,0,NaN,1,0,0,0\n",
                 ":2:5: column 'z': NaN is not allowed"},
        BadInput{"text", "x,y,z,qw,qx,qy,qz\n0,zero,-0.1,1,0,0,0\n",
                 ":2:3: column 'y': expected a number, got 'zero'"},
        BadInput{"quat", "x,y,z,qw,qx,qy,qz\n0,0,-0.1,1,0,0,0\n0,0,-0.1,1.001,0,0,0\n",
                 ":3:10: column 'qw': quaternion (qw,qx,qy,qz) has norm 1.001, off unit by "
                 "0.001 > 1e-06 (pass --normalize to normalise it)"},
        BadInput{"missing", "x,y,z,qw,qx,qy\n0,0,-0.1,1,0,0\n",
                 ":1: missing column 'qz' (header is 'x,y,z,qw,qx,qy')"},
        BadInput{"zeroquat", "x,y,z,qw,qx,qy,qz\n0,0,-0.1,0,0,0,0\n",
                 ":2:10: column 'qw': quaternion (qw,qx,qy,qz) has norm 0, off unit by 1 > 1e-06",
                 "--normalize"}),
    [](const auto& info) { return std::string(info.param.name); });

TEST(RtwinCliTest, NormalizeAcceptsOffUnitQuaternions) {
  const std::string in = WriteTemp("quat_ok.csv", "x,y,z,qw,qx,qy,qz\n0,0,-0.15,1.001,0,0,0\n");
  const std::string out = Temp("quat_ok_out.csv");
  const RunResult r = RunRtwin("ik --normalize --in " + in + " --out " + out);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(ReadCsv(out).rows.at(0).fields[0], "ok");
}

TEST(RtwinCliTest, MissingFileAndUnwritableOutput) {
  RunResult r = RunRtwin("ik --in /nonexistent/poses.csv --out " + Temp("never.csv"));
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "rtwin: error: /nonexistent/poses.csv: cannot open file: No such file or directory\n");
  EXPECT_FALSE(fs::exists(Temp("never.csv")));
  const std::string in = WriteTemp("one.csv", "x,y,z,qw,qx,qy,qz\n0,0,-0.15,1,0,0,0\n");
  r = RunRtwin("ik --in " + in + " --out /nonexistent/dir/out.csv");
  EXPECT_EQ(r.status, 2);  // the user's target: bad input (the adversarial sweep's "missing parent")
  EXPECT_NE(r.err.find("/nonexistent/dir/out.csv: cannot write"), std::string::npos) << r.err;
}

TEST(RtwinCliTest, FkRejectsBadJoints) {
  const std::string in = WriteTemp("badjoints.csv", "l1,l2,l3,t6,m5,m6\n0.4,0.4,inf,0,0.5,0\n");
  const std::string out = Temp("badjoints_out.csv");
  fs::remove(out);
  const RunResult r = RunRtwin("fk --in " + in + " --out " + out);
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "rtwin: error: " + in + ":2:9: column 'l3': number out of range: 'inf'\n");
  EXPECT_FALSE(fs::exists(out));
}

TEST(RtwinCliTest, DemoPrintsJointRangesOfBothArms) {
  const RunResult r = RunRtwin("demo --duration 2");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* s : {"left", "right", "m5 (deg)", "t6 (deg)", "l1 (mm)", "samples=201"}) {
    EXPECT_NE(r.out.find(s), std::string::npos) << s << "\n" << r.out;
  }
}

// Every command that opens a bundled model takes it from RTWIN_MJCF_DIR.
TEST(RtwinCliTest, EveryModelCommandHonoursRtwinMjcfDir) {
  const std::string env = "RTWIN_MJCF_DIR=/nonexistent/mjcf";
  const std::string out = ::testing::TempDir() + "mjcf_dir_";
  const std::string trial = std::string(RTW_SOURCE_DIR) + "/data/trials/synth_target1_seed1.csv";
  for (const std::string& cmd :
       {std::string("model check"),
        "render --out " + out + "r.png", "workspace --out " + out + "w.png",
        "replay " + trial + " --sim --no-plots --out " + out + "replay",
        "synth-recording --seed 1 --out " + out + "syn"}) {
    const RunResult r = testing::RunRtwin(cmd, env);
    EXPECT_NE(r.status, 0) << cmd;
    EXPECT_NE(r.err.find("/nonexistent/mjcf/"), std::string::npos) << cmd << ": " << r.err;
  }
}

}  // namespace
}  // namespace rtw
