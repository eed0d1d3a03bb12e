// The teleoperator split over a network (docs/teleop_serve.md): the master's
// messages (rtwin's own JSON and the dVRK socket streamer's measured_cp), the
// slave's reply, and the two halves of teleop/bilateral.h's Bilateral that run
// on either side of the link:
//   RemoteSlave  (rtwin teleop serve): the slave axis and both control laws
//                of PERR / KFF / P+FF (the slave's F_sc and the force the
//                master displays, F_mc) from the master's received position;
//   RemoteMaster (the reference master, python -m rtwin.master): the operator
//                and the Phantom, displaying the received F_mc.
// With no delay between them the pair computes what Bilateral computes in one
// process (tests/teleop/remote_test.cc). Pure: no sockets, no MuJoCo.
//
// SI (m, N, s, rad). Positions and forces are in the master frame M, whose
// axes are the slave world's (z up) unless the server is given the master's
// rotation; its origin is wherever the device has it (the server's clutch
// engages on the first packet of a stream, mapping that position to the
// slave's command: no jump).
#ifndef RTW_TELEOP_REMOTE_H_
#define RTW_TELEOP_REMOTE_H_

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Dense>

#include "rtwin/teleop/bilateral.h"
#include "rtwin/teleop/model.h"
#include "rtwin/teleop/teleoperator.h"

namespace rtw::teleop {

enum class MasterFormat { kRtwin, kDvrk };
const char* MasterFormatName(MasterFormat f);  // "rtwin", "dvrk"

// One master message, decoded (m, m/s, rad, N, s).
struct MasterMessage {
  MasterFormat format = MasterFormat::kRtwin;
  // rtwin: the sender's sequence number; dVRK: none (ordered by t_send).
  std::optional<std::uint64_t> seq;
  double t_send = 0;  // s, the sender's clock (any epoch; only differences are used)
  Vec3 position_M = Vec3::Zero();
  Eigen::Matrix3d rotation_M = Eigen::Matrix3d::Identity();
  std::optional<Vec3> velocity_M;   // m/s; the server estimates it when absent
  std::optional<double> gripper;    // rad
  std::optional<Vec3> hand_force;   // N, F_h on the device (a simulated master knows it)
  std::optional<OperatorPhase> phase;  // the operator's phase (a simulated master knows it)
  // The clutch pedal (indexing): pressed, the slave holds and the master
  // moves freely; released, the clutch engages where both are (no jump).
  bool clutch = false;
  // The slave arm it drives: "left", "right", or empty (the session's only
  // arm). rtwin: "arm"; dVRK: MovingFrame MTML -> left, MTMR -> right.
  std::string arm;
  // The echo of the newest reply the master had: its t_reply (the server's
  // clock, s) and how long the master held it before sending this (s), for
  // the round trip without synchronised clocks.
  std::optional<double> echo_t_reply;
  double echo_held_s = 0;
};

// Why a packet was dropped.
enum class PacketError {
  kNone,
  kTooLarge,      // over PacketLimits::max_bytes
  kMalformed,     // not JSON, not an object, neither format
  kMissingField,  // a required field absent
  kWrongType,     // a field of the wrong type or size (a 2-vector for a position)
  kNonFinite,     // NaN or inf
  kOutOfRange,    // beyond the limits (position, speed, gripper, force, seq)
  kBadRotation,   // not a rotation (not orthonormal, det != 1, quaternion not unit)
  kInvalid,       // the dVRK marked it Valid: false
};
const char* PacketErrorName(PacketError e);  // "too_large", "malformed", ...
inline constexpr int kPacketErrorCount = 9;

// What a packet may hold; every bound is checked (docs/teleop_serve.md).
struct PacketLimits {
  std::size_t max_bytes = 4096;
  double max_position = 1.0;    // m, |p_M|
  double max_speed = 10.0;      // m/s, |v_M|
  double max_gripper = 3.1416;  // rad, |gripper|
  double max_force = 100.0;     // N, |F_h|
  double rotation_tolerance = 1e-3;  // |R^T R - I|, |det R - 1|, ||q| - 1|
};

struct ParsedPacket {
  PacketError error = PacketError::kNone;
  std::string detail;  // names the field: "position_m: expected 3 numbers"
  MasterMessage message;
  bool ok() const { return error == PacketError::kNone; }
};

// Decodes one datagram: an object with "rtwin": 1 (rtwin's message) or with
// "measured_cp" (the dVRK socket streamer). Never throws on bad bytes.
ParsedPacket ParseMasterPacket(std::string_view bytes, const PacketLimits& limits = {});

// rtwin's master message (what the reference master sends).
std::string FormatMasterMessage(const MasterMessage& m);

// The slave's reply to the newest packet it used.
struct SlaveReply {
  std::optional<std::uint64_t> seq;  // the packet it answers (rtwin), none (dVRK)
  double t_send_echo = 0;  // that packet's t_send (the master's clock)
  double t_reply = 0;      // s, the server's clock, when sent
  double t = 0;            // s, the simulation's time
  Vec3 force_M = Vec3::Zero();  // N, for the master to display (zero in a hold)
  Vec3 tip_W = Vec3::Zero();    // m, the slave's measured tip (world)
  bool hold = false;            // the slave holds (no fresh master stream)
  bool clutched = false;        // the operator's clutch is pressed (the slave holds)
};
// JSON of the reply in the format of the master: rtwin's object, or for the
// dVRK {"servo_cf": {"Force": [fx, fy, fz, 0, 0, 0]}, "rtwin": {...}}.
std::string FormatSlaveReply(const SlaveReply& r, MasterFormat format);
// Decodes rtwin's reply (either format); nullopt when it is not one.
std::optional<SlaveReply> ParseSlaveReply(std::string_view bytes);

// The slave half: per period, from the master's received position (and
// velocity), the slave axis of Bilateral (its position is the Cartesian
// command) and the force the master displays:
//   F_sc = C (x_m - x_s),  F_mc = K_f [ -(1 - a) C (x_m - x_s) + a F_e^ ],
// C = K_p + K_d s, as Bilateral with the channel's packets replaced by the
// network's. kProbe: the command is x_m and the master displays F_e itself.
class RemoteSlave {
 public:
  // period s; velocity_cutoff_hz: the low-pass of the backward difference
  // that estimates the master's velocity when its packet has none.
  RemoteSlave(const Model& m, ControllerKind kind, const Gains& gains, double period, double velocity_cutoff_hz);
  // Master and slave at rest at x_M (a new stream's first position).
  void Reset(const Vec3& x_M);
  // One period: the newest master position (and velocity, when sent), the
  // true contact force F_e and the sensor's reading of it (N).
  void Step(const Vec3& x_m, const std::optional<Vec3>& v_m, const Vec3& env_force, const Vec3& sensed_force);
  // Holds: the slave axis stops where it is, nothing is displayed.
  void Hold();
  const Vec3& command_M() const { return kind_ == ControllerKind::kProbe ? x_m_ : slave_.position(); }
  const Vec3& display_force() const { return f_mc_; }
  const Vec3& master_position() const { return x_m_; }
  ControllerKind kind() const { return kind_; }

