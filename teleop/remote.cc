#include "rtwin/teleop/remote.h"

#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace rtw::teleop {

const char* MasterFormatName(MasterFormat f) { return f == MasterFormat::kDvrk ? "dvrk" : "rtwin"; }

const char* PacketErrorName(PacketError e) {
  switch (e) {
    case PacketError::kNone: return "none";
    case PacketError::kTooLarge: return "too_large";
    case PacketError::kMalformed: return "malformed";
    case PacketError::kMissingField: return "missing_field";
    case PacketError::kWrongType: return "wrong_type";
    case PacketError::kNonFinite: return "non_finite";
    case PacketError::kOutOfRange: return "out_of_range";
    case PacketError::kBadRotation: return "bad_rotation";
    case PacketError::kInvalid: return "invalid";
  }
  return "?";
}

namespace {

using nlohmann::json;

// A decoding failure: the error and the field it names.
struct Bad {
  PacketError error;
  std::string detail;
};

const json* Find(const json& obj, const char* key) {
  const auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

const json& Require(const json& obj, const char* key, const std::string& where) {
  const json* v = Find(obj, key);
  if (v == nullptr) throw Bad{PacketError::kMissingField, where + key + ": missing"};
  return *v;
}

double Number(const json& v, const std::string& name) {
  if (!v.is_number()) throw Bad{PacketError::kWrongType, name + ": expected a number"};
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw Bad{PacketError::kNonFinite, name + ": not finite"};
  return x;
}

// A JSON array of n numbers; null entries (the dVRK's NaN) are non-finite.
template <int N>
Eigen::Matrix<double, N, 1> Numbers(const json& v, const std::string& name) {
  if (!v.is_array() || v.size() != static_cast<std::size_t>(N)) {
    throw Bad{PacketError::kWrongType, fmt::format("{}: expected {} numbers", name, N)};
  }
  Eigen::Matrix<double, N, 1> out;
  for (int i = 0; i < N; ++i) {
    if (v[i].is_null()) throw Bad{PacketError::kNonFinite, fmt::format("{}[{}]: not finite (null)", name, i)};
    out[i] = Number(v[i], fmt::format("{}[{}]", name, i));
  }
  return out;
}

void CheckRotation(const Eigen::Matrix3d& r, double tol, const std::string& name) {
  const double orth = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > tol || std::abs(r.determinant() - 1.0) > tol) {
    throw Bad{PacketError::kBadRotation,
              fmt::format("{}: not a rotation (|R^T R - I| = {:.3g}, det = {:.6g})", name, orth, r.determinant())};
  }
}

void CheckNorm(const Vec3& v, double max, const std::string& name, const char* unit) {
  if (v.norm() > max) {
    throw Bad{PacketError::kOutOfRange, fmt::format("{}: |{}| = {:.6g} {} is beyond {:.6g} {}", name, name, v.norm(),
                                                    unit, max, unit)};
  }
}

MasterMessage DecodeRtwin(const json& j, const PacketLimits& lim) {
  MasterMessage m;
  m.format = MasterFormat::kRtwin;
  const json& version = Require(j, "rtwin", "");
  if (!version.is_number_integer() || version.get<std::int64_t>() != 1) {
    throw Bad{PacketError::kOutOfRange, "rtwin: the message version must be 1"};
  }
  const json& seq = Require(j, "seq", "");
  if (!seq.is_number_integer()) throw Bad{PacketError::kWrongType, "seq: expected an integer"};
  if (seq.is_number_unsigned() ? seq.get<std::uint64_t>() > (1ULL << 53) : seq.get<std::int64_t>() < 0) {
    throw Bad{PacketError::kOutOfRange, "seq: must be in [0, 2^53]"};
  }
  m.seq = seq.get<std::uint64_t>();
  m.t_send = Number(Require(j, "t_send", ""), "t_send");
  m.position_M = Numbers<3>(Require(j, "position_m", ""), "position_m");
  CheckNorm(m.position_M, lim.max_position, "position_m", "m");
  if (const json* q = Find(j, "quaternion_wxyz")) {
    const Eigen::Vector4d v = Numbers<4>(*q, "quaternion_wxyz");
    if (std::abs(v.norm() - 1.0) > lim.rotation_tolerance) {
      throw Bad{PacketError::kBadRotation, fmt::format("quaternion_wxyz: not unit (norm {:.6g})", v.norm())};
    }
    m.rotation_M = Eigen::Quaterniond(v[0], v[1], v[2], v[3]).normalized().toRotationMatrix();
  }
  if (const json* v = Find(j, "velocity_m_per_s")) {
    m.velocity_M = Numbers<3>(*v, "velocity_m_per_s");
    CheckNorm(*m.velocity_M, lim.max_speed, "velocity_m_per_s", "m/s");
  }
  if (const json* g = Find(j, "gripper_rad")) {
    m.gripper = Number(*g, "gripper_rad");
    if (std::abs(*m.gripper) > lim.max_gripper) {
      throw Bad{PacketError::kOutOfRange, fmt::format("gripper_rad: {:.6g} rad is beyond +-{:.6g} rad", *m.gripper,
                                                      lim.max_gripper)};
    }
  }
  if (const json* f = Find(j, "hand_force_N")) {
    m.hand_force = Numbers<3>(*f, "hand_force_N");
    CheckNorm(*m.hand_force, lim.max_force, "hand_force_N", "N");
  }
  if (const json* p = Find(j, "phase")) {
    if (!p->is_string()) throw Bad{PacketError::kWrongType, "phase: expected a string"};
    const std::string s = p->get<std::string>();
    bool found = false;
    for (OperatorPhase ph : {OperatorPhase::kFree, OperatorPhase::kApproach, OperatorPhase::kScan, OperatorPhase::kLift}) {
      if (s == PhaseName(ph)) {
        m.phase = ph;
        found = true;
      }
    }
    if (!found) throw Bad{PacketError::kOutOfRange, "phase: one of free, approach, scan, lift"};
  }
  if (const json* c = Find(j, "clutch")) {
    if (!c->is_boolean()) throw Bad{PacketError::kWrongType, "clutch: expected true or false"};
    m.clutch = c->get<bool>();
  }
  if (const json* a = Find(j, "arm")) {
    if (!a->is_string()) throw Bad{PacketError::kWrongType, "arm: expected a string"};
    m.arm = a->get<std::string>();
    if (m.arm != "left" && m.arm != "right") throw Bad{PacketError::kOutOfRange, "arm: left or right"};
  }
  if (const json* e = Find(j, "echo")) {
    if (!e->is_object()) throw Bad{PacketError::kWrongType, "echo: expected an object"};
    m.echo_t_reply = Number(Require(*e, "t_reply", "echo."), "echo.t_reply");
    m.echo_held_s = Number(Require(*e, "held_s", "echo."), "echo.held_s");
    if (m.echo_held_s < 0.0 || m.echo_held_s > 60.0) {
      throw Bad{PacketError::kOutOfRange, "echo.held_s: must be in [0, 60] s"};
    }
  }
  return m;
}

// The dVRK socket streamer's object: measured_cp (prmPositionCartesianGet:
// Position {Rotation 3x3, Translation m}, Timestamp s, Valid) and, when
// streamed, gripper/measured_js (Position [rad]).
MasterMessage DecodeDvrk(const json& j, const PacketLimits& lim) {
  MasterMessage m;
  m.format = MasterFormat::kDvrk;
  const json& cp = Require(j, "measured_cp", "");
  if (!cp.is_object()) throw Bad{PacketError::kWrongType, "measured_cp: expected an object"};
  if (const json* valid = Find(cp, "Valid")) {
    if (!valid->is_boolean()) throw Bad{PacketError::kWrongType, "measured_cp.Valid: expected true or false"};
    if (!valid->get<bool>()) throw Bad{PacketError::kInvalid, "measured_cp.Valid: false"};
  }
  const json& pos = Require(cp, "Position", "measured_cp.");
  if (!pos.is_object()) throw Bad{PacketError::kWrongType, "measured_cp.Position: expected an object"};
  m.position_M = Numbers<3>(Require(pos, "Translation", "measured_cp.Position."), "measured_cp.Position.Translation");
  CheckNorm(m.position_M, lim.max_position, "measured_cp.Position.Translation", "m");
  const json& rot = Require(pos, "Rotation", "measured_cp.Position.");
  if (!rot.is_array() || rot.size() != 3) {
    throw Bad{PacketError::kWrongType, "measured_cp.Position.Rotation: expected 3 rows of 3 numbers"};
  }
  for (int r = 0; r < 3; ++r) {
    m.rotation_M.row(r) = Numbers<3>(rot[r], fmt::format("measured_cp.Position.Rotation[{}]", r)).transpose();
  }
  CheckRotation(m.rotation_M, lim.rotation_tolerance, "measured_cp.Position.Rotation");
  m.t_send = Number(Require(cp, "Timestamp", "measured_cp."), "measured_cp.Timestamp");
  if (const json* f = Find(cp, "MovingFrame"); f != nullptr && f->is_string()) {
    const std::string frame = f->get<std::string>();
    if (frame == "MTML") m.arm = "left";
    if (frame == "MTMR") m.arm = "right";
  }
  if (const json* js = Find(j, "gripper/measured_js")) {
    if (!js->is_object()) throw Bad{PacketError::kWrongType, "gripper/measured_js: expected an object"};
    const json* valid = Find(*js, "Valid");
    const bool use = valid == nullptr || (valid->is_boolean() && valid->get<bool>());
    if (use) {
      const json& p = Require(*js, "Position", "gripper/measured_js.");
      if (!p.is_array() || p.size() != 1) {
        throw Bad{PacketError::kWrongType, "gripper/measured_js.Position: expected 1 number"};
      }
      m.gripper = Number(p[0], "gripper/measured_js.Position[0]");
      if (std::abs(*m.gripper) > lim.max_gripper) {
        throw Bad{PacketError::kOutOfRange, "gripper/measured_js.Position[0]: beyond the gripper's range"};
      }
    }
  }
  return m;
}

json Vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

}  // namespace

