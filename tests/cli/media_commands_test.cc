// rtwin render / workspace end to end.
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_support.h"

namespace rtw {
namespace {

namespace fs = std::filesystem;

int Rtwin(const std::string& args, std::string* err) {
  const testing::RunResult r = testing::RunRtwin(args);
  *err = r.err;
  return r.status;
}

using testing::kMjcf;

TEST(MediaCommandsTest, RenderHomeVideoWithStats) {
  const std::string out = ::testing::TempDir() + "home.mp4", stats = ::testing::TempDir() + "stats.json";
  fs::remove(out);
  std::string err;
  ASSERT_EQ(Rtwin(fmt::format("render --scene {}scene_bimanual.xml --out {} --width 160 "
                              "--height 120 --fps 10 --duration 0.5 --camera both --stats {}",
                              kMjcf, out, stats),
                  &err),
            0)
      << err;
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(stats));
  EXPECT_EQ(j["frames"], 5);
  EXPECT_EQ(j["width"], 320 + 320);  // two cameras side by side, the side panel
  EXPECT_GE(j["threads"].get<int>(), 1);
  EXPECT_EQ(j["height"], 120);
  for (const char* k : {"render_fps", "encode_fps", "total_seconds"}) EXPECT_GT(j[k].get<double>(), 0);
  EXPECT_GT(fs::file_size(out), 1000u);
}

TEST(MediaCommandsTest, RenderAJointTrajectoryToPng) {
  const std::string dir = ::testing::TempDir();
  std::ofstream(dir + "render_joints.csv") << "t,arm,l1,l2,l3,t6,m5,m6,grip\n"
                                              "0,left,0.40,0.40,0.40,0,0.2,0,0\n"
                                              "0.2,left,0.41,0.39,0.40,0.3,0.5,0.2,0.006\n";
  std::string err;
  ASSERT_EQ(Rtwin(fmt::format("render --scene {}scene_bimanual.xml --joints {}render_joints.csv "
                              "--out {}traj.png --width 96 --height 72",
                              kMjcf, dir, dir),
                  &err),
            0)
      << err;
  EXPECT_TRUE(fs::exists(dir + "traj.png"));
  // Another trajectory puts the arm elsewhere: the still must differ.
  std::ofstream(dir + "render_joints2.csv") << "t,arm,l1,l2,l3,t6,m5,m6,grip\n"
                                               "0,left,0.42,0.38,0.40,0.5,0.8,0.4,0\n"
                                               "0.2,left,0.42,0.38,0.40,0.5,0.8,0.4,0\n";
  ASSERT_EQ(Rtwin(fmt::format("render --scene {}scene_bimanual.xml --joints {}render_joints2.csv "
                              "--out {}traj2.png --width 96 --height 72",
                              kMjcf, dir, dir),
                  &err),
            0)
      << err;
  std::stringstream a, b;
  a << std::ifstream(dir + "traj.png", std::ios::binary).rdbuf();
  b << std::ifstream(dir + "traj2.png", std::ios::binary).rdbuf();
  EXPECT_NE(a.str(), b.str());
}

TEST(MediaCommandsTest, RenderRejectsAnUnreachableFirstSampleLikeSim) {
  const std::string dir = ::testing::TempDir();
  std::ofstream(dir + "render_far.csv") << "t,arm,l1,l2,l3,t6,m5,m6,grip\n"
                                           "0,left,5,5,5,0,0.2,0,0\n"
                                           "0.2,left,5,5,5,0,0.2,0,0\n";
  fs::remove(dir + "far.png");
  std::string err;
  EXPECT_EQ(Rtwin(fmt::format("render --scene {}scene_bimanual.xml --joints {}render_far.csv "
                              "--out {}far.png --width 96 --height 72",
                              kMjcf, dir, dir),
                  &err),
            2);
  EXPECT_NE(err.find("first sample is not reachable"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir + "far.png"));
}

TEST(MediaCommandsTest, ReplayVideoIsTitledWithTheTrialName) {
  const std::string dir = ::testing::TempDir() + "title_out_folder";
  fs::remove_all(dir);
  std::string err;
  ASSERT_EQ(Rtwin(fmt::format("replay {}/data/trials/synth_target1_seed1.csv --no-plots --out {}",
                              RTW_SOURCE_DIR, dir),
                  &err),
            0)
      << err;
  const std::string stats = dir + "_stats.json";
  ASSERT_EQ(Rtwin(fmt::format("render --replay {} --out {}/v.mp4 --width 96 --height 72 "
                              "--fps 5 --duration 0.4 --stats {}",
                              dir, dir, stats),
                  &err),
            0)
      << err;
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(stats));
  EXPECT_EQ(j["title"], "replay synth_target1_seed1");
}

