// The output policy of every command (docs/formats.md, "Outputs"), end to
// end: a user's folder given as --out is refused and left as it was; a
// SIGTERM at any point leaves no temporary file or folder and the previous
// result untouched (regressions: teleop design/alpha-curve/kalman wrote into
// any folder; replay replaced a folder whose report.json was a device; a
// signal during teleop run --video or haptics reduce's plots left the
// temporary folder; alpha-curve left an empty --out after an interrupt).
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "tests/test_support.h"

extern char** environ;

namespace rtw {
namespace outpolicy_test {

namespace fs = std::filesystem;
using testing::RunResult;
using testing::RunRtwin;

std::string SourcePath(const std::string& rel) { return std::string(RTW_SOURCE_DIR) + "/" + rel; }

std::string FreshDir(const std::string& name) {
  const std::string dir = testing::TempPath("outpolicy_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string ReadAll(const std::string& path) {
  std::stringstream s;
  s << std::ifstream(path).rdbuf();
  return s.str();
}

std::vector<std::string> Listing(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    out.push_back(e.path().lexically_relative(dir).string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// A user's folder: their files, one of them named report.json.
std::string UserFolder(const std::string& name) {
  const std::string dir = FreshDir(name) + "/mine";
  fs::create_directories(dir);
  std::ofstream(dir + "/report.json") << "{\"mine\": true}\n";
  std::ofstream(dir + "/thesis.tex") << "precious";
  return dir;
}

void ExpectUntouchedUserFolder(const std::string& dir) {
  EXPECT_EQ(Listing(fs::path(dir).parent_path().string()),
            (std::vector<std::string>{"mine", "mine/report.json", "mine/thesis.tex"}));
  EXPECT_EQ(ReadAll(dir + "/report.json"), "{\"mine\": true}\n");
  EXPECT_EQ(ReadAll(dir + "/thesis.tex"), "precious");
}

TEST(OutputPolicyTest, EveryFolderCommandRefusesAUsersFolder) {
  for (const std::string& cmd : std::vector<std::string>
       {"teleop kalman --no-plots", "teleop alpha-curve --points 2 --no-plots",
        "teleop design --arch perr --surface-points 2 --no-plots",
        "teleop run --controller perr --duration 1 --no-plots",
        "teleop compare --controllers perr --samples 10 --trials 1 --duration 1 --no-plots",
        "haptics reduce --mesh 4x2 --no-plots",
        "replay " + SourcePath("data/trials/synth_target1_seed1.csv") + " --no-plots",
        "ports " + SourcePath("data/trials/synth_target1_seed1.csv") +
            " --elevation-deg 20 --azimuth-deg 0 --tilt-deg 0 --tilt-directions 1 --stride 50 "
            "--no-plots"}) {
    SCOPED_TRACE(cmd);
    const std::string dir = UserFolder("user");
    const RunResult r = RunRtwin(cmd + " --out " + dir);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("not an rtwin output set"), std::string::npos) << r.err;
    ExpectUntouchedUserFolder(dir);
  }
}

// A report.json that is a device does not make the folder rtwin's: before,
// replay replaced the folder (and with it the link).
TEST(OutputPolicyTest, ReplayKeepsAFolderWhoseReportIsADevice) {
  const std::string dir = FreshDir("device") + "/out";
  fs::create_directories(dir);
  fs::create_symlink("/dev/null", dir + "/report.json");
  const RunResult r = RunRtwin("replay " + SourcePath("data/trials/synth_target1_seed1.csv") +
                               " --no-plots --out " + dir);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(fs::is_symlink(dir + "/report.json"));
  EXPECT_EQ(Listing(fs::path(dir).parent_path().string()),
            (std::vector<std::string>{"out", "out/report.json"}));
}

// An rtwin folder is replaced whole, plots included: a second run leaves one
// consistent set (here: kalman's JSON and chart, listed in the marker).
TEST(OutputPolicyTest, TeleopKalmanReplacesItsOwnSetWithPlots) {
  const std::string dir = FreshDir("kalman") + "/out";
  ASSERT_EQ(RunRtwin("teleop kalman --out " + dir).status, 0);
  std::ofstream(dir + "/stale.txt") << "from an older run";
  const RunResult r = RunRtwin("teleop kalman --out " + dir);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/stale.txt"));
  EXPECT_TRUE(fs::exists(dir + "/kalman.json"));
  const std::string marker = ReadAll(dir + "/.rtwin-output");
  EXPECT_EQ(marker.rfind("rtwin output set written by: teleop kalman\nfiles: kalman.json", 0), 0u)
      << marker;
  if (fs::exists(dir + "/kalman.png")) {
    EXPECT_NE(marker.find("kalman.png"), std::string::npos);
  }
  EXPECT_EQ(Listing(fs::path(dir).parent_path().string()).front(), "out");
}

// Starts rtwin `args`, waits (polling, generous timeout) until `ready`
// exists with the child's pid in place of {pid}, sends SIGTERM and waits.
// Returns false when `ready` never appeared (the run ended first).
bool TermWhen(const std::vector<std::string>& args, const std::string& ready_pattern) {
  // Through `sh -c exec`: the pid is rtwin's own.
  std::string line = "exec " + std::string(RTW_BINARY_DIR) + "/rtwin";
  for (const std::string& a : args) line += " '" + a + "'";
  char* argv[] = {const_cast<char*>("/bin/sh"), const_cast<char*>("-c"), line.data(), nullptr};
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return false;
  const std::string ready =
      fmt::format(fmt::runtime(ready_pattern), fmt::arg("pid", static_cast<long>(pid)));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  bool seen = false;
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    if (fs::exists(ready)) {
      seen = true;
      break;
    }
    if (waitpid(pid, &status, WNOHANG) == pid) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  kill(pid, SIGTERM);
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM) << status;
  return seen;
}

// The previous result of an earlier run: an rtwin set with a marker.
void PreviousSet(const std::string& dir) {
  fs::create_directories(dir);
  std::ofstream(dir + "/.rtwin-output") << "rtwin output set written by: earlier\nfiles: report.json\n";
  std::ofstream(dir + "/report.json") << "old";
}

void ExpectPreviousSetOnly(const std::string& root) {
  // Give a killed child (ffmpeg, the plot script) the chance to write on,
  // as it did before the fix: nothing may appear.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(Listing(root), (std::vector<std::string>{"out", "out/.rtwin-output", "out/report.json"}));
  EXPECT_EQ(ReadAll(root + "/out/report.json"), "old");
}

TEST(OutputPolicyTest, SigtermDuringTeleopRunVideoLeavesNothing) {
  const std::string root = FreshDir("sig_video");
  PreviousSet(root + "/out");
  ASSERT_TRUE(TermWhen({"teleop", "run", "--controller", "perr", "--duration", "5", "--video",
                        "--width", "64", "--height", "48", "--no-plots", "--out", root + "/out"},
                       root + "/out.tmp-{pid}/video.mp4.tmp-{pid}"));
  ExpectPreviousSetOnly(root);
}

TEST(OutputPolicyTest, SigtermDuringHapticsReducePlotsLeavesNothing) {
  const std::string root = FreshDir("sig_reduce");
  PreviousSet(root + "/out");
  // bode.json is written just before the plot script starts.
  ASSERT_TRUE(TermWhen({"haptics", "reduce", "--mesh", "4x2", "--out", root + "/out"}, root + "/out.tmp-{pid}/bode.json"));
  ExpectPreviousSetOnly(root);
}

// The replay's plots are drawn into the set before it is swapped in: a
// signal while they are drawn leaves the previous set (before, they were drawn
// into the committed folder, beside its new report).
TEST(OutputPolicyTest, SigtermDuringReplayPlotsLeavesThePreviousSet) {
  const std::string root = FreshDir("sig_replay");
  PreviousSet(root + "/out");
  ASSERT_TRUE(TermWhen({"replay", std::string(RTW_SOURCE_DIR) + "/data/trials/synth_target1_seed1.csv", "--out",
                        root + "/out"},
                       root + "/out.tmp-{pid}/hist_left.png"));
  ExpectPreviousSetOnly(root);
}

TEST(OutputPolicyTest, SigtermDuringAlphaCurveLeavesNoEmptyFolder) {
  const std::string root = FreshDir("sig_alpha");
  // Before: --out was created first, and stayed (empty) after the signal.
  ASSERT_TRUE(TermWhen({"teleop", "alpha-curve", "--points", "1001", "--no-plots", "--out",
                        root + "/fresh"},
                       root + "/fresh.tmp-{pid}"));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(Listing(root), std::vector<std::string>{});
}

TEST(OutputPolicyTest, SigtermDuringRenderAndWorkspaceLeavesThePreviousFile) {
  for (const std::vector<std::string>& cmd :
       {std::vector<std::string>{"render", "--width", "64", "--height", "48", "--duration", "60"},
        std::vector<std::string>{"workspace", "--width", "64", "--height", "48", "--duration",
                                 "60", "--samples", "4"}}) {
    SCOPED_TRACE(cmd[0]);
    const std::string root = FreshDir("sig_" + cmd[0]);
    std::ofstream(root + "/out.mp4") << "old";
    std::vector<std::string> args = cmd;
    args.insert(args.end(), {"--out", root + "/out.mp4"});
    ASSERT_TRUE(TermWhen(args, root + "/out.mp4.tmp-{pid}"));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_EQ(Listing(root), std::vector<std::string>{"out.mp4"});
    EXPECT_EQ(ReadAll(root + "/out.mp4"), "old");
  }
}

}  // namespace outpolicy_test
}  // namespace rtw