ParsedPacket ParseMasterPacket(std::string_view bytes, const PacketLimits& limits) {
  ParsedPacket out;
  if (bytes.size() > limits.max_bytes) {
    out.error = PacketError::kTooLarge;
    out.detail = fmt::format("{} bytes, more than {}", bytes.size(), limits.max_bytes);
    return out;
  }
  const json j = json::parse(bytes.begin(), bytes.end(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    out.error = PacketError::kMalformed;
    out.detail = j.is_discarded() ? "not JSON" : "not a JSON object";
    return out;
  }
  try {
    if (j.contains("rtwin")) {
      out.message = DecodeRtwin(j, limits);
    } else if (j.contains("measured_cp")) {
      out.message = DecodeDvrk(j, limits);
    } else {
      out.error = PacketError::kMalformed;
      out.detail = "neither an rtwin message (\"rtwin\": 1) nor a dVRK measured_cp";
    }
  } catch (const Bad& b) {
    out.error = b.error;
    out.detail = b.detail;
  } catch (const json::exception& e) {
    // A type the checks above missed: still a bad packet, never a crash.
    out.error = PacketError::kWrongType;
    out.detail = e.what();
  }
  return out;
}

std::string FormatMasterMessage(const MasterMessage& m) {
  json j = {{"rtwin", 1}, {"seq", m.seq.value_or(0)}, {"t_send", m.t_send}, {"position_m", Vec(m.position_M)}};
  const Eigen::Quaterniond q(m.rotation_M);
  if (!m.rotation_M.isIdentity(0.0)) j["quaternion_wxyz"] = {q.w(), q.x(), q.y(), q.z()};
  if (m.velocity_M) j["velocity_m_per_s"] = Vec(*m.velocity_M);
  if (m.gripper) j["gripper_rad"] = *m.gripper;
  if (m.hand_force) j["hand_force_N"] = Vec(*m.hand_force);
  if (m.phase) j["phase"] = PhaseName(*m.phase);
  if (m.echo_t_reply) j["echo"] = {{"t_reply", *m.echo_t_reply}, {"held_s", m.echo_held_s}};
  if (!m.arm.empty()) j["arm"] = m.arm;
  if (m.clutch) j["clutch"] = true;
  return j.dump();
}

std::string FormatSlaveReply(const SlaveReply& r, MasterFormat format) {
  json body = {{"rtwin", 1},
               {"t_send_echo", r.t_send_echo},
               {"t_reply", r.t_reply},
               {"t", r.t},
               {"force_N", Vec(r.force_M)},
               {"tip_m", Vec(r.tip_W)},
               {"hold", r.hold},
               {"clutched", r.clutched}};
  if (r.seq) body["seq"] = *r.seq;
  if (format == MasterFormat::kRtwin) return body.dump();
  const Vec3& f = r.force_M;
  json j = {{"servo_cf", {{"Force", {f.x(), f.y(), f.z(), 0.0, 0.0, 0.0}}}}, {"rtwin", body}};
  return j.dump();
}

std::optional<SlaveReply> ParseSlaveReply(std::string_view bytes) {
  if (bytes.size() > 65536) return std::nullopt;
  json j = json::parse(bytes.begin(), bytes.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) return std::nullopt;
  if (j.contains("servo_cf")) {
    if (!j["rtwin"].is_object()) return std::nullopt;
    j = j["rtwin"];
  }
  try {
    SlaveReply r;
    if (j.contains("seq")) {
      // As the master's: an integer in [0, 2^53]; a larger number is a
      // double here, and converting it to uint64 is undefined.
      const json& seq = j.at("seq");
      if (!seq.is_number_integer() ||
          (seq.is_number_unsigned() ? seq.get<std::uint64_t>() > (1ULL << 53)
                                    : seq.get<std::int64_t>() < 0)) {
        return std::nullopt;
      }
      r.seq = seq.get<std::uint64_t>();
    }
    r.t_send_echo = Number(j.at("t_send_echo"), "t_send_echo");
    r.t_reply = Number(j.at("t_reply"), "t_reply");
    r.t = Number(j.at("t"), "t");
    r.force_M = Numbers<3>(j.at("force_N"), "force_N");
    r.tip_W = Numbers<3>(j.at("tip_m"), "tip_m");
    r.hold = j.at("hold").get<bool>();
    if (j.contains("clutched")) r.clutched = j.at("clutched").get<bool>();
    return r;
  } catch (const Bad&) {
    return std::nullopt;
  } catch (const json::exception&) {
    return std::nullopt;
  }
}

// ---- the two halves ----------------------------------------------------

RemoteSlave::RemoteSlave(const Model& m, ControllerKind kind, const Gains& gains, double period,
                         double velocity_cutoff_hz)
    : kind_(kind),
      gains_(gains),
      slave_(m.slave.M, m.slave.B + m.slave.Dx, m.slave.K, period),
      filter_a_(velocity_cutoff_hz > 0.0 ? std::exp(-2.0 * std::numbers::pi * velocity_cutoff_hz * period) : 0.0),
      period_(period) {
  if (kind != ControllerKind::kProbe) ValidateGains(gains);
}

void RemoteSlave::Reset(const Vec3& x_M) {
  slave_.Reset(x_M, Vec3::Zero());
  x_m_ = x_M;
  v_est_.setZero();
  f_mc_.setZero();
}

void RemoteSlave::Step(const Vec3& x_m, const std::optional<Vec3>& v_m, const Vec3& env_force,
                       const Vec3& sensed_force) {
  const Vec3 raw = (x_m - x_m_) / period_;
  v_est_ = filter_a_ * v_est_ + (1.0 - filter_a_) * raw;
  x_m_ = x_m;
  if (kind_ == ControllerKind::kProbe) {
    f_mc_ = env_force;  // the hand holds the probe and feels F_e
    return;
  }
  const Vec3 v = v_m.value_or(v_est_);
  const Vec3 c = gains_.kp * (x_m - slave_.position()) + gains_.kd * (v - slave_.velocity());
  f_mc_ = gains_.kf * (-(1.0 - gains_.alpha) * c + gains_.alpha * sensed_force);
  slave_.Step(c + env_force);
}

void RemoteSlave::Hold() {
  slave_.Reset(slave_.position(), Vec3::Zero());
  f_mc_.setZero();
}

RemoteMaster::RemoteMaster(const Model& model, const TeleoperatorOptions& o, std::uint64_t seed,
                           const Vec3& neutral_W, const Vec3& tip0_W, const ScanPlan& plan_W)
    : device_(o.controller == ControllerKind::kProbe ? ProbeAxis(model.master) : model.master, o.bilateral.k_hop,
              o.bilateral.tau_hop, o.bilateral.master),
      clutch_(o.scale) {
  clutch_.Engage(Vec3::Zero(), neutral_W);
  auto m = [&](const Vec3& p) { return clutch_.ToMaster(p); };
  operator_.emplace(o.op, ScanPlan{m(plan_W.start), m(plan_W.waypoint), m(plan_W.above), m(plan_W.scan_from),
                                   m(plan_W.scan_to)},
                    MixSeed(seed, 4));
  device_.Reset(m(tip0_W));
}

void RemoteMaster::Sense(double t, const std::optional<Vec3>& seen_tip_W, MasterMessage* packet) {
  std::optional<Vec3> seen;
  if (seen_tip_W) seen = clutch_.ToMaster(*seen_tip_W);
  intent_ = operator_->IntentForce(t, hand_force_, seen);
  hand_force_ = device_.HandForce(intent_);
  packet->position_M = device_.Encoder();
  packet->velocity_M = device_.VelocityEstimate();
  packet->hand_force = hand_force_;
  packet->phase = operator_->Phase(t);
}

void RemoteMaster::Actuate(const Vec3& display_force) { device_.Step(intent_, display_force); }

}  // namespace rtw::teleop
