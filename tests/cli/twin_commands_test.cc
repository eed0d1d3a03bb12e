// rtwin model / sim end to end.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtwin/src/base/csv.h"
#include "tests/test_support.h"

namespace rtw {
namespace {

using testing::RunResult;
using testing::RunRtwin;

using testing::kMjcf;

TEST(TwinCommandsTest, ModelCheckReportsSizesAndAClosedLoopAtHome) {
  const RunResult r = RunRtwin("model check");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["nflex"], 1);
  EXPECT_GE(j["nflexvert"].get<int>(), 500);
  EXPECT_EQ(j["nu"], 14);
  EXPECT_LT(j["max_equality_residual_home"].get<double>(), 1e-12);
  for (const char* k : {"nq", "nv", "neq"}) EXPECT_GT(j[k].get<int>(), 0) << k;
}

TEST(TwinCommandsTest, ModelQposPlacesOneArm) {
  const RunResult r =
      RunRtwin("model qpos --arm right --joints 0.40,0.41,0.39,0.3,0.5,0.2 --scene " + kMjcf +
               "scene_bimanual.xml");
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json q = nlohmann::json::parse(r.out);
  const RunResult c = RunRtwin("model check --scene " + kMjcf + "scene_bimanual.xml");
  EXPECT_EQ(static_cast<int>(q.size()), nlohmann::json::parse(c.out)["nq"].get<int>());
  const RunResult bad = RunRtwin("model qpos --arm right --joints 0.4,0.4");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("expected 6 values"), std::string::npos) << bad.err;
  const RunResult far = RunRtwin("model qpos --arm left --joints 0.1,0.9,0.1,0,0.5,0");
  EXPECT_EQ(far.status, 2);
  EXPECT_NE(far.err.find("not reachable"), std::string::npos) << far.err;
}

TEST(TwinCommandsTest, SimFollowsATrajectoryAndReportsTheHeartbeat) {
  const std::string dir = ::testing::TempDir();
  const std::string in = dir + "sim_joints.csv", out = dir + "sim_state.csv";
  std::ofstream(in) << "t,arm,l1,l2,l3,t6,m5,m6,grip\n"
                       "0,left,0.400,0.400,0.400,0,0.2,0,0\n"
                       "0.3,left,0.405,0.398,0.402,0.2,0.4,0.1,0.004\n";
  std::filesystem::remove(out);
  RunResult r = RunRtwin("sim --scene " + kMjcf + "scene_bimanual.xml --joints " + in + " --out " +
                         out + " --duration 0.5 --stop-heartbeat 0.4");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("heartbeat lost: power cut at t = 0.4"), std::string::npos) << r.err;
  const CsvTable t = ReadCsv(out);
  ASSERT_EQ(t.rows.size(), 1000u);  // 500 steps x 2 arms
  const int hb = t.RequireColumn("heartbeat"), eq = t.RequireColumn("eq_residual");
  EXPECT_EQ(t.rows.front().fields[hb], "ok");
  EXPECT_EQ(t.rows.back().fields[hb], "lost");
  for (const CsvRow& row : t.rows) EXPECT_LT(t.Number(row, eq), 1e-4);
  // Bad input: time going backwards, named by line and column.
  std::ofstream(in) << "t,arm,l1,l2,l3,t6,m5,m6,grip\n0.2,left,0.4,0.4,0.4,0,0.2,0,0\n"
                       "0.1,left,0.4,0.4,0.4,0,0.2,0,0\n";
  std::filesystem::remove(out);
  r = RunRtwin("sim --joints " + in + " --out " + out);
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "rtwin: error: " + in +
                       ":3:1: column 't': time 0.1 does not increase (previous sample of this "
                       "arm: 0.2)\n");
  EXPECT_FALSE(std::filesystem::exists(out));
}

// Power-cut time printed by `rtwin sim` (s), or -1.
double CutTime(const std::string& err) {
  const std::string key = "power cut at t = ";
  const std::size_t at = err.find(key);
  return at == std::string::npos ? -1 : std::stod(err.substr(at + key.size()));
}