TEST(MediaCommandsTest, ErrorsLeaveNoPartialFile) {
  std::string err;
  const std::string out = ::testing::TempDir() + "never.mp4";
  fs::remove(out);
  EXPECT_EQ(Rtwin("render --scene /nonexistent/scene.xml --out " + out, &err), 2);
  EXPECT_NE(err.find("/nonexistent/scene.xml: cannot load MuJoCo model"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(Rtwin(fmt::format("render --scene {}scene_bimanual.xml --width 64 --height 48 "
                              "--duration 0.1 --out /nonexistent/dir/x.mp4",
                              kMjcf),
                  &err),
            2);  // checked before the render: bad input, exit 2
  EXPECT_NE(err.find("cannot write"), std::string::npos) << err;
  EXPECT_EQ(Rtwin("render --out video.avi", &err), 2);
  EXPECT_NE(err.find("give a .mp4 or .png file"), std::string::npos) << err;
}

TEST(MediaCommandsTest, RenderOfAMultiTrialFolderNamesItsTrials) {
  const std::string dir = ::testing::TempDir() + "two_trial_replay";
  fs::remove_all(dir);
  std::string err;
  const std::string other = ::testing::TempDir() + "other_trial.csv";
  fs::copy_file(std::string(RTW_SOURCE_DIR) + "/data/trials/synth_target1_seed1.csv", other,
                fs::copy_options::overwrite_existing);
  ASSERT_EQ(Rtwin(fmt::format("replay {}/data/trials/synth_target1_seed1.csv {} --no-plots --out {}",
                              RTW_SOURCE_DIR, other, dir),
                  &err),
            0)
      << err;
  const std::string out = dir + "/v.png";
  EXPECT_EQ(Rtwin(fmt::format("render --replay {} --out {} --width 96 --height 72", dir, out), &err), 2);
  EXPECT_NE(err.find("--trial: " + dir + " holds 2 trials ("), std::string::npos) << err;
  EXPECT_NE(err.find("synth_target1_seed1"), std::string::npos) << err;
  EXPECT_NE(err.find("other_trial"), std::string::npos) << err;
  EXPECT_NE(err.find("): pick one"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out));
  ASSERT_EQ(Rtwin(fmt::format("render --replay {} --trial other_trial --out {} --width 96 "
                              "--height 72 --duration 1 --quality full --threads 1",
                              dir, out),
                  &err),
            0)
      << err;
  EXPECT_TRUE(fs::exists(out));
}

TEST(MediaCommandsTest, WorkspaceStill) {
  const std::string out = ::testing::TempDir() + "ws.png";
  std::string err;
  ASSERT_EQ(Rtwin(fmt::format("workspace --scene {}scene_bimanual.xml --samples 6 --width 96 "
                              "--height 72 --out {}",
                              kMjcf, out),
                  &err),
            0)
      << err;
  EXPECT_NE(err.find("reachable points"), std::string::npos);
  EXPECT_TRUE(fs::exists(out));
}

}  // namespace
}  // namespace rtw
