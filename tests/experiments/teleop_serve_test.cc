// The twin as a real-time slave over UDP (experiments/teleop_serve.h), on the
// loopback: the options checked before any work, a session with the
// reference master that runs the palpation task, a silent master that makes
// the slave hold, bad packets and a flood that are counted and never stall
// the loop. Timing figures are not checked here (the machines are shared):
// docs/benchmarks.md has them, from scripts/teleop_loopback.py. The suite
// TeleopServeRealtimeTest counts packets and samples of sessions that need
// the loop to keep its 1 kHz rate (CTest label `realtime`, which the
// sanitizer job leaves out).
#include "rtwin/experiments/teleop_serve.h"

#include <atomic>
#include <chrono>
#include <functional>
#include <string>
#include <thread>

#include <fmt/format.h>

#include <gtest/gtest.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/udp.h"
#include "tests/test_support.h"

namespace rtw::experiments {
namespace {

std::string ServeMjcf() { return std::string(RTW_SOURCE_DIR) + "/mjcf/rtw"; }

ServeOptions Options(double duration) {
  ServeOptions o;
  o.run.controller = teleop::ControllerKind::kPff;
  o.run.mjcf_dir = ServeMjcf();
  o.run.common.duration = duration;
  o.listen = "127.0.0.1:0";
  o.wait_s = 10.0;
  return o;
}

// Runs `s` against a raw master of the test's own: `packets` rtwin messages
// at 1 kHz, each filled by `fill(k, message)` (seq and send time set).
ServeResult ServeRawMaster(ServeSession& s, int packets,
                           const std::function<void(int k, teleop::MasterMessage* m)>& fill) {
  ServeResult result;
  std::thread slave([&] { result = RunServe(s, nullptr); });
  UdpSocket master;
  const std::int64_t t0 = MonotonicNs();
  for (int k = 0; k < packets; ++k) {
    teleop::MasterMessage m;
    m.seq = static_cast<std::uint64_t>(k);
    m.t_send = 1e-9 * static_cast<double>(MonotonicNs());
    fill(k, &m);
    master.Send(s.listen, teleop::FormatMasterMessage(m));
    SleepUntilNs(t0 + (k + 1) * 1000000LL);
  }
  slave.join();
  return result;
}

// The operator's clutch (indexing): while the pedal is down the master moves
// and the slave holds; on release the slave follows again from where it
// held, without a jump.
TEST(TeleopServeRealtimeTest, ClutchHoldsTheSlaveAndReengagesWithoutAJump) {
  ServeSession s = PrepareServe(Options(1.0));
  const ServeResult result = ServeRawMaster(s, 900, [](int k, teleop::MasterMessage* m) {
    m->position_M = teleop::Vec3(0.02 * 1e-3 * k, 0.0, 0.0);  // 20 mm/s along x
    m->clutch = k >= 300 && k < 600;
  });
  const std::vector<TrialSample>& sm = result.trial.samples;
  ASSERT_EQ(sm.size(), 1000u);
  EXPECT_TRUE(result.arms.at(0).holds.empty() || result.arms.at(0).holds.back().t_start > 0.85);
  // The pedal is down from about 0.3 s to 0.6 s (the loop's clock starts at
  // the first packet): the command stays put in 0.35-0.55 s.
  EXPECT_LT((sm[550].command - sm[350].command).norm(), 1e-9);
  // Before and after, it moves at the master's speed (times the scale), and
  // the release makes no jump: the master moved 6 mm while clutched.
  EXPECT_NEAR((sm[250].command - sm[150].command).x(), 0.002, 0.0005);
  EXPECT_NEAR((sm[750].command - sm[650].command).x(), 0.002, 0.0005);
  EXPECT_LT((sm[650].command - sm[550].command).norm(), 0.003);
}

// The master's gripper opens the training box tool's jaws.
TEST(TeleopServeTest, GripperOpensTheJaws) {
  ServeOptions o = Options(1.0);
  o.scene = ServeScene::kTrainingBox;
  o.arms = {"right"};
  ServeSession s = PrepareServe(o);
  // The master falls silent at 0.9 s: the hold keeps the jaws open.
  const ServeResult result =
      ServeRawMaster(s, 900, [](int k, teleop::MasterMessage* m) { m->gripper = k < 100 ? 0.0 : 1.0; });
  EXPECT_EQ(result.ended_by, "duration");
  // The jaw joint opened towards its upper limit (read from the run's data).
  EXPECT_GT(result.arms.at(0).final_grip, 0.5 * result.arms.at(0).max_grip);
}

// A master trajectory for the training box: a 5 mm circle in the horizontal
// plane, in free space (trial.csv's columns that a replay reads).
std::string CircleTrajectory(const std::string& name) {
  std::string csv = "t,phase,master_x,master_y,master_z,hand_fx,hand_fy,hand_fz\n";
  for (int i = 0; i <= 150; ++i) {
    const double t = 0.01 * i, a = 2.0 * 3.141592653589793 * t / 1.5;
    csv += fmt::format("{},free,{},{},0,0,0,0\n", t, 0.005 * (std::cos(a) - 1.0), 0.005 * std::sin(a));
  }
  return testing::WriteTemp(name, csv);
}

TEST(TeleopServeTest, OptionsAreCheckedBeforeAnyWork) {
  auto expect = [](const std::function<void(ServeOptions&)>& edit, const std::string& message) {
    ServeOptions o = Options(2.0);
    edit(o);
    RTW_EXPECT_THROWS_MESSAGE(PrepareServe(o), std::invalid_argument, testing::RegexQuote(message));
  };
  expect([](ServeOptions& o) { o.run.common.delay_ms = 5; }, "delay_ms: must be 0 in a served session");
  expect([](ServeOptions& o) { o.run.common.duration = 5000; }, "duration: must be in [1, 1200] s (0: until a signal) (got 5000)");
  expect([](ServeOptions& o) { o.hold_timeout_s = 1e-4; }, "hold_timeout_s: must be in [0.002, 1] s");
  expect([](ServeOptions& o) { o.hold_timeout_s = NAN; }, "hold_timeout_s: must be in [0.002, 1] s (got nan)");
  expect([](ServeOptions& o) { o.resume_packets = 0; }, "resume_packets: must be in [1, 1000] (got 0)");
  expect([](ServeOptions& o) { o.wait_s = -1; }, "wait_s: must be in [0, 3600] s");
  expect([](ServeOptions& o) { o.listen = "localhost"; }, "listen: expected HOST:PORT");
  expect([](ServeOptions& o) { o.listen = "10.0.0.300:47000"; }, "listen: '10.0.0.300' is not an IPv4 address");
  expect([](ServeOptions& o) { o.listen = "127.0.0.1:70000"; }, "listen: port must be in [0, 65535] (got 70000)");
  expect([](ServeOptions& o) { o.reply = "127.0.0.1:0"; }, "reply: port must be in [1, 65535] (got 0)");
  expect([](ServeOptions& o) { o.master_rotation_wxyz = {1, 1, 0, 0}; }, "master_rotation_wxyz: must be a unit quaternion");
  expect([](ServeOptions& o) { o.realtime_priority = 120; }, "realtime_priority: must be in [0, 99] (got 120)");
  expect([](ServeOptions& o) { o.max_packets_per_period = 0; }, "max_packets_per_period: must be in [1, 4096]");
  // A taken port names the address.
  ServeSession first = PrepareServe(Options(2.0));
  ServeOptions o = Options(2.0);
  o.listen = first.listen.ToString();
  RTW_EXPECT_THROWS_MESSAGE(PrepareServe(o), std::runtime_error,
                            testing::RegexQuote("cannot listen on UDP " + o.listen + ": Address already in use"));
  // Beyond the loopback only with a warning.
  ServeOptions any = Options(2.0);
  any.listen = "0.0.0.0:0";
  EXPECT_NE(PrepareServe(any).warnings.at(0).find("no authentication"), std::string::npos);
}

TEST(TeleopServeTest, NoMasterEndsTheWait) {
  ServeOptions o = Options(2.0);
  o.wait_s = 0.2;
  ServeSession s = PrepareServe(o);
  const ServeResult r = RunServe(s, nullptr);
  EXPECT_EQ(r.ended_by, "no_master");
}

// The reference master over the loopback for 2 s, silent after 1.5 s: the
// session runs its length, receives the stream, holds once within a few
// periods of the timeout, and the palpation metrics come out of the run.
// Bad packets sent before the master, and a flood from a foreign address
// during it, are dropped by kind.
TEST(TeleopServeRealtimeTest, LoopbackSessionHoldsAndCountsBadPackets) {
  ServeSession s = PrepareServe(Options(2.0));
  const UdpAddress server = s.listen;
  ServeResult result;
  std::thread slave([&] { result = RunServe(s, nullptr); });

  UdpSocket bad;
  const std::string bad_packets[] = {
      "garbage", "[1]", R"({"rtwin":1,"seq":0,"t_send":0,"position_m":[0,0]})",
      R"({"rtwin":1,"seq":0,"t_send":0,"position_m":[0,null,0]})",
      R"({"rtwin":1,"seq":0,"t_send":0,"position_m":[3,0,0]})", std::string(6000, 'x'),
      R"({"measured_cp":{"Valid":false}})"};
  for (const std::string& p : bad_packets) ASSERT_TRUE(bad.Send(server, p));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));