// --watchdog-timeout counts whole control periods: 3 ms trips exactly 7
// periods before 10 ms; a timeout that is not a whole number of periods is
// refused (exit 2, nothing written).
TEST(TwinCommandsTest, SimWatchdogTimeoutInWholePeriods) {
  const std::string dir = ::testing::TempDir();
  const std::string in = dir + "wd_joints.csv", out = dir + "wd_state.csv";
  std::ofstream(in) << "t,arm,l1,l2,l3,t6,m5,m6,grip\n0,left,0.400,0.400,0.400,0,0.2,0,0\n";
  const std::string base = "sim --scene " + kMjcf + "scene_bimanual.xml --joints " + in +
                           " --out " + out + " --duration 0.3 --stop-heartbeat 0.2";
  const RunResult a = RunRtwin(base + " --watchdog-timeout 0.003");
  const RunResult b = RunRtwin(base + " --watchdog-timeout 0.010");
  ASSERT_EQ(a.status, 0) << a.err;
  ASSERT_EQ(b.status, 0) << b.err;
  const double ta = CutTime(a.err), tb = CutTime(b.err);
  ASSERT_GT(ta, 0.2) << a.err;
  EXPECT_NEAR(tb - ta, 0.007, 1e-6);
  EXPECT_LE(ta, 0.2 + 0.003 + 0.0015);
  std::filesystem::remove(out);
  const RunResult bad = RunRtwin(base + " --watchdog-timeout 0.0025");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("not a whole number of control periods"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

// A fault mid-run (here a scene that goes unstable after ~0.19 s) stops sim
// with the time and the cause, exit 3, and keeps the rows up to the fault,
// marked incomplete on the first line; no temporary file stays.
TEST(TwinCommandsTest, SimFaultKeepsThePartialOutputMarkedIncomplete) {
  const std::string dir = ::testing::TempDir() + "sim_fault";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string scene = testing::WriteUnstableScene(dir);
  const std::string in = dir + "/joints.csv", out = dir + "/state.csv";
  std::ofstream(in) << "t,arm,l1,l2,l3,t6,m5,m6,grip\n"
                       "0,left,0.400,0.400,0.400,0,0.2,0,0\n"
                       "0.5,left,0.405,0.398,0.402,0.2,0.4,0.1,0.004\n";
  const RunResult r =
      RunRtwin("sim --scene " + scene + " --joints " + in + " --out " + out + " --duration 0.5");
  EXPECT_EQ(r.status, 3) << r.err;
  const std::string key = "rtwin: simulation stopped at t = ";
  const std::size_t at = r.err.find(key);
  ASSERT_NE(at, std::string::npos) << r.err;
  const double t_fault = std::stod(r.err.substr(at + key.size()));
  EXPECT_GT(t_fault, 0.1) << r.err;
  EXPECT_LT(t_fault, 0.3) << r.err;
  EXPECT_NE(r.err.find("joint 'unstable_probe'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("marked incomplete"), std::string::npos) << r.err;
  ASSERT_TRUE(std::filesystem::exists(out));
  std::string first;
  std::ifstream file(out);
  std::getline(file, first);
  EXPECT_EQ(first.rfind(fmt::format("# incomplete: simulation stopped at t = {:.4f} s: unstable "
                                    "dof ",
                                    t_fault),
                        0),
            0u)
      << first;
  const CsvTable t = ReadCsv(out);
  // Two arms per completed step, every step before the fault.
  const int steps = static_cast<int>(std::lround(t_fault / 0.001)) - 1;
  ASSERT_EQ(t.rows.size(), 2u * steps);
  EXPECT_NEAR(t.Number(t.rows.back(), 0), t_fault - 0.001, 1e-9);
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  }
}

// model indent: the curve, the table against the bonded layer (within
// x0.6-1.6 at 1 and 2 mm), the material from the MJCF; bad options exit 2.
TEST(TwinCommandsTest, ModelIndentMeasuresTheTissue) {
  const std::string dir = ::testing::TempDir() + "indent_out";
  std::filesystem::remove_all(dir);
  const RunResult r =
      RunRtwin("model indent --max-depth 0.002 --speed 0.004 --no-plot --out " + dir);
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream f(dir + "/indentation.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_DOUBLE_EQ(j["young_modulus"].get<double>(), 6.0e4);
  EXPECT_NEAR(j["thickness"].get<double>(), 0.010, 1e-4);
  int checked = 0;
  for (const auto& row : j["table"]) {
    const double depth = row["depth"].get<double>();
    if (std::abs(depth - 0.001) < 1e-9 || std::abs(depth - 0.002) < 1e-9) {
      EXPECT_GT(row["ratio"].get<double>(), 0.6) << depth;
      EXPECT_LT(row["ratio"].get<double>(), 1.6) << depth;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 2);
  EXPECT_TRUE(j["monotone"].get<bool>());
  const CsvTable t = ReadCsv(dir + "/indentation.csv");
  EXPECT_GT(t.rows.size(), 50u);
  t.RequireColumn("bonded_layer_N");
  const RunResult bad = RunRtwin("model indent --radius 0.5 --out " + dir);
  EXPECT_EQ(bad.status, 2) << bad.err;
}

// The palpation gel (flex gel, site gel_top) at a point over the rod; --at
// out of range or with one value exits 2 and writes nothing.
TEST(TwinCommandsTest, ModelIndentOnThePalpationGel) {
  const std::string dir = ::testing::TempDir() + "indent_gel_out";
  std::filesystem::remove_all(dir);
  const std::string scene = kMjcf + "scene_palpation_8.xml";
  const RunResult r = RunRtwin("model indent --scene " + scene +
                               " --radius 0.01 --at -0.03,0 --speed 0.01 --no-plot --out " + dir);
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream f(dir + "/indentation.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_NEAR(j["thickness"].get<double>(), 0.018, 1e-6);
  EXPECT_TRUE(j["monotone"].get<bool>());
  EXPECT_GT(j["table"].back()["force"].get<double>(), 0.5);
  for (const char* at : {"0.07,0", "0.01"}) {
    const std::string bad_dir = dir + "_bad";
    const RunResult bad =
        RunRtwin("model indent --scene " + scene + " --at " + at + " --out " + bad_dir);
    EXPECT_EQ(bad.status, 2) << at << ": " << bad.err;
    EXPECT_FALSE(std::filesystem::exists(bad_dir)) << at;
  }
}

}  // namespace
}  // namespace rtw
