// `rtwin teleop ...` end to end: real processes, real files.
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/test_support.h"

namespace rtw {
namespace {

namespace fs = std::filesystem;
using testing::RunResult;

using testing::RunRtwin;

TEST(TeleopCliTest, HelpOnEverySubcommand) {
  for (const char* sub : {"teleop", "teleop evaluate", "teleop design", "teleop alpha-curve", "teleop kalman",
                          "teleop run", "teleop compare"}) {
    const RunResult r = RunRtwin(std::string(sub) + " --help");
    EXPECT_EQ(r.status, 0) << sub;
    EXPECT_NE(r.out.find("--help"), std::string::npos) << sub;
  }
}

TEST(TeleopCliTest, EvaluatePrintsTheDocumentedFields) {
  const RunResult r =
      RunRtwin("teleop evaluate --arch pff --kp 300 --kd 4 --kf 0.5 --alpha 0.4 --json");  // SI: N/m, N s/m
  ASSERT_EQ(r.status, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  for (const char* k : {"nominally_stable", "robust_stability", "tracking", "fidelity_nominal", "fidelity_worst",
                        "feasible", "bounds_check"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  EXPECT_TRUE(j["nominally_stable"].get<bool>());
  EXPECT_DOUBLE_EQ(j["alpha"].get<double>(), 0.4);
  EXPECT_LE(j["fidelity_worst"].get<double>(), j["fidelity_nominal"].get<double>() * 1.5);
  EXPECT_EQ(j["units"], "SI");
  EXPECT_DOUBLE_EQ(j["gains"]["kp"].get<double>(), 300.0);
  EXPECT_NEAR(j["fidelity_worst_K"].get<double>(), 500.0, 1e-9);  // N/m, the fidelity set's stiff end
}

TEST(TeleopCliTest, BadInputExitsTwoAndWritesNothing) {
  const std::string out = testing::TempPath("teleop_bad_out");
  fs::remove_all(out);
  const std::string bad_model = testing::WriteTemp("teleop_cli_bad.json", R"({"weights": {"Wuh": {"factors": [{"num": [1, 0, 0], "den": [1, 1]}]}}})");
  const std::string unknown = testing::WriteTemp("teleop_cli_unknown.json", R"({"slave": {"mass": 1}})");
  struct Case {
    std::string args, expect;
  };
  for (const Case& c : std::vector<Case>{
           {"teleop evaluate --arch perr --kp -1 --kd 0.004 --kf 0.5", "--kp"},
           {"teleop evaluate --arch perr --kp nan --kd 0.004 --kf 0.5", "--kp"},
           {"teleop evaluate --arch perr --kp 0.3 --kf 0.5", "--kd"},
           {"teleop evaluate --arch perr --kp 0.3 --kd 0.004 --kf 0.5 --alpha 0.5", "--alpha"},
           {"teleop evaluate --arch pff --kp 0.3 --kd 0.004 --kf 0.5 --alpha 1.5", "--alpha"},
           {"teleop evaluate --arch pid --kp 0.3 --kd 0.004 --kf 0.5", "--arch"},
           {"teleop design --arch pff --alpha -0.1 --out " + out, "--alpha"},
           {"teleop design --arch perr --model " + bad_model + " --out " + out, "field 'weights.Wuh': improper weight"},
           {"teleop kalman --model " + unknown + " --out " + out, "field 'slave.mass': unknown field"},
           {"teleop alpha-curve --points 1 --out " + out, "--points"},
       }) {
    const RunResult r = RunRtwin(c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
}

TEST(TeleopCliTest, KalmanWritesEightConfigurationsAndAChart) {
  const std::string out = testing::TempPath("teleop_kalman_out");
  fs::remove_all(out);
  const RunResult r = RunRtwin("teleop kalman --out " + out);
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream f(out + "/kalman.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["configs"].size(), 8u);
  for (const auto& [name, c] : j["configs"].items()) {
    EXPECT_EQ(c["diag"].size(), 6u) << name;
    EXPECT_GE(c["norm_mm"].get<double>(), c["slave_norm_mm"].get<double>() * (1 - 1e-12)) << name;
  }
  EXPECT_TRUE(j["configs"].contains("pos+acc+F/pos+acc+F"));
  EXPECT_TRUE(fs::exists(out + "/kalman.png"));
}

TEST(TeleopCliTest, DesignWritesJsonTableAndPlots) {
  const std::string out = testing::TempPath("teleop_design_out");
  fs::remove_all(out);
  const RunResult r = RunRtwin("teleop design --arch kff --surface-points 8 --out " + out);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("Table 4.1 analogue"), std::string::npos);
  std::ifstream f(out + "/design.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  const nlohmann::json& d = j["designs"]["kff"];
  for (const char* k : {"arch", "alpha", "gains", "nominally_stable", "robust_stability", "tracking",
                        "fidelity_nominal", "fidelity_worst", "feasible", "evaluations", "seconds"}) {
    EXPECT_TRUE(d.contains(k)) << k;
  }
  EXPECT_TRUE(d["feasible"].get<bool>());
  EXPECT_LE(d["robust_stability"].get<double>(), 1.0);
  // design.json is SI (and says so): kp ~0.2 N/mm is ~200 N/m.
  EXPECT_EQ(j["units"], "SI");
  EXPECT_EQ(d["units"], "SI");
  EXPECT_NEAR(d["gains"]["kp"].get<double>(), 201.6, 1.0);
  EXPECT_TRUE(fs::exists(out + "/fidelity_surface_kff.png"));
  EXPECT_TRUE(fs::exists(out + "/bode_kff.png"));
}

// ---- teleop run / compare (the palpation experiment) --------------------

TEST(TeleopRunCliTest, BadInputExitsTwoAndWritesNothing) {
  const std::string out = testing::TempPath("teleop_run_bad_out");
  fs::remove_all(out);
  const std::string kff_only = testing::WriteTemp(
      "teleop_gains_kff.json",
      R"({"model": "x", "designs": {"kff": {"arch": "kff", "alpha": 1, "gains": {"kp": 0.2, "kd": 0.003, "kf": 0.7}}}})");
  const std::string one_perr = testing::WriteTemp(
      "teleop_gains_perr.json", R"({"arch": "perr", "alpha": 0, "gains": {"kp": 0.2, "kd": 0.003, "kf": 0.7}})");
  const std::string negative = testing::WriteTemp(
      "teleop_gains_neg.json", R"({"arch": "perr", "alpha": 0, "gains": {"kp": -0.2, "kd": 0.003, "kf": 0.7}})");
  const std::string broken = testing::WriteTemp("teleop_gains_broken.json", "{\"arch\": ");
  struct Case {
    std::string args, expect;
  };
  for (const Case& c : std::vector<Case>{
           {"teleop run --controller pid --out " + out, "--controller"},
           {"teleop run --controller perr --sample 9 --out " + out, "--sample"},
           {"teleop run --controller perr --delay-ms -1 --out " + out, "--delay-ms"},
           {"teleop run --controller perr --delay-ms nan --out " + out, "--delay-ms"},
           {"teleop run --controller perr --loss 1 --out " + out, "--loss"},
           {"teleop run --controller perr --k-hop 5 --out " + out, "--k-hop"},
           {"teleop run --controller perr --gains " + kff_only + " --out " + out, "wrong architecture"},
           {"teleop run --controller kff --gains " + one_perr + " --out " + out, "does not match"},
           {"teleop run --controller perr --gains " + negative + " --out " + out, "gains"},
           {"teleop run --controller perr --gains " + broken + " --out " + out, "teleop_gains_broken.json"},
           {"teleop run --controller perr --gains /nonexistent/g.json --out " + out, "g.json"},
           {"teleop run --controller probe --gains " + one_perr + " --out " + out, "--gains"},
           {"teleop compare --controllers perr,foo --out " + out, "--controllers"},
           {"teleop compare --samples 8,11 --out " + out, "--samples"},
           {"teleop compare --trials 0 --out " + out, "--trials"},
           {"teleop compare --delay-ms -5 --out " + out, "--delay-ms"},
       }) {
    const RunResult r = RunRtwin(c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.args << "\n" << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
}

TEST(TeleopRunCliTest, ShortTrialWritesCsvAndReport) {
  const std::string out = testing::TempPath("teleop_run_out");
  fs::remove_all(out);
  const RunResult r = RunRtwin(
      "teleop run --controller pff --sample 10 --duration 2 --no-plots --seed 3 --out " + out);
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream f(out + "/report.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["controller"], "pff");
  EXPECT_EQ(j["sample_depth_mm"], 10);
  EXPECT_TRUE(j["stable"].get<bool>()) << j.dump(2);
  EXPECT_TRUE(j["complete"].get<bool>()) << j.dump(2);
  EXPECT_NEAR(j["simulated_s"].get<double>(), 2.0, 2e-3);
  for (const char* k : {"free_space_tracking_mm", "force_tracking", "stiffness_N_per_mm", "oscillation_energy_mm2_per_s",
                        "rod_side", "answer", "correct", "gains"}) {
    EXPECT_TRUE(j.contains(k)) << k;
  }
  std::ifstream csv(out + "/trial.csv");
  std::string line;
  int rows = 0;
  bool units = false;
  while (std::getline(csv, line)) {
    if (line.rfind("# units", 0) == 0) units = true;
    if (!line.empty() && line[0] != '#') ++rows;
  }
  EXPECT_TRUE(units);
  EXPECT_EQ(rows, 1 + 2000);  // header + one row per 1 ms period
}

std::string ReadAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// The report without what may differ between two runs of the same trial
// (timings, the provenance: command and time) and the video's own section.
nlohmann::json TrialReport(const std::string& dir) {
  nlohmann::json j = nlohmann::json::parse(ReadAll(dir + "/report.json"));
  for (const char* k : {"wall_s", "cpu_s", "real_time_factor", "video", "provenance"}) j.erase(k);
  return j;
}

// A short trial with --video: video.mp4 in the output set, one frame per
// 1/fps s of the trial at the asked size, frames that change, the
// environment force's (green) arrow in contact and not before it; the trial
// itself (trial.csv, report.json) the same as without the video.
TEST(TeleopRunCliTest, VideoSamplesTheTrialWithForceArrowsAndChangesNothing) {
  const std::string plain = testing::TempPath("teleop_run_plain"), filmed = testing::TempPath("teleop_run_video");
  fs::remove_all(plain);
  fs::remove_all(filmed);
  const std::string args = "teleop run --controller pff --sample 8 --duration 2 --no-plots --seed 4 --out ";
  const RunResult r0 = RunRtwin(args + plain);
  ASSERT_EQ(r0.status, 0) << r0.err;
  const RunResult r1 = RunRtwin(args + filmed + " --video --width 320 --height 240 --fps 10");
  ASSERT_EQ(r1.status, 0) << r1.err;
  EXPECT_FALSE(fs::exists(plain + "/video.mp4"));
  ASSERT_TRUE(fs::exists(filmed + "/video.mp4"));
  EXPECT_EQ(ReadAll(plain + "/trial.csv"), ReadAll(filmed + "/trial.csv")) << "the video changed the trial";
  EXPECT_EQ(TrialReport(plain).dump(), TrialReport(filmed).dump()) << "the video changed the trial";
  const nlohmann::json report = nlohmann::json::parse(ReadAll(filmed + "/report.json"));
  ASSERT_TRUE(report.contains("video")) << report.dump(2);
  EXPECT_EQ(report["video"]["frames"], 20);  // 2 s at 10 fps: t = 0, 0.1, .., 1.9 s
  EXPECT_EQ(report["video"]["camera"], "laparoscope");

  const std::string video = filmed + "/video.mp4";
  const std::string probe = testing::TempPath("teleop_video_probe.json");
  ASSERT_EQ(std::system(("ffprobe -v error -select_streams v:0 -count_frames -show_entries "
                         "stream=codec_name,nb_read_frames,width,height -of json " + video + " >" + probe)
                            .c_str()),
            0);
  const nlohmann::json p = nlohmann::json::parse(ReadAll(probe))["streams"][0];
  EXPECT_EQ(p["codec_name"], "h264");
  EXPECT_EQ(p["nb_read_frames"], "20");
  EXPECT_EQ(p["width"], 320 + 224);  // the view, the side panel
  EXPECT_EQ(p["height"], 240);
  EXPECT_EQ(report["video"]["width"], 320 + 224);

  // The decoded frames, RGB.
  const std::string raw = testing::TempPath("teleop_video_frames.rgb");
  ASSERT_EQ(std::system(("ffmpeg -v error -y -i " + video + " -f rawvideo -pix_fmt rgb24 " + raw).c_str()), 0);
  const std::string bytes = ReadAll(raw);
  const std::size_t frame_bytes = 544 * 240 * 3;
  ASSERT_EQ(bytes.size(), 20 * frame_bytes);
  std::set<std::string> distinct;
  for (int f = 0; f < 20; ++f) distinct.insert(bytes.substr(f * frame_bytes, frame_bytes));
  EXPECT_GE(distinct.size(), 15u) << "the frames do not follow the trial";
  auto green = [&](int f) {
    int n = 0;
    for (std::size_t i = f * frame_bytes; i < (f + 1) * frame_bytes; i += 3) {
      if ((i - f * frame_bytes) / 3 % 544 >= 320) continue;  // the view only, not the panel
      const auto r = static_cast<std::uint8_t>(bytes[i]), g = static_cast<std::uint8_t>(bytes[i + 1]),
                 b = static_cast<std::uint8_t>(bytes[i + 2]);
      n += g > r + 40 && g > b + 40;  // the arrow's green, lit or shaded
    }
    return n;
  };
  // The environment force at each frame's period from trial.csv (t = f/10 s).
  std::vector<double> fe(20, -1.0);
  std::istringstream csv(ReadAll(filmed + "/trial.csv"));
  for (std::string line; std::getline(csv, line);) {
    if (line.empty() || line[0] == '#' || line[0] == 't') continue;
    std::vector<std::string> c;
    std::stringstream ls(line);
    for (std::string v; std::getline(ls, v, ',');) c.push_back(v);
    ASSERT_EQ(c.size(), 21u) << line;
    const int ms = static_cast<int>(std::lround(std::stod(c[0]) * 1000.0));
    if (ms % 100 == 0) fe[ms / 100] = std::hypot(std::stod(c[14]), std::stod(c[15]), std::stod(c[16]));
  }
  int pressed = -1;
  for (int f = 0; f < 20; ++f) {
    ASSERT_GE(fe[f], 0.0) << "no trial.csv row at frame " << f;
    if (pressed < 0 && fe[f] > 0.5) pressed = f;
  }
  ASSERT_GE(pressed, 0) << "the trial never pressed 0.5 N at a frame time";
  EXPECT_LT(fe[0], 0.02);
  EXPECT_EQ(green(0), 0) << "no environment force at the start, no green arrow";
  EXPECT_GT(green(pressed), 40) << "frame " << pressed << ": F_e = " << fe[pressed] << " N, no green arrow";
}

// A video that cannot be made (here: no ffmpeg on the PATH) fails the run
// as `rtwin render` fails (exit 1, the cause), before the trial starts, and
// writes nothing; odd video sizes are bad input (exit 2).
TEST(TeleopRunCliTest, VideoThatCannotBeMadeFailsAndWritesNothing) {
  const std::string out = testing::TempPath("teleop_run_video_fail");
  fs::remove_all(out);
  const std::string no_ffmpeg = "PATH=/nonexistent";
  const RunResult render =
      testing::RunRtwin("render --width 64 --height 48 --duration 0.1 --out " + testing::TempPath("no_ffmpeg.mp4"),
                        no_ffmpeg);
  const RunResult r = testing::RunRtwin(
      "teleop run --controller probe --duration 1 --no-plots --video --width 64 --height 48 --out " + out, no_ffmpeg);
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(r.status, render.status) << r.err << "\n" << render.err;
  EXPECT_NE(r.err.find("cannot start ffmpeg"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("[teleop run]"), std::string::npos) << "the trial started: " << r.err;
  EXPECT_FALSE(fs::exists(out));
  for (const auto& e : fs::directory_iterator(fs::path(out).parent_path())) {
    EXPECT_EQ(e.path().filename().string().find("teleop_run_video_fail"), std::string::npos) << e.path();
  }
  const RunResult odd = RunRtwin(
      "teleop run --controller probe --duration 1 --no-plots --video --width 65 --out " + out);
  EXPECT_EQ(odd.status, 2) << odd.err;
  EXPECT_NE(odd.err.find("--width"), std::string::npos) << odd.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(TeleopRunCliTest, CompareIsReproducible) {
  std::string reports[2];
  for (int k = 0; k < 2; ++k) {
    const std::string out = testing::TempPath("teleop_compare_out" + std::to_string(k));
    fs::remove_all(out);
    const RunResult r = RunRtwin(
        "teleop compare --controllers probe,perr --samples 8,14 --trials 1 --duration 1.5 "
        "--jobs 2 --no-plots --seed 5 --out " +
        out);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("percent correct"), std::string::npos) << r.out;
    std::ifstream f(out + "/report.json");
    const nlohmann::json j = nlohmann::json::parse(f);
    for (const char* c : {"probe", "perr"}) {
      for (const char* d : {"8", "14"}) {
        const auto& s = j["controllers"][c]["samples"][d];
        EXPECT_EQ(s["trials"], 1) << c << d;
        EXPECT_GE(s["percent_correct"].get<double>(), 0.0);
      }
      for (const auto& run : j["controllers"][c]["runs"]) EXPECT_TRUE(run.contains("stable"));
    }
    nlohmann::json runs = {j["controllers"]["probe"]["runs"], j["controllers"]["perr"]["runs"]};
    for (auto& rs : runs) {
      for (auto& run : rs) {
        run.erase("wall_s");
        run.erase("cpu_s");
      }
    }
    reports[k] = runs.dump();
  }
  EXPECT_EQ(reports[0], reports[1]);
}

}  // namespace
}  // namespace rtw
