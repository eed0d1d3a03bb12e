// Every option bounded and named: values that would be read as something else
// (an empty value as 0, nan, a negative or overflowing seed wrapped) and
// counts that would take unbounded time or memory are exit status 2 with a
// message naming the flag, before any work (each case here fails in well under
// a second; none allocates).
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/test_support.h"

namespace rtw {
namespace {

namespace fs = std::filesystem;
using testing::RunResult;
using testing::RunRtwin;

struct Case {
  std::string args, expect;  // expect: a substring of stderr
};

void ExpectExitTwo(const std::vector<Case>& cases, const std::string& out) {
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    fs::remove_all(out);
    const RunResult r = RunRtwin(c.args);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << "an output was made";
  }
}

TEST(BoundsCliTest, NumericValuesAreNumbers) {
  const std::string out = testing::TempPath("bounds_numeric_out");
  ExpectExitTwo(
      {
          {"teleop evaluate --arch perr --kp '' --kd 4 --kf 0.5", "--kp: must not be empty"},
          {"teleop evaluate --arch pff --kp 300 --kd 4 --kf 0.5 --alpha nan",
           "--alpha: must be a finite number (got 'nan')"},
          {"teleop design --alpha nan --no-plots --out " + out, "--alpha: must be a finite number (got 'nan')"},
          {"teleop evaluate --arch perr --kp inf --kd 4 --kf 0.5", "--kp: must be a finite number (got 'inf')"},
          {"teleop evaluate --arch perr --kp 1e400 --kd 4 --kf 0.5", "--kp: must be a finite number (got '1e400')"},
          {"haptics reduce --tol nan --no-plots --out " + out, "--tol: must be in (0, 1] (got nan)"},
          {"teleop run --controller perr --seed -1 --out " + out, "--seed: must be >= 0 (got '-1')"},
          {"teleop run --controller perr --seed 99999999999999999999 --out " + out,
           "--seed: integer out of range (got '99999999999999999999')"},
          {"teleop alpha-curve --points '' --out " + out, "--points: must not be empty"},
          {"teleop alpha-curve --points 1.5 --out " + out, "--points: must be a decimal integer (got '1.5')"},
      },
      out);
}

TEST(BoundsCliTest, CountsThatDriveWorkOrMemoryAreBounded) {
  const std::string out = testing::TempPath("bounds_counts_out");
  ExpectExitTwo(
      {
          {"teleop alpha-curve --threads 100000 --no-plots --out " + out,
           "--threads: must be in [0, 256], 0: all cores (got 100000)"},
          {"teleop alpha-curve --points 100000 --no-plots --out " + out, "--points: must be in [2, 1001] (got 100000)"},
          {"teleop evaluate --arch perr --kp 1e300 --kd 4 --kf 0.5", "--kp: must be in [0, 1e+09] (got 1e+300)"},
          {"haptics paradigms --haptic-rate 1e9 --no-plots --out " + out,
           "--haptic-rate: must be in (0, 10000] Hz (got 1e+09)"},
          {"haptics paradigms --haptic-rate 10000 --duration 1000 --no-plots --out " + out,
           "--duration: duration x haptic rate must be at most 1e+06 samples"},
          {"haptics reduce --mesh 60x60 --no-plots --out " + out,
           "--mesh: NX x NY must be at most 576 elements, 24x24 (got 60x60)"},
          {"haptics multirate --duration 1e6 --no-plots --out " + out,
           "--duration: must be at most 600 s and duration x haptic rate at most 1e6 samples"},
          {"haptics multirate --depth 1 --amplitude 0.002 --no-plots --out " + out,
           "--depth: depth + amplitude must stay below 80% of the slab's height, 0.1 m"},
          // The haptics libraries' fields (model_rate_hz, slab: width_m) are
          // printed as the flags that set them.
          {"haptics paradigms --haptic-rate 100 --model-rate 500 --no-plots --out " + out,
           "rtwin: error: --model-rate: must be in (0, haptic rate]"},
          {"haptics paradigms --offset 0.03 --amplitude 0.009 --no-plots --out " + out, "rtwin: error: --offset: "},
          {"haptics reduce --width 0 --no-plots --out " + out, "rtwin: error: --width: must be in [0.001, 1] m (got 0)"},
          {"haptics local --damping-time -1 --no-plots --out " + out, "rtwin: error: --damping-time: must be in [0, 1] s (got -1)"},
          {"haptics reduce --young -1 --no-plots --out " + out, "rtwin: error: --young: must be > 0 Pa"},
          {"haptics multirate --frequency 0 --no-plots --out " + out, "rtwin: error: --frequency: must be > 0"},
          {"haptics multirate --tangential 1 --no-plots --out " + out, "rtwin: error: --tangential: must be in"},
          {"haptics multirate --depth 0.001 --amplitude 0.002 --no-plots --out " + out,
           "rtwin: error: --amplitude: the indentation must keep contact"},
      },
      out);
}

TEST(BoundsCliTest, ModelFileWeightsAreBounded) {
  const std::string out = testing::TempPath("bounds_model_out");
  std::string factors;
  for (int i = 0; i < 1000; ++i) factors += std::string(i ? "," : "") + R"({"num": [1], "den": [1]})";
  const std::string model =
      testing::WriteTemp("bounds_factors.json", R"({"weights": {"Ws": {"factors": [)" + factors + "]}}}");
  ExpectExitTwo({{"teleop evaluate --arch perr --kp 300 --kd 4 --kf 0.5 --model " + model,
                  model + ": field 'weights.Ws.factors': at most 64 factors (got 1000)"}},
                out);
}

// The served session's options: each checked before the socket opens or a
// scene loads.
TEST(BoundsCliTest, ServeAndMasterOptionsAreBounded) {
  const std::string out = testing::TempPath("bounds_serve_out");
  const std::string serve = "teleop serve --controller pff --no-plots --out " + out + " ";
  ExpectExitTwo(
      {
          {serve + "--hold-timeout 1", "--hold-timeout: must be in [2, 1000] ms"},
          {serve + "--hold-timeout nan", "--hold-timeout: must be a finite number (got 'nan')"},
          {serve + "--duration 5000", "--duration: must be in [1, 1200] s (0: until a signal) (got 5000)"},
          {serve + "--listen nowhere", "--listen: expected HOST:PORT"},
          {serve + "--listen 127.0.0.1:99999", "--listen: port must be in [0, 65535] (got 99999)"},
          {serve + "--reply 1.2.3:5", "--reply: '1.2.3' is not an IPv4 address"},
          {serve + "--resume-packets 0", "--resume-packets: must be in [1, 1000] (got 0)"},
          {serve + "--wait -1", "--wait: must be in [0, 3600] s"},
          {serve + "--master-rotation 1,1,0,0", "--master-rotation: must be a unit quaternion"},
          {serve + "--realtime-priority 100", "--realtime-priority: must be in [0, 99] (got 100)"},
          {serve + "--max-packet-bytes 10", "--max-packet-bytes: must be in [64, 65000] (got 10)"},
          {serve + "--scene kitchen", "--scene: palpation or box (got 'kitchen')"},
          {serve + "--scene box --arms left,left", "--arms: 'left' given twice"},
          {serve + "--scene box --arms middle", "--arms: 'middle': left or right"},
          {"teleop master --controller pff --arm middle", "--arm: left or right (got 'middle')"},
          {"teleop master --controller pff --rate 5", "--rate: must be in [10, 10000] Hz (got 5)"},
          {"teleop master --controller pff --server 127.0.0.1", "--server: expected HOST:PORT"},
          {"teleop master --controller pff --duration 0.5", "--duration: must be in [1, 1200] s (got 0.5)"},
          {"teleop master --controller pff --replay /nonexistent/trial.csv", "/nonexistent/trial.csv"},
      },
      out);
}

}  // namespace
}  // namespace rtw
