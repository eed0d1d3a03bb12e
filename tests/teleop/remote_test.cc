// The teleoperator split over a network (teleop/remote.h): the two halves at
// no delay compute what the in-process Teleoperator computes; every kind of
// bad packet is dropped with its reason and the field; no input throws.
#include "rtwin/teleop/remote.h"

#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "rtwin/teleop/teleoperator.h"

namespace rtw::teleop {
namespace {

const Gains kPffGains{201.339, 3.71247, 0.699795, 0.5};

// A flat elastic surface at z = 0: the force on a tip below it (N).
Vec3 SurfaceForce(const Vec3& tip) {
  return tip.z() < 0.0 ? Vec3(0.0, 0.0, -350.0 * tip.z()) : Vec3::Zero();
}

// The in-process Teleoperator against RemoteMaster + RemoteSlave with the
// slave's reply used in the same period: identical commands and forces
// (within `tolerance`, m).
void ExpectSplitEqualsInProcess(ControllerKind kind, double tolerance) {
  TeleoperatorOptions o;
  o.controller = kind;
  o.gains = kind == ControllerKind::kProbe ? Gains{} : kPffGains;
  const Vec3 neutral(0.0, 0.0, 0.0), tip0(0.01, 0.0, 0.02);
  const ScanPlan plan = MakeScanPlan(tip0, neutral, Vec3::UnitX(), 0.03, +1);
  const std::uint64_t seed = 7;
  Teleoperator in_process(PhantomModel(), o, seed, neutral, tip0, plan);
  RemoteMaster master(PhantomModel(), o, seed, neutral, tip0, plan);
  RemoteSlave slave(PhantomModel(), kind, o.gains, 1e-3, o.bilateral.master.velocity_cutoff_hz);
  ForceSensorModel sensor(o.sensor, MixSeed(seed, 2));
  slave.Reset((tip0 - neutral) / o.scale);
  Vec3 tip_a = tip0, tip_b = tip0;
  double max_diff = 0.0;
  for (int k = 0; k < 6000; ++k) {
    const double t = 1e-3 * k;
    const Vec3 fe_a = SurfaceForce(tip_a), fe_b = SurfaceForce(tip_b);
    const TeleoperatorPeriod& p = in_process.Step(t, tip_a, fe_a);
    MasterMessage packet;
    master.Sense(t, tip_b, &packet);
    slave.Step(packet.position_M, packet.velocity_M, fe_b, sensor.Update(t, fe_b));
    master.Actuate(slave.display_force());
    const Vec3 command_b = neutral + o.scale * slave.command_M();
    max_diff = std::max({max_diff, (p.command_W - command_b).norm(), (p.hand_force - *packet.hand_force).norm() * 1e-3,
                         (in_process.master_position() - master.position()).norm()});
    // The slave tracks its command (a stiff robot).
    tip_a = p.command_W;
    tip_b = command_b;
  }
  EXPECT_LT(max_diff, tolerance) << ControllerName(kind);
  // It moved: the operator scanned and pressed.
  EXPECT_GT((tip_a - tip0).norm(), 0.005);
}

TEST(RemoteTest, SplitAtNoDelayEqualsInProcessPff) { ExpectSplitEqualsInProcess(ControllerKind::kPff, 1e-12); }
TEST(RemoteTest, SplitAtNoDelayEqualsInProcessPerr) { ExpectSplitEqualsInProcess(ControllerKind::kPerr, 1e-12); }
// The probe's command over the network is the position the master sent (its
// encoder, 0.03 mm steps, before the period); in one process it is the
// probe's true position after it: they differ by a quantum and a period's
// motion, never more.
TEST(RemoteTest, SplitAtNoDelayEqualsInProcessProbe) { ExpectSplitEqualsInProcess(ControllerKind::kProbe, 1e-4); }

TEST(RemoteTest, RtwinMessageRoundTrips) {
  MasterMessage m;
  m.seq = 42;
  m.t_send = 12.5;
  m.position_M = Vec3(0.01, -0.02, 0.03);
  m.rotation_M = Eigen::AngleAxisd(0.3, Vec3::UnitZ()).toRotationMatrix();
  m.velocity_M = Vec3(0.1, 0.0, -0.1);
  m.gripper = 0.4;
  m.hand_force = Vec3(0.0, 0.0, -1.0);
  m.phase = OperatorPhase::kScan;
  m.echo_t_reply = 3.25;
  m.echo_held_s = 2e-4;
  const ParsedPacket p = ParseMasterPacket(FormatMasterMessage(m));
  ASSERT_TRUE(p.ok()) << p.detail;
  EXPECT_EQ(*p.message.seq, 42u);
  EXPECT_EQ(p.message.t_send, 12.5);
  EXPECT_EQ(p.message.position_M, m.position_M);
  EXPECT_LT((p.message.rotation_M - m.rotation_M).norm(), 1e-12);
  EXPECT_EQ(*p.message.velocity_M, *m.velocity_M);
  EXPECT_EQ(*p.message.gripper, 0.4);
  EXPECT_EQ(*p.message.phase, OperatorPhase::kScan);
  EXPECT_EQ(*p.message.echo_t_reply, 3.25);
}

// The socket streamer's message as a dVRK console sends it (the example of
// sawIntuitiveResearchKit's share/socket-streamer README, in our own words).
TEST(RemoteTest, DvrkMeasuredCpIsRead) {
  const std::string msg =
      R"({"gripper/measured_js":{"AutomaticTimestamp":true,"Effort":null,"Name":["gripper"],"Position":[0.25],)"
      R"("Timestamp":19.6994,"Valid":true,"Velocity":null},"measured_cp":{"AutomaticTimestamp":false,)"
      R"("MovingFrame":"MTML","Position":{"Rotation":[[0,1,0],[0,0,1],[1,0,0]],)"
      R"("Translation":[-0.001,-0.3645,-0.1288]},"ReferenceFrame":"MTML_base","Timestamp":19.6990,"Valid":true},)"
      R"("measured_js":{"Name":["outer_yaw"],"Position":[0],"Timestamp":19.699,"Valid":true}})";
  const ParsedPacket p = ParseMasterPacket(msg);
  ASSERT_TRUE(p.ok()) << p.detail;
  EXPECT_EQ(p.message.format, MasterFormat::kDvrk);
  EXPECT_FALSE(p.message.seq.has_value());
  EXPECT_EQ(p.message.t_send, 19.6990);
  EXPECT_EQ(p.message.position_M, Vec3(-0.001, -0.3645, -0.1288));
  EXPECT_EQ(p.message.rotation_M(0, 1), 1.0);
  EXPECT_EQ(*p.message.gripper, 0.25);
}

struct BadCase {
  std::string bytes;
  PacketError error;
  std::string field;  // a substring of the detail
};

TEST(RemoteTest, BadPacketsAreDroppedWithTheirReason) {
  const std::string ok_head = R"({"rtwin":1,"seq":1,"t_send":0.5,)";
  const std::string dvrk_rot = R"("Rotation":[[1,0,0],[0,1,0],[0,0,1]])";
  const BadCase cases[] = {
      {std::string(5000, ' '), PacketError::kTooLarge, "5000 bytes"},
      {"not json", PacketError::kMalformed, "not JSON"},
      {"[1,2,3]", PacketError::kMalformed, "not a JSON object"},
      {R"({"hello":1})", PacketError::kMalformed, "neither"},
      {R"({"rtwin":2,"seq":1,"t_send":0,"position_m":[0,0,0]})", PacketError::kOutOfRange, "rtwin"},
      {R"({"rtwin":1,"t_send":0,"position_m":[0,0,0]})", PacketError::kMissingField, "seq: missing"},
      {R"({"rtwin":1,"seq":-3,"t_send":0,"position_m":[0,0,0]})", PacketError::kOutOfRange, "seq"},
      {R"({"rtwin":1,"seq":1.5,"t_send":0,"position_m":[0,0,0]})", PacketError::kWrongType, "seq"},
      {ok_head + R"("position_m":[0,0]})", PacketError::kWrongType, "position_m: expected 3 numbers"},
      {ok_head + R"("position_m":"here"})", PacketError::kWrongType, "position_m"},
      {ok_head + R"("position_m":[0,null,0]})", PacketError::kNonFinite, "position_m[1]"},
      {ok_head + R"("position_m":[0,"a",0]})", PacketError::kWrongType, "position_m[1]"},
      {ok_head + R"("position_m":[2,0,0]})", PacketError::kOutOfRange, "position_m"},
      {ok_head + R"("position_m":[0,0,0],"quaternion_wxyz":[1,1,0,0]})", PacketError::kBadRotation,
       "quaternion_wxyz"},
      {ok_head + R"("position_m":[0,0,0],"velocity_m_per_s":[50,0,0]})", PacketError::kOutOfRange, "velocity"},
      {ok_head + R"("position_m":[0,0,0],"gripper_rad":7})", PacketError::kOutOfRange, "gripper_rad"},
      {ok_head + R"("position_m":[0,0,0],"hand_force_N":[0,0,1000]})", PacketError::kOutOfRange, "hand_force_N"},
      {ok_head + R"("position_m":[0,0,0],"phase":"dance"})", PacketError::kOutOfRange, "phase"},
      {ok_head + R"("position_m":[0,0,0],"echo":{"t_reply":1,"held_s":-1}})", PacketError::kOutOfRange,
       "echo.held_s"},
      {ok_head + R"("position_m":[0,0,0],"echo":{"held_s":0}})", PacketError::kMissingField, "echo.t_reply"},
      {R"({"measured_cp":{"Valid":false}})", PacketError::kInvalid, "Valid"},
      {R"({"measured_cp":{"Position":{"Translation":[0,0,0]},"Timestamp":1}})", PacketError::kMissingField,
       "Rotation"},
      {R"({"measured_cp":{"Position":{"Rotation":[[1,0,0],[0,1,0],[0,0,2]],"Translation":[0,0,0]},"Timestamp":1}})",
       PacketError::kBadRotation, "Rotation"},
      {R"({"measured_cp":{"Position":{)" + dvrk_rot + R"(,"Translation":[0,0,0]}}})", PacketError::kMissingField,
       "Timestamp"},
      {R"({"measured_cp":{"Position":{)" + dvrk_rot + R"(,"Translation":[0,0,5]},"Timestamp":1}})",
       PacketError::kOutOfRange, "Translation"},
  };
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.bytes.substr(0, 120));
    const ParsedPacket p = ParseMasterPacket(c.bytes);
    EXPECT_EQ(p.error, c.error) << PacketErrorName(p.error) << ": " << p.detail;
    EXPECT_NE(p.detail.find(c.field), std::string::npos) << p.detail;
  }
  // A number beyond double: not JSON or not finite, never accepted.
  EXPECT_FALSE(ParseMasterPacket(ok_head + R"("position_m":[1e400,0,0]})").ok());
}