 private:
  ControllerKind kind_;
  Gains gains_;
  ImpedanceAxes slave_;
  double filter_a_, period_;
  Vec3 x_m_ = Vec3::Zero(), v_est_ = Vec3::Zero(), f_mc_ = Vec3::Zero();
};

// The master half, as the simulated operator and Phantom of the palpation
// study: per period the operator's intent from the felt force and the seen
// slave tip, the device stepped with the received F_mc. Seeds as Teleoperator
// (MixSeed(seed, 4) for the operator), so a served run meets the operator of
// the in-process run of the same seed.
class RemoteMaster {
 public:
  RemoteMaster(const Model& model, const TeleoperatorOptions& o, std::uint64_t seed, const Vec3& neutral_W,
               const Vec3& tip0_W, const ScanPlan& plan_W);
  // The first half of the period at t: the operator's intent from the felt
  // force and the tip it sees (W, the newest reply's; none before the first),
  // and *packet: the encoder and velocity estimate, F_h and the phase.
  void Sense(double t, const std::optional<Vec3>& seen_tip_W, MasterMessage* packet);
  // The second half: the device steps with the intent and the force it
  // displays (N, the newest reply's; zero in a hold).
  void Actuate(const Vec3& display_force);
  const Vec3& position() const { return device_.position(); }  // m, master frame
  const Vec3& hand_force() const { return hand_force_; }

 private:
  MasterDevice device_;
  Clutch clutch_;
  std::optional<Operator> operator_;
  Vec3 hand_force_ = Vec3::Zero(), intent_ = Vec3::Zero();
};

}  // namespace rtw::teleop

#endif  // RTW_TELEOP_REMOTE_H_