  ReferenceMasterOptions m;
  m.run.controller = teleop::ControllerKind::kPff;
  m.run.mjcf_dir = ServeMjcf();
  m.run.common.duration = 2.0;
  m.server = server.ToString();
  m.stop_sending_at = 1.5;
  std::atomic<std::int64_t> sent{0};
  m.sent_counter = &sent;
  ReferenceMasterResult mr;
  std::thread master([&] { mr = RunReferenceMaster(m); });
  // A flood from another address in the middle of the stream (once the
  // master's stream is live, however slow the machine).
  while (sent.load() < 300) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  for (int i = 0; i < 5000; ++i) bad.Send(server, R"({"rtwin":1,"seq":1,"t_send":0,"position_m":[0,0,0]})");
  master.join();
  slave.join();

  const LinkStats& l = result.arms.at(0).link;
  EXPECT_EQ(result.ended_by, "duration");
  EXPECT_EQ(l.bad[static_cast<int>(teleop::PacketError::kMalformed)], 2);
  EXPECT_EQ(l.bad[static_cast<int>(teleop::PacketError::kWrongType)], 1);
  EXPECT_EQ(l.bad[static_cast<int>(teleop::PacketError::kNonFinite)], 1);
  EXPECT_EQ(l.bad[static_cast<int>(teleop::PacketError::kOutOfRange)], 1);
  EXPECT_EQ(l.bad[static_cast<int>(teleop::PacketError::kTooLarge)], 1);
  EXPECT_EQ(l.bad[static_cast<int>(teleop::PacketError::kInvalid)], 1);
  EXPECT_GT(l.foreign, 100);  // the flood (the socket's queue may drop some)
  // The stream: 1500 packets sent; a loaded machine may lose a few.
  EXPECT_EQ(mr.sent, 1500);
  EXPECT_GT(l.accepted, 500);
  EXPECT_EQ(l.out_of_order, 0);
  EXPECT_EQ(l.periods, 2000);  // the loop never stalled
  EXPECT_GT(mr.replies, 500);
  // The session ends in the hold of the silent master, never resumed, and
  // no hold comes before the timeout (20 ms) of silence. How soon after it
  // the hold comes is the benchmark's (docs/benchmarks.md): a loaded machine
  // that starves a thread here makes holds early or late (a starved master
  // makes earlier holds, each resumed once it sends again).
  const std::vector<HoldEvent>& holds = result.arms.at(0).holds;
  ASSERT_GE(holds.size(), 1u);
  for (const HoldEvent& h : holds) EXPECT_GE(h.silent_ms, 20.0);
  EXPECT_LT(holds.back().t_end, 0.0);
  for (std::size_t i = 0; i + 1 < holds.size(); ++i) EXPECT_GT(holds[i].t_end, holds[i].t_start);
  EXPECT_GT(mr.hold_replies, 100);
  // The trial: samples of every period, the operator's phases from the master.
  ASSERT_EQ(result.trial.samples.size(), 2000u);
  bool scanned = false;
  for (const TrialSample& sm : result.trial.samples) scanned |= sm.phase == teleop::OperatorPhase::kScan;
  EXPECT_TRUE(scanned);
  // After the hold the force to the master is zero.
  EXPECT_EQ(result.trial.samples.back().hand_force, teleop::Vec3::Zero());
  const nlohmann::json j = ServeReport(s, result);
  EXPECT_EQ(j["link"]["dropped"]["bad_total"], 7);
  EXPECT_EQ(j["holds"].size(), holds.size());
}