// Mutated messages (bytes flipped, cut, repeated) never throw and are
// either valid or dropped with a reason.
TEST(RemoteTest, MutatedPacketsNeverThrow) {
  MasterMessage m;
  m.seq = 3;
  m.position_M = Vec3(0.01, 0.02, 0.03);
  m.velocity_M = Vec3::Zero();
  m.phase = OperatorPhase::kFree;
  m.echo_t_reply = 1.0;
  const std::string base = FormatMasterMessage(m);
  std::mt19937 rng(5);
  int dropped = 0;
  for (int i = 0; i < 20000; ++i) {
    std::string s = base;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % s.size();
      switch (rng() % 3) {
        case 0: s[at] = static_cast<char>(rng() % 256); break;
        case 1: s.erase(at, 1 + rng() % 8); break;
        default: s.insert(at, s.substr(rng() % s.size(), rng() % 16)); break;
      }
      if (s.empty()) s = "{";
    }
    ParsedPacket p;
    EXPECT_NO_THROW(p = ParseMasterPacket(s));
    if (!p.ok()) {
      ++dropped;
      EXPECT_FALSE(p.detail.empty());
    } else {
      EXPECT_TRUE(p.message.position_M.allFinite());
    }
  }
  EXPECT_GT(dropped, 10000);
}

