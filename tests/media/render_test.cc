// RenderVideo (media/render.h), the render of `rtwin render` and
// rtwin.render: a short clip with the frames asked for, a still, and bad
// options naming their field before anything is loaded or written.
#include "rtwin/media/render.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "rtwin/src/base/errors.h"
#include "tests/test_support.h"

namespace rtw::media {
namespace {

namespace fs = std::filesystem;

RenderOptions Small(const std::string& out) {
  RenderOptions o;
  o.scene = testing::kMjcf + "scene_bimanual.xml";
  o.width = 64;
  o.height = 48;
  o.fps = 10;
  o.duration = 0.3;
  o.out = out;
  return o;
}

TEST(RenderTest, ClipHasTheFramesAskedFor) {
  const std::string out = testing::TempPath("render_clip.mp4");
  fs::remove(out);
  RenderOptions o = Small(out);
  o.camera = RenderCameraFromWord("both");
  int calls = 0;
  const RenderResult r = RenderVideo(o, [&](int done, int total) {
    EXPECT_EQ(done, ++calls);
    EXPECT_EQ(total, 3);
  });
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(r.frames, 3);
  EXPECT_EQ(r.width, 128 + kRenderPanelWidth);  // two cameras side by side, the panel
  EXPECT_EQ(r.height, 48);
  EXPECT_EQ(r.path, out);
  EXPECT_EQ(r.title, "home pose");
  const std::string probe = out + ".probe";
  const std::string cmd =
      "ffprobe -v error -select_streams v:0 -count_frames -show_entries "
      "stream=nb_read_frames -of csv=p=0 " +
      out + " >" + probe + " 2>/dev/null";
  const int raw = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0) << cmd;
  std::stringstream frames;
  frames << std::ifstream(probe).rdbuf();
  EXPECT_EQ(frames.str(), "3\n");
}

TEST(RenderTest, StillOfOneFrame) {
  const std::string out = testing::TempPath("render_still.png");
  fs::remove(out);
  RenderOptions o = Small(out);
  o.camera = RenderCameraFromWord("overview");
  const RenderResult r = RenderVideo(o);
  EXPECT_EQ(r.frames, 1);
  EXPECT_EQ(r.width, 64 + kRenderPanelWidth);
  EXPECT_GT(fs::file_size(out), 100u);
}

TEST(RenderTest, BadOptionsNameTheirFieldAndWriteNothing) {
  const std::string out = testing::TempPath("render_bad.mp4");
  fs::remove(out);
  RenderOptions o = Small(out);
  o.width = 8;
  RTW_EXPECT_THROWS_MESSAGE(RenderVideo(o), OptionError,
                            R"(^width: must be in \[16, 4096\] \(got 8\)$)");
  o = Small(out);
  o.fps = 0;
  RTW_EXPECT_THROWS_MESSAGE(RenderVideo(o), OptionError, "^fps: ");
  o = Small(out);
  o.duration = 4000;
  RTW_EXPECT_THROWS_MESSAGE(RenderVideo(o), OptionError, "^duration: ");
  o = Small(out);
  o.crf = 52;
  RTW_EXPECT_THROWS_MESSAGE(RenderVideo(o), OptionError, "^crf: ");
  o = Small(out);
  o.threads = 65;
  RTW_EXPECT_THROWS_MESSAGE(RenderVideo(o), OptionError, "^threads: ");
  o = Small(out);
  o.trial = "a";
  RTW_EXPECT_THROWS_MESSAGE(RenderVideo(o), OptionError, "^trial: picks a trial of a replay folder");
  o = Small(testing::TempPath("render_bad.avi"));
  RTW_EXPECT_THROWS_MESSAGE(RenderVideo(o), OptionError, "^out: give a .mp4 or .png file, not '");
  o = Small(out);
  o.replay = "/some/replay";
  o.joints = "/some/joints.csv";
  RTW_EXPECT_THROWS_MESSAGE(RenderVideo(o), OptionError, "^joints: not with a replay folder");
  o = Small(out);
  o.camera = RenderCameraFromWord("endoscope");
  // Named with the scene it is missing from.
  RTW_EXPECT_THROWS_MESSAGE(RenderVideo(o), InputError,
                            "\\.xml: the model has no camera 'endoscope'");
  EXPECT_FALSE(fs::exists(out));
  RTW_EXPECT_THROWS_MESSAGE(ParseQualityWord("best", "--quality"), std::invalid_argument,
                            "^--quality 'best': expected fast or full$");
  EXPECT_EQ(ParseQualityWord("full", "quality"), Quality::kFull);
}

// A replay folder of two trials, as rtwin replay writes one of several
// trials: joints_left.csv with a "# trial: NAME" line before each trial's rows.
std::string TwoTrialFolder() {
  const std::string dir = testing::TempPath("render_two_trials");
  fs::create_directories(dir);
  std::ofstream f(dir + "/joints_left.csv");
  f << "t,status,l1,l2,l3,t1,t2,t3,t4,t5,t6,m4,m5,m6\n";
  for (const char* name : {"first", "second"}) {
    f << "# trial: " << name << "\n";
    const double l = std::string(name) == "first" ? 0.40 : 0.42;
    for (int i = 0; i < 3; ++i) {
      f << 0.1 * i << ",ok," << l << "," << l << ",0.40,0,0,0,0,0,0.1,0.1,0.5,0.2\n";
    }
  }
  return dir;
}

TEST(RenderTest, TrialPicksOneOfAMultiTrialFolder) {
  const std::string dir = TwoTrialFolder();
  RenderOptions o = Small(testing::TempPath("render_trial.png"));
  o.replay = dir;
  RTW_EXPECT_THROWS_MESSAGE(RenderVideo(o), OptionError,
                            "^trial: .*render_two_trials holds 2 trials \\(first, second\\): pick one$");
  o.trial = "third";
  RTW_EXPECT_THROWS_MESSAGE(RenderVideo(o), OptionError,
                            "^trial: 'third' is not a trial of .* \\(it has: first, second\\)$");
  o.trial = "second";
  const RenderResult r = RenderVideo(o);
  EXPECT_EQ(r.title, "replay second");
  EXPECT_EQ(r.frames, 1);
}

TEST(RenderTest, ThreadsGiveTheOneThreadVideo) {
  std::string raw[2];
  for (int threads : {1, 2}) {
    const std::string out = testing::TempPath(fmt::format("render_threads{}.mp4", threads));
    RenderOptions o = Small(out);
    o.camera = RenderCameraFromWord("both");
    o.duration = 0.6;
    o.threads = threads;
    EXPECT_EQ(RenderVideo(o).threads, threads);
    const std::string dump = out + ".rgb";
    const std::string cmd = "ffmpeg -v error -y -i " + out + " -f rawvideo " + dump;
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::stringstream s;
    s << std::ifstream(dump, std::ios::binary).rdbuf();
    raw[threads - 1] = s.str();
  }
  EXPECT_EQ(raw[0].size(), 6u * (128 + kRenderPanelWidth) * 48 * 3 / 2);  // yuv420p
  EXPECT_EQ(raw[0], raw[1]);
}

}  // namespace
}  // namespace rtw::media
