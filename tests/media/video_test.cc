#include "rtwin/media/video.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_support.h"

namespace rtw::media {
namespace {

namespace fs = std::filesystem;

std::string Shell(const std::string& cmd) {
  // Unique per process and call: CTest runs these tests in parallel.
  static int calls = 0;
  const std::string out = ::testing::TempDir() + "video_test_cmd_" +
                          std::to_string(static_cast<long>(getpid())) + "_" +
                          std::to_string(calls++) + ".txt";
  const int raw = std::system((cmd + " >" + out + " 2>/dev/null").c_str());
  EXPECT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0) << cmd;
  std::stringstream s;
  s << std::ifstream(out).rdbuf();
  return s.str();
}

Image Gradient(int w, int h, int phase) {
  Image img;
  img.width = w;
  img.height = h;
  img.rgb.resize(3 * w * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      auto* p = img.pixel(x, y);
      p[0] = static_cast<std::uint8_t>((x * 4 + phase * 8) & 255);
      p[1] = static_cast<std::uint8_t>(y * 4);
      p[2] = static_cast<std::uint8_t>(128 + phase);
    }
  return img;
}

void WriteVideo(const std::string& path, int frames) {
  VideoWriter v(path, 64, 48, VideoOptions{.fps = 10, .crf = 18, .preset = "veryfast"});
  for (int f = 0; f < frames; ++f) v.AddFrame(Gradient(64, 48, f));
  v.Finish();
}

TEST(VideoTest, Mp4IsValidH264WithTheFramesAndDuration) {
  const std::string path = ::testing::TempDir() + "gradient_" + std::to_string(::getpid()) + ".mp4";
  fs::remove(path);
  WriteVideo(path, 25);
  ASSERT_TRUE(fs::exists(path));
  const nlohmann::json j = nlohmann::json::parse(
      Shell("ffprobe -v error -select_streams v:0 -count_frames -show_entries "
          "stream=codec_name,nb_read_frames,width,height,duration -of json " + path));
  const auto& s = j["streams"][0];
  EXPECT_EQ(s["codec_name"], "h264");
  EXPECT_EQ(s["nb_read_frames"], "25");
  EXPECT_EQ(s["width"], 64);
  EXPECT_NEAR(std::stod(s["duration"].get<std::string>()), 2.5, 1e-6);
}

TEST(VideoTest, SameInputGivesByteIdenticalDecodedFrames) {
  const std::string pid = std::to_string(::getpid());
  const std::string a = ::testing::TempDir() + "run_a_" + pid + ".mp4", b = ::testing::TempDir() + "run_b_" + pid + ".mp4";
  WriteVideo(a, 12);
  WriteVideo(b, 12);
  const auto md5 = [&](const std::string& p) {
    return Shell("ffmpeg -v error -i " + p + " -f framemd5 -");
  };
  const std::string ha = md5(a), hb = md5(b);
  EXPECT_FALSE(ha.empty());
  EXPECT_EQ(ha, hb);
}

TEST(VideoTest, UnfinishedVideoLeavesNothingAndOldFileSurvives) {
  const std::string path = ::testing::TempDir() + "keep_" + std::to_string(::getpid()) + ".mp4";
  const std::string tmp_prefix = fs::path(path).filename().string() + ".tmp";
  WriteVideo(path, 5);
  const auto size = fs::file_size(path);
  {
    VideoWriter v(path, 64, 48);
    v.AddFrame(Gradient(64, 48, 0));
  }  // destroyed without Finish: discarded
  EXPECT_EQ(fs::file_size(path), size) << "the existing output is replaced only when complete";
  for (const auto& e : fs::directory_iterator(::testing::TempDir())) {
    EXPECT_EQ(e.path().filename().string().find(tmp_prefix), std::string::npos);
  }
}

TEST(VideoTest, BadArgumentsAreClearErrors) {
  RTW_EXPECT_THROWS_MESSAGE(VideoWriter(::testing::TempDir() + "odd.mp4", 63, 48), std::invalid_argument,
      "video size 63 x 48: width and height must be even \\(H\\.264, yuv420p\\)");
  RTW_EXPECT_THROWS_MESSAGE(VideoWriter("/nonexistent/dir/out.mp4", 64, 48), std::runtime_error,
                            "cannot write");
  EXPECT_FALSE(fs::exists("/nonexistent/dir/out.mp4"));
}

TEST(VideoTest, NoFfmpegIsAClearErrorAndLeavesNothing) {
  const std::string dir = ::testing::TempDir() + "no_ffmpeg/";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path_env = std::getenv("PATH") ? std::getenv("PATH") : "";
  setenv("PATH", "/nonexistent", 1);
  RTW_EXPECT_THROWS_MESSAGE(VideoWriter(dir + "out.mp4", 64, 48), std::runtime_error,
                            "cannot start ffmpeg");
  setenv("PATH", path_env.c_str(), 1);
  EXPECT_TRUE(fs::is_empty(dir)) << "a temporary file was left";
}

TEST(VideoTest, PngStill) {
  const std::string path = ::testing::TempDir() + "still.png";
  fs::remove(path);
  WritePng(path, Gradient(40, 30, 3));
  const nlohmann::json j = nlohmann::json::parse(
      Shell("ffprobe -v error -show_entries stream=codec_name,width,height -of json " + path));
  EXPECT_EQ(j["streams"][0]["codec_name"], "png");
  EXPECT_EQ(j["streams"][0]["height"], 30);
}

}  // namespace
}  // namespace rtw::media