// A reply with every field set.
SlaveReply SampleReply(std::uint64_t seq) {
  SlaveReply r;
  r.seq = seq;
  r.t_send_echo = 1.5;
  r.t_reply = 2.5;
  r.t = 0.25;
  r.force_M = Vec3(0.1, 0.2, -0.3);
  r.tip_W = Vec3(0.0, 0.1, 0.2);
  return r;
}

TEST(RemoteTest, RepliesRoundTripInBothFormats) {
  const SlaveReply r = SampleReply(9);
  for (MasterFormat f : {MasterFormat::kRtwin, MasterFormat::kDvrk}) {
    const std::string text = FormatSlaveReply(r, f);
    const auto back = ParseSlaveReply(text);
    ASSERT_TRUE(back.has_value()) << text;
    EXPECT_EQ(back->force_M, r.force_M);
    EXPECT_EQ(back->tip_W, r.tip_W);
    EXPECT_EQ(*back->seq, 9u);
    if (f == MasterFormat::kDvrk) {
      EXPECT_NE(text.find(R"("servo_cf":{"Force":[0.1,0.2,-0.3,0.0,0.0,0.0]})"), std::string::npos) << text;
    }
  }
  EXPECT_FALSE(ParseSlaveReply("{\"rtwin\":1}").has_value());
  EXPECT_FALSE(ParseSlaveReply("garbage").has_value());
}

// A reply's seq outside [0, 2^53] is refused as a master's is: a 44-digit
// number is a double, whose conversion to uint64 was undefined (found by
// fuzz_teleop_packet).
TEST(RemoteTest, ReplySeqOutsideTheExactIntegersIsRefused) {
  const std::string good = FormatSlaveReply(SampleReply(1), MasterFormat::kRtwin);
  ASSERT_NE(good.find("\"seq\":1"), std::string::npos) << good;
  auto with_seq = [&](const std::string& seq) {
    std::string t = good;
    t.replace(t.find("\"seq\":1") + 6, 1, seq);
    return t;
  };
  EXPECT_TRUE(ParseSlaveReply(with_seq("9007199254740992")).has_value());  // 2^53
  for (const char* bad : {"77777777777777777777777777777777777777777777", "9007199254740993", "-1", "1.5", "1e300"}) {
    EXPECT_FALSE(ParseSlaveReply(with_seq(bad)).has_value()) << bad;
  }
}

TEST(RemoteTest, HoldStopsTheSlaveAndTheForce) {
  RemoteSlave s(PhantomModel(), ControllerKind::kPff, kPffGains, 1e-3, 150.0);
  s.Reset(Vec3::Zero());
  for (int k = 0; k < 50; ++k) s.Step(Vec3(0.002, 0.0, 0.0), std::nullopt, Vec3::Zero(), Vec3::Zero());
  EXPECT_GT(s.display_force().norm(), 0.0);
  const Vec3 held = s.command_M();
  s.Hold();
  EXPECT_EQ(s.display_force(), Vec3::Zero());
  EXPECT_EQ(s.command_M(), held);
}

}  // namespace
}  // namespace rtw::teleop