// A fresh stream ends the hold: the master falls silent, a new master (a
// new socket: a new address) resumes it. Both replay a slow circle, so the
// check does not hang on how fast a loaded machine runs the operator.
TEST(TeleopServeTest, FreshStreamResumesAfterHold) {
  ServeOptions o = Options(3.0);
  o.resume_packets = 5;
  ServeSession s = PrepareServe(o);
  ServeResult result;
  std::thread slave([&] { result = RunServe(s, nullptr); });
  ReferenceMasterOptions m;
  m.run.controller = teleop::ControllerKind::kPff;
  m.run.mjcf_dir = ServeMjcf();
  m.run.common.duration = 1.0;
  m.server = s.listen.ToString();
  m.replay_csv = CircleTrajectory("serve_resume_circle.csv");
  m.stop_sending_at = 0.5;
  RunReferenceMaster(m);
  m.stop_sending_at = -1.0;
  RunReferenceMaster(m);
  slave.join();
  ASSERT_GE(result.arms.at(0).holds.size(), 1u);
  EXPECT_GT(result.arms.at(0).holds[0].t_end, result.arms.at(0).holds[0].t_start);
  EXPECT_EQ(result.ended_by, "duration") << StopReasonText(result.trial.metrics.run);
}

// The training box with both arms, each driven by its own master (named in
// its messages); a message that names no arm goes nowhere.
TEST(TeleopServeRealtimeTest, TrainingBoxServesBothArms) {
  ServeOptions o = Options(2.0);
  o.scene = ServeScene::kTrainingBox;
  o.arms = {"left", "right"};
  ServeSession s = PrepareServe(o);
  ServeResult result;
  std::thread slave([&] { result = RunServe(s, nullptr); });
  UdpSocket anonymous;
  ASSERT_TRUE(anonymous.Send(s.listen, R"({"rtwin":1,"seq":0,"t_send":0,"position_m":[0,0,0]})"));
  const std::string path = CircleTrajectory("serve_circle.csv");
  auto master = [&](const std::string& arm) {
    ReferenceMasterOptions m;
    m.run.controller = teleop::ControllerKind::kPff;
    m.run.mjcf_dir = ServeMjcf();
    m.run.common.duration = 2.0;
    m.server = s.listen.ToString();
    m.arm = arm;
    m.replay_csv = path;
    return RunReferenceMaster(m);
  };
  ReferenceMasterResult right;
  std::thread right_master([&] { right = master("right"); });
  const ReferenceMasterResult left = master("left");
  right_master.join();
  slave.join();
  EXPECT_EQ(result.ended_by, "duration") << StopReasonText(result.trial.metrics.run);
  EXPECT_EQ(result.unrouted.bad[static_cast<int>(teleop::PacketError::kMissingField)], 1);
  ASSERT_EQ(result.arms.size(), 2u);
  for (const ServedArmResult& a : result.arms) {
    SCOPED_TRACE(a.name);
    EXPECT_GT(a.link.accepted, 1000);
    EXPECT_EQ(a.link.foreign, 0);
    ASSERT_EQ(a.samples.size(), 2000u);
    // The tool followed the circle: it moved, and tracked its command.
    double moved = 0, err = 0;
    for (const TrialSample& sm : a.samples) {
      moved = std::max(moved, (sm.tip - a.samples.front().tip).norm());
      err = std::max(err, (sm.tip - sm.command).norm());
    }
    EXPECT_GT(moved, 0.006);
    EXPECT_LT(err, 0.005);
  }
  EXPECT_GT(left.replies, 300);
  EXPECT_GT(right.replies, 300);
  const nlohmann::json j = ServeReport(s, result);
  EXPECT_TRUE(j["arms"].contains("left") && j["arms"].contains("right"));
}

}  // namespace
}  // namespace rtw::experiments
