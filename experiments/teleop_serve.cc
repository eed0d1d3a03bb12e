#include "rtwin/experiments/teleop_serve.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cstring>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/cpu_clock.h"
#include "rtwin/src/base/csv.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/json_file.h"
#include "rtwin/twin/model.h"

namespace rtw::experiments {
namespace {

using teleop::Vec3;

constexpr std::int64_t kNsPerS = 1000000000LL;

double Seconds(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }

Eigen::Matrix3d Rotation(const std::array<double, 4>& q) {
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
}

teleop::OperatorPhase TimelinePhase(const teleop::OperatorOptions& op, double t) {
  if (t < op.t_free) return teleop::OperatorPhase::kFree;
  if (t < op.t_scan) return teleop::OperatorPhase::kApproach;
  if (t < op.t_lift) return teleop::OperatorPhase::kScan;
  return teleop::OperatorPhase::kLift;
}

// One master's stream (one arm): its newest packet, the heartbeat's state
// and the link's figures.
struct Stream {
  enum class State { kWaiting, kLive, kHold };
  State state = State::kWaiting;
  bool have_packet = false;
  teleop::MasterMessage newest;
  std::int64_t newest_arrival = 0, accepted = 0, seq_count = 0;
  int fresh_run = 0;  // packets in a row, each within the hold timeout
  UdpAddress peer;
  double min_transit = std::numeric_limits<double>::infinity();
  std::vector<double> transits;
  LinkStats* stats = nullptr;
};

// Reads the socket once per period and gives each valid packet to the stream
// of its arm: the message's "arm" (rtwin) or MovingFrame MTML / MTMR (dVRK),
// or the session's only arm. What names no served arm, or does not parse in
// a session of two arms, is counted in `unrouted`.
class Receiver {
 public:
  Receiver(ServeSession& s, const std::vector<std::string>& arms, std::vector<Stream>* streams, LinkStats* unrouted)
      : s_(s), o_(s.options), arms_(arms), streams_(streams), unrouted_(unrouted) {
    buffer_.resize(o_.limits.max_bytes + 1);
  }

  void Drain() {
    for (int i = 0; i < o_.max_packets_per_period; ++i) {
      UdpDatagram d;
      if (!s_.socket->Receive(buffer_.data(), buffer_.size(), &d)) return;
      LinkStats* fallback = streams_->size() == 1 ? (*streams_)[0].stats : unrouted_;
      ++fallback->datagrams;
      if (d.truncated || d.size > o_.limits.max_bytes) {
        ++fallback->bad[static_cast<int>(teleop::PacketError::kTooLarge)];
        continue;
      }
      const teleop::ParsedPacket p = teleop::ParseMasterPacket(std::string_view(buffer_.data(), d.size), o_.limits);
      if (!p.ok()) {
        ++fallback->bad[static_cast<int>(p.error)];
        continue;
      }
      const int arm = Route(p.message);
      if (arm < 0) {
        ++fallback->bad[static_cast<int>(arms_.size() > 1 && p.message.arm.empty() ? teleop::PacketError::kMissingField
                                                                                     : teleop::PacketError::kOutOfRange)];
        continue;
      }
      Stream& st = (*streams_)[static_cast<std::size_t>(arm)];
      if (streams_->size() > 1) ++st.stats->datagrams;
      Accept(st, p.message, d);
    }
  }

  const std::vector<std::string>& arms() const { return arms_; }

 private:
  int Route(const teleop::MasterMessage& m) const {
    if (m.arm.empty()) return arms_.size() == 1 ? 0 : -1;
    for (std::size_t i = 0; i < arms_.size(); ++i) {
      if (arms_[i] == m.arm) return static_cast<int>(i);
    }
    return -1;
  }

  void Accept(Stream& st, const teleop::MasterMessage& m, const UdpDatagram& d) {
    LinkStats& stats = *st.stats;
    if (st.have_packet && !(d.from == st.peer)) {
      if (st.state != Stream::State::kHold) {
        ++stats.foreign;  // one master per stream while it is live
        return;
      }
      // A new master after a hold: a new stream, its own ordering.
      st.have_packet = false;
      stats.have_seq = false;
    }
    if (st.have_packet) {
      if (m.seq && st.newest.seq) {
        if (*m.seq == *st.newest.seq) {
          ++stats.duplicate;
          return;
        }
        if (*m.seq < *st.newest.seq) {
          ++stats.out_of_order;
          return;
        }
      } else if (!(m.t_send > st.newest.t_send)) {
        ++stats.out_of_order;
        return;
      }
      const double gap_ms = 1e3 * Seconds(d.arrival_ns - st.newest_arrival);
      stats.interarrival_ms.push_back(static_cast<float>(gap_ms));
      // The silence before a packet decides whether it continues a fresh stream.
      st.fresh_run = gap_ms <= 1e3 * o_.hold_timeout_s ? st.fresh_run + 1 : 1;
    } else {
      st.fresh_run = 1;
      stats.format = m.format;
      stats.master_address = d.from.ToString();
    }
    // One-way delay up to a constant (the clocks' offset): its variation is
    // the jitter; beyond the fastest packet's by a period is late.
    const double transit = Seconds(d.arrival_ns) - m.t_send;
    st.min_transit = std::min(st.min_transit, transit);
    st.transits.push_back(transit);
    if (m.seq) {
      if (!stats.have_seq) {
        stats.first_seq = *m.seq;
        stats.have_seq = true;
      }
      stats.last_seq = std::max(stats.last_seq, *m.seq);
      ++st.seq_count;
    }
    if (m.echo_t_reply) {
      const double rtt = Seconds(d.arrival_ns) - *m.echo_t_reply - m.echo_held_s;
      if (rtt >= 0.0 && rtt < 60.0) stats.rtt_ms.push_back(static_cast<float>(1e3 * rtt));
    }
    st.newest = m;
    st.newest_arrival = d.arrival_ns;
    st.peer = d.from;
    st.have_packet = true;
    ++st.accepted;
    ++stats.accepted;
  }

  ServeSession& s_;
  const ServeOptions& o_;
  std::vector<std::string> arms_;
  std::vector<Stream>* streams_;
  LinkStats* unrouted_;
  std::vector<char> buffer_;
};

// Waits for the first valid packet of any stream; the session's clock
// starts a quarter period after it (a master at the loop's rate then has its
// packet in before the period that reads it, not a few microseconds after).
// Returns the clock's start, or 0 when none came within wait_s or *stop.
std::int64_t WaitForFirstPacket(ServeSession& s, Receiver& rx, const std::vector<Stream>& streams, double period,
                                const volatile int* stop) {
  const std::int64_t end = MonotonicNs() + static_cast<std::int64_t>(s.options.wait_s * kNsPerS);
  while (!(stop != nullptr && *stop)) {
    const std::int64_t now = MonotonicNs();
    if (now >= end) return 0;
    s.socket->WaitReadable(std::min<std::int64_t>(end - now, 100000000LL));
    rx.Drain();
    for (const Stream& st : streams) {
      if (st.have_packet) return st.newest_arrival + static_cast<std::int64_t>(0.25 * period * kNsPerS);
    }
  }
  return 0;
}

// The master side of one served arm: its stream's newest packet, the
// server's clutch, the slave half of the controller (teleop::RemoteSlave),
// the force sensor's model and the heartbeat hold. The first arm's Step
// reads the socket; every arm replies to its master at the end of its Step.
class ServedArm : public teleop::MasterSide {
 public:
  ServedArm(ServeSession& s, Receiver* rx, Stream* stream, const Vec3& neutral_W, const Vec3& tip0_W, double period,
            std::uint64_t sensor_seed, std::vector<HoldEvent>* holds)
      : s_(s),
        o_(s.options),
        trial_(s.run.trial),
        rx_(rx),
        st_(*stream),
        neutral_W_(neutral_W),
        R_WM_(Rotation(s.options.master_rotation_wxyz)),
        clutch_(s.run.trial.scale),
        slave_(teleop::PhantomModel(), s.run.trial.controller, s.run.trial.gains, period,
               s.run.trial.bilateral.master.velocity_cutoff_hz),
        sensor_(s.run.trial.sensor, sensor_seed),
        holds_(holds),
        command_W_(tip0_W),
        x_B_((tip0_W - neutral_W) / s.run.trial.scale) {
    slave_.Reset(x_B_);
    last_.master_W = last_.command_prev_W = last_.command_W = tip0_W;
  }

  const teleop::TeleoperatorPeriod& Step(double t, const Vec3& tip_W, const Vec3& env_force_W) override {
    const std::int64_t accepted_before = st_.accepted;
    if (rx_ != nullptr) rx_->Drain();
    const std::int64_t now = MonotonicNs();
    const Vec3 sensed = sensor_.Update(t, env_force_W);
    last_.sensed_force = sensed;
    last_.command_prev_W = command_W_;
    if (st_.accepted > accepted_before) ++st_.stats->used;
    using State = Stream::State;
    // The heartbeat: a live stream silent for hold_timeout_s holds.
    if (st_.state == State::kLive && Seconds(now - st_.newest_arrival) > o_.hold_timeout_s) {
      st_.state = State::kHold;
      slave_.Hold();
      holds_->push_back({t, -1.0, 1e3 * Seconds(now - st_.newest_arrival)});
      st_.fresh_run = 0;
    }
    if (st_.have_packet && st_.state != State::kLive &&
        st_.fresh_run >= (st_.state == State::kWaiting ? 1 : o_.resume_packets)) {
      // (Re-)engage on the newest position: no jump of the slave.
      clutch_.Engage(R_WM_ * st_.newest.position_M, command_W_);
      x_B_ = (command_W_ - neutral_W_) / trial_.scale;
      slave_.Reset(x_B_);
      if (st_.state == State::kHold && !holds_->empty()) holds_->back().t_end = t;
      st_.state = State::kLive;
      clutched_ = false;
    }
    // The operator's clutch: pressed, the slave holds (not a safety hold);
    // released, the clutch engages again where master and slave are.
    const bool pedal = st_.state == State::kLive && st_.newest.clutch;
    if (pedal && !clutched_) {
      slave_.Hold();
      clutched_ = true;
    } else if (!pedal && clutched_ && st_.state == State::kLive) {
      clutch_.Engage(R_WM_ * st_.newest.position_M, command_W_);
      x_B_ = (command_W_ - neutral_W_) / trial_.scale;
      slave_.Reset(x_B_);
      clutched_ = false;
    }
    if (st_.state == State::kLive && !clutched_) {
      x_B_ = (clutch_.ToSlave(R_WM_ * st_.newest.position_M) - neutral_W_) / trial_.scale;
      // The master's position of this period, mapped to the slave (as the
      // in-process trial's master_W: the position its packet carries).
      last_.master_W = neutral_W_ + trial_.scale * x_B_;
      std::optional<Vec3> v;
      if (st_.newest.velocity_M) v = R_WM_ * *st_.newest.velocity_M;
      slave_.Step(x_B_, v, env_force_W, sensed);
      command_W_ = neutral_W_ + trial_.scale * slave_.command_M();
      force_B_ = slave_.display_force();
      last_.hand_force = st_.newest.hand_force ? Vec3(R_WM_ * *st_.newest.hand_force) : Vec3(-force_B_);
    } else {
      force_B_.setZero();
      last_.hand_force = Vec3::Zero();
      last_.master_W = neutral_W_ + trial_.scale * x_B_;
    }
    last_.command_W = command_W_;
    last_.phase = st_.newest.phase.value_or(TimelinePhase(trial_.op, t));
    Reply(t, tip_W);
    return last_;
  }
  const teleop::TeleoperatorPeriod& last() const override { return last_; }
  const Vec3& master_position() const override { return x_B_; }
  // The master's gripper angle (rad) while its stream drives the slave.
  std::optional<double> gripper() const {
    if (st_.state != Stream::State::kLive || clutched_) return std::nullopt;
    return st_.newest.gripper;
  }

 private:
  void Reply(double t, const Vec3& tip_W) {
    if (!st_.have_packet) return;
    teleop::SlaveReply r;
    r.seq = st_.newest.seq;
    r.t_send_echo = st_.newest.t_send;
    r.t_reply = Seconds(MonotonicNs());
    r.t = t;
    r.force_M = R_WM_.transpose() * force_B_;
    r.tip_W = tip_W;
    r.hold = st_.state != Stream::State::kLive;
    r.clutched = clutched_;
    const UdpAddress& to = s_.fixed_reply ? s_.reply : st_.peer;
    if (s_.socket->Send(to, teleop::FormatSlaveReply(r, st_.newest.format))) {
      ++st_.stats->replies;
    } else {
      ++st_.stats->replies_failed;
    }
  }

  ServeSession& s_;
  const ServeOptions& o_;
  const TrialOptions& trial_;
  Receiver* rx_;
  Stream& st_;
  Vec3 neutral_W_;
  Eigen::Matrix3d R_WM_;
  teleop::Clutch clutch_;
  teleop::RemoteSlave slave_;
  teleop::ForceSensorModel sensor_;
  std::vector<HoldEvent>* holds_;
  Vec3 command_W_, x_B_, force_B_ = Vec3::Zero();
  bool clutched_ = false;
  teleop::TeleoperatorPeriod last_;
};

// The figures that need the whole session.
void FinishStream(Stream& st, double period) {
  LinkStats& stats = *st.stats;
  for (double tr : st.transits) {
    const double v = tr - st.min_transit;
    stats.transit_variation_ms.push_back(static_cast<float>(1e3 * v));
    if (v > period) ++stats.late;
  }
  if (stats.have_seq) {
    const std::int64_t span = static_cast<std::int64_t>(stats.last_seq - stats.first_seq) + 1;
    stats.lost = std::max<std::int64_t>(0, span - st.seq_count);
  }
}

// The net force of the contacts on an arm's tool (the tool body and the
// bodies below it), on the tool, world frame, N: the training box's
// environment force (there is no force sensor on its tools).
Vec3 ToolContactForce(const mjModel* m, const mjData* d, int body_tool) {
  auto on_tool = [&](int geom) {
    if (geom < 0) return false;
    for (int b = m->geom_bodyid[geom]; b > 0; b = m->body_parentid[b]) {
      if (b == body_tool) return true;
    }
    return false;
  };
  Vec3 total = Vec3::Zero();
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    const bool a = on_tool(c.geom[0]), b = on_tool(c.geom[1]);
    if (a == b) continue;  // not the tool's, or the tool on itself
    mjtNum f6[6];
    mj_contactForce(m, d, i, f6);
    // f6 is in the contact frame (its axes the rows of c.frame); it acts on
    // geom[1], along +normal (from geom[0] to geom[1]).
    Vec3 f_W = Vec3::Zero();
    for (int k = 0; k < 3; ++k) {
      for (int r = 0; r < 3; ++r) f_W[r] += c.frame[3 * k + r] * f6[k];
    }
    total += b ? f_W : Vec3(-f_W);
  }
  return total;
}

// The training box's controller: each served arm's tool tip follows its
// master through CartesianSlave; the tool's contact force is the
// environment force.
class BoxController : public twin::Controller {
 public:
  struct Arm {
    std::string name;
    twin::ArmBinding binding;
    std::unique_ptr<twin::CartesianSlave> slave;
    std::unique_ptr<ServedArm> master;
    std::vector<TrialSample> samples;
    int unreachable = 0;
    double grip = 0;  // m, the jaws' opening commanded
  };
  explicit BoxController(std::vector<Arm>* arms, double max_force) : arms_(*arms), max_force_(max_force) {}
  void Update(const mjModel* m, const mjData* d, double t, std::span<twin::ServoTarget> targets) override {
    for (std::size_t i = 0; i < arms_.size(); ++i) {
      Arm& a = arms_[i];
      const Vec3 tip = Eigen::Map<const Eigen::Vector3d>(d->site_xpos + 3 * a.binding.site_tip);
      const Vec3 fe = ToolContactForce(m, d, a.binding.body_tool);
      const teleop::TeleoperatorPeriod& p = a.master->Step(t, tip, fe);
      if (a.slave->Command(m, d, p.command_W, targets, static_cast<int>(i)) != Status::kOk) ++a.unreachable;
      // The master's gripper opens the jaws: 0 rad closed, 1 rad (about the
      // MTM's and the Touch's full travel) and beyond fully open; a hold or
      // the clutch keeps the last opening.
      if (const std::optional<double> g = a.master->gripper()) {
        a.grip = std::clamp(*g, 0.0, 1.0) * 2.0 * m->jnt_range[2 * a.binding.j_jaw_left + 1];
      }
      targets[i].position.grip = a.grip;

      a.samples.push_back({t, p.phase, p.master_W, p.command_W, tip, p.hand_force, fe, p.sensed_force,
                           fe.norm() > 0.05});
      if (failure_.empty() && (fe.norm() > max_force_ || p.hand_force.norm() > max_force_)) {
        failure_ = fmt::format("unstable: the {} tool's force beyond {} N at t = {} s", a.name, max_force_, t);
      }
    }
  }
  std::string StopRequest() const override { return failure_; }

 private:
  std::vector<Arm>& arms_;
  double max_force_;
  std::string failure_;
};

void CheckRange(double v, double lo, double hi, const char* field, const char* unit) {
  if (!std::isfinite(v) || v < lo || v > hi) {
    throw OptionError(field, fmt::format("must be in [{}, {}]{} (got {})", lo, hi, unit, v));
  }
}

// SCHED_FIFO at `priority` for this thread (0: leave it); what it got.
std::string SetRealtime(int priority) {
  if (priority <= 0) return "normal";
  sched_param sp{};
  sp.sched_priority = priority;
  const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  return e == 0 ? fmt::format("SCHED_FIFO {}", priority)
                : fmt::format("normal (SCHED_FIFO refused: {})", std::strerror(e));
}
void ClearRealtime(int priority) {
  if (priority <= 0) return;
  sched_param sp{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
}

double Percentile(std::vector<float> v, double p) {
  if (v.empty()) return NAN;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

nlohmann::json Distribution(const std::vector<float>& v) {
  auto num = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  if (v.empty()) return {{"n", 0}};
  double sum = 0, sq = 0, mx = 0;
  for (float x : v) {
    sum += x;
    sq += static_cast<double>(x) * x;
    mx = std::max<double>(mx, x);
  }
  const double n = static_cast<double>(v.size()), mean = sum / n;
  return {{"n", v.size()},
          {"mean", num(mean)},
          {"sd", num(std::sqrt(std::max(0.0, sq / n - mean * mean)))},
          {"p50", num(Percentile(v, 0.50))},
          {"p90", num(Percentile(v, 0.90))},
          {"p99", num(Percentile(v, 0.99))},
          {"max", num(mx)}};
}

}  // namespace

ServeSession PrepareServe(const ServeOptions& o) {
  ServeSession s;
  s.options = o;
  const PalpationCommonOptions& c = o.run.common;
  if (c.delay_ms != 0.0 || c.jitter_ms != 0.0 || c.loss != 0.0) {
    const char* f = c.delay_ms != 0.0 ? "delay_ms" : (c.jitter_ms != 0.0 ? "jitter_ms" : "loss");
    throw OptionError(f, "must be 0 in a served session: the network is the channel");
  }
  if (c.duration != 0.0) CheckRange(c.duration, 1.0, kMaxServeSeconds, "duration", " s (0: until a signal)");
  CheckRange(o.hold_timeout_s, 0.002, 1.0, "hold_timeout_s", " s");
  if (o.resume_packets < 1 || o.resume_packets > 1000) {
    throw OptionError("resume_packets", fmt::format("must be in [1, 1000] (got {})", o.resume_packets));
  }
  CheckRange(o.wait_s, 0.0, 3600.0, "wait_s", " s");
  if (o.max_packets_per_period < 1 || o.max_packets_per_period > 4096) {
    throw OptionError("max_packets_per_period", fmt::format("must be in [1, 4096] (got {})", o.max_packets_per_period));
  }
  const auto& q = o.master_rotation_wxyz;
  const double qn = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!std::isfinite(qn) || std::abs(qn - 1.0) > 1e-6) {
    throw OptionError("master_rotation_wxyz", fmt::format("must be a unit quaternion (norm {})", qn));
  }
  if (o.realtime_priority < 0 || o.realtime_priority > 99) {
    throw OptionError("realtime_priority", fmt::format("must be in [0, 99] (got {})", o.realtime_priority));
  }
  if (o.limits.max_bytes < 64 || o.limits.max_bytes > 65000) {
    throw OptionError("max_bytes", fmt::format("must be in [64, 65000] (got {})", o.limits.max_bytes));
  }
  s.listen = ParseUdpAddress(o.listen, "listen", /*allow_port_zero=*/true);
  if (!o.reply.empty()) {
    s.reply = ParseUdpAddress(o.reply, "reply");
    s.fixed_reply = true;
  }
  // The run's checks (the trial's timeline is the session's duration; 0:
  // until a signal, at most kMaxServeSeconds).
  PalpationCommonOptions common = c;
  if (common.duration == 0.0) common.duration = kMaxServeSeconds;
  TeleopRunOptions ro = o.run;
  ro.common.duration = std::min(common.duration, 60.0);
  s.run = PrepareTeleopRun(ro);
  s.run.trial = MakePalpationTrialOptions(common, s.run.kind, s.run.gains, c.seed);
  const mjModel* served = s.box ? s.box.get() : s.run.scene->model.get();
  if (std::abs(served->opt.timestep - 1e-3) > 1e-9) {
    throw InputError(s.box ? s.box_path : s.run.scene_path, 0, 0, "teleop serve: the scene's timestep must be 1 ms");
  }
  if (o.scene == ServeScene::kTrainingBox) {
    if (o.arms.empty() || o.arms.size() > 2) throw OptionError("arms", "one or both of left, right");
    for (std::size_t i = 0; i < o.arms.size(); ++i) {
      if (o.arms[i] != "left" && o.arms[i] != "right") {
        throw OptionError("arms", fmt::format("'{}': left or right", o.arms[i]));
      }
      if (i == 1 && o.arms[1] == o.arms[0]) throw OptionError("arms", fmt::format("'{}' given twice", o.arms[1]));
    }
    s.box_path = o.run.mjcf_dir + "/scene.xml";
    s.box = twin::LoadModel(s.box_path);
    s.arm_names = o.arms;
    if (mj_name2id(s.box.get(), mjOBJ_KEY, "home") < 0) {
      throw InputError(s.box_path, 0, 0, "teleop serve: the training box needs the keyframe 'home'");
    }
  } else {
    s.arm_names = {"right"};
  }
  if (!s.listen.IsLoopback()) {
    s.warnings.push_back(fmt::format(
        "listening on {} beyond the loopback: the protocol has no authentication, anyone who reaches this port "
        "moves the slave", s.listen.ToString()));
  }
  s.socket = std::make_unique<UdpSocket>(s.listen);
  s.listen = s.socket->local_address();
  return s;
}

ServeScene ParseServeScene(const std::string& word, const char* field) {
  if (word == "palpation") return ServeScene::kPalpation;
  if (word == "box") return ServeScene::kTrainingBox;
  throw OptionError(field, fmt::format("palpation or box (got '{}')", word));
}

ServeResult RunServe(ServeSession& s, const volatile int* stop,
                     const std::function<void(double, const LinkStats&)>& progress) {
  ServeResult r;
  twin::InstallWarningHandler();
  const bool box = s.box != nullptr;
  const mjModel* model = box ? s.box.get() : s.run.scene->model.get();
  twin::DataPtr data = twin::MakeData(model);
  const double period = model->opt.timestep;
  r.arms.resize(s.arm_names.size());
  std::vector<Stream> streams(s.arm_names.size());
  for (std::size_t i = 0; i < streams.size(); ++i) {
    r.arms[i].name = s.arm_names[i];
    streams[i].stats = &r.arms[i].link;
  }
  Receiver rx(s, s.arm_names, &streams, &r.unrouted);

  // The scene's controller and its served arms (the first one reads the socket).
  std::unique_ptr<PalpationTrialController> palpation;
  std::vector<BoxController::Arm> box_arms;
  std::unique_ptr<BoxController> box_ctrl;
  std::vector<twin::ArmBinding> bindings;
  if (!box) {
    const twin::PalpationScene& scene = *s.run.scene;
    twin::ResetPalpation(scene, data.get());
    const Vec3 tip0 = twin::ProbeTipPosition(scene.probe, data.get());
    auto arm = std::make_unique<ServedArm>(s, &rx, &streams[0], scene.gel.p_WoGel_W, tip0, period,
                                           teleop::MixSeed(s.run.trial.seed, 2), &r.arms[0].holds);
    palpation = std::make_unique<PalpationTrialController>(scene, s.run.trial, std::move(arm), /*record=*/true);
    bindings = {scene.arm};
  } else {
    mj_resetDataKeyframe(model, data.get(), mj_name2id(model, mjOBJ_KEY, "home"));
    mj_forward(model, data.get());
    for (std::size_t i = 0; i < s.arm_names.size(); ++i) {
      BoxController::Arm a;
      a.name = s.arm_names[i];
      a.binding = twin::BindArm(model, a.name + "_");
      a.slave = std::make_unique<twin::CartesianSlave>(model, a.binding, twin::GeometryFromModel(model, a.binding));
      const Vec3 tip0 = Eigen::Map<const Eigen::Vector3d>(data->site_xpos + 3 * a.binding.site_tip);
      // The master's neutral maps to the arm's start: the clutch engages there.
      a.master = std::make_unique<ServedArm>(s, i == 0 ? &rx : nullptr, &streams[i], tip0, tip0, period,
                                             teleop::MixSeed(s.run.trial.seed, 2 + 16 * i), &r.arms[i].holds);
      a.samples.reserve(static_cast<std::size_t>(s.run.trial.op.duration * 1000.0) + 2);
      bindings.push_back(a.binding);
      box_arms.push_back(std::move(a));
    }
    box_ctrl = std::make_unique<BoxController>(&box_arms, s.run.trial.max_force);
  }
  twin::Controller* ctrl = box ? static_cast<twin::Controller*>(box_ctrl.get()) : palpation.get();

  auto finish_streams = [&] {
    for (Stream& st : streams) FinishStream(st, period);
  };
  const std::int64_t t0 = WaitForFirstPacket(s, rx, streams, period, stop);
  if (t0 == 0) {
    r.ended_by = (stop != nullptr && *stop) ? "signal" : "no_master";
    if (palpation) r.trial.metrics = palpation->Metrics();
    r.trial.metrics.run = {twin::StopReason::kControllerStop, 0.0, "no master packet"};
    finish_streams();
    return r;
  }
  r.scheduler = SetRealtime(s.options.realtime_priority);
  twin::SteppingLoop loop(model, data.get(), bindings, ctrl);
  loop.StartHere();
  SleepUntilNs(t0, stop);
  const std::int64_t period_ns = static_cast<std::int64_t>(std::llround(period * 1e9));
  std::int64_t k = 0, wake = t0;
  const double c0 = ThreadCpuSeconds();
  double next_progress = 1.0;
  // Every arm's figures count the loop's periods.
  LinkStats& timing = r.arms[0].link;
  auto pace = [&] {
    ++k;
    const std::int64_t deadline = t0 + k * period_ns;
    const std::int64_t now = MonotonicNs();
    ++timing.periods;
    timing.work_ms.push_back(static_cast<float>(1e-6 * static_cast<double>(now - wake)));
    if (now > deadline) {
      ++timing.overruns;
      timing.max_overrun_ms = std::max(timing.max_overrun_ms, 1e-6 * static_cast<double>(now - deadline));
      wake = now;
    } else {
      SleepUntilNs(deadline, stop);
      wake = MonotonicNs();
    }
  };
  const double duration = s.run.trial.op.duration;
  twin::RunStatus run;
  // In slices of 0.1 s, so that a signal ends the session within one.
  while (true) {
    const double t_end = std::min(duration, loop.time() + 0.1);
    run = loop.Run(t_end, pace);
    if (!run.reached_end()) break;
    if (loop.time() >= duration - 0.5 * period) {
      r.ended_by = "duration";
      break;
    }
    if (stop != nullptr && *stop) {
      r.ended_by = "signal";
      break;
    }
    if (progress && loop.time() >= next_progress) {
      progress(loop.time(), timing);
      next_progress += 1.0;
    }
  }
  if (!run.reached_end()) r.ended_by = run.reason == twin::StopReason::kFault ? "fault" : "unstable";
  ClearRealtime(s.options.realtime_priority);
  const double wall = Seconds(MonotonicNs() - t0);
  finish_streams();
  for (std::size_t i = 0; i < r.arms.size(); ++i) {
    r.arms[i].link.wall_s = wall;
    if (i > 0) {
      r.arms[i].link.periods = timing.periods;
      r.arms[i].link.overruns = timing.overruns;
      r.arms[i].link.max_overrun_ms = timing.max_overrun_ms;
    }
  }
  if (palpation) {
    r.trial.metrics = palpation->Metrics();
    r.trial.samples = palpation->samples();
    r.arms[0].unreachable_periods = r.trial.metrics.unreachable_periods;
  }
  r.trial.metrics.run = run;
  r.trial.metrics.simulated = loop.time();
  if (palpation && r.trial.metrics.stable()) {
    const int answer = teleop::ObserverAnswer(s.run.trial.observer, r.trial.metrics.felt_stiffness[0],
                                              r.trial.metrics.felt_stiffness[1],
                                              teleop::MixSeed(s.run.trial.seed, 5));
    r.trial.metrics.answer = answer;
    r.trial.metrics.correct = answer == r.trial.metrics.rod_side;
  }
  for (std::size_t i = 0; i < box_arms.size(); ++i) {
    r.arms[i].samples = std::move(box_arms[i].samples);
    r.arms[i].unreachable_periods = box_arms[i].unreachable;
    const twin::ArmBinding& b = box_arms[i].binding;
    r.arms[i].final_grip = data->qpos[b.q_jaw_left] + data->qpos[b.q_jaw_right];
    r.arms[i].max_grip = 2.0 * model->jnt_range[2 * b.j_jaw_left + 1];
  }
  r.trial.wall_seconds = wall;
  r.trial.cpu_seconds = ThreadCpuSeconds() - c0;
  return r;
}

nlohmann::json LinkStatsJson(const LinkStats& l) {
  nlohmann::json bad = nlohmann::json::object();
  std::int64_t bad_total = 0;
  for (int e = 1; e < teleop::kPacketErrorCount; ++e) {
    bad[teleop::PacketErrorName(static_cast<teleop::PacketError>(e))] = l.bad[e];
    bad_total += l.bad[e];
  }
  const double rate = l.wall_s > 0.0 ? static_cast<double>(l.accepted) / l.wall_s : 0.0;
  const double expected = l.have_seq ? static_cast<double>(l.last_seq - l.first_seq + 1) : NAN;
  auto num = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  // The counts' units; the other fields name theirs (docs/formats.md, "Units").
  const nlohmann::json units = {{"datagrams", "count"}, {"accepted", "count"}, {"dropped.*", "count"},
                                {"lost", "count"},      {"late", "count"},     {"replies", "count"},
                                {"replies_failed", "count"}, {"overruns", "count"},
                                {"periods_with_new_packet", "count"}};
  return {{"units", units},
          {"master_address", l.master_address},
          {"format", teleop::MasterFormatName(l.format)},
          {"datagrams", l.datagrams},
          {"accepted", l.accepted},
          {"accepted_rate_hz", rate},
          {"received_fraction", num(l.have_seq ? static_cast<double>(l.accepted) / expected : NAN)},
          {"periods_with_new_packet", l.used},
          {"dropped", {{"bad", bad}, {"bad_total", bad_total}, {"foreign", l.foreign},
                       {"duplicate", l.duplicate}, {"out_of_order", l.out_of_order}}},
          {"lost", l.lost},
          {"late", l.late},
          {"replies", l.replies},
          {"replies_failed", l.replies_failed},
          {"periods", l.periods},
          {"overruns", l.overruns},
          {"overrun_fraction", l.periods > 0 ? static_cast<double>(l.overruns) / static_cast<double>(l.periods) : 0.0},
          {"max_overrun_ms", l.max_overrun_ms},
          {"interarrival_ms", Distribution(l.interarrival_ms)},
          {"longest_gap_ms", l.interarrival_ms.empty() ? nlohmann::json(nullptr)
                                                       : nlohmann::json(*std::max_element(l.interarrival_ms.begin(),
                                                                                          l.interarrival_ms.end()))},
          {"transit_variation_ms", Distribution(l.transit_variation_ms)},
          {"round_trip_ms", Distribution(l.rtt_ms)},
          {"period_work_ms", Distribution(l.work_ms)},
          {"wall_s", l.wall_s}};
}

namespace {

nlohmann::json HoldsJson(const std::vector<HoldEvent>& hs) {
  nlohmann::json holds = nlohmann::json::array();
  for (const HoldEvent& h : hs) {
    holds.push_back({{"t_start_s", h.t_start},
                     {"t_end_s", h.t_end >= 0.0 ? nlohmann::json(h.t_end) : nlohmann::json(nullptr)},
                     {"silent_ms", h.silent_ms}});
  }
  return holds;
}

// The training box's figures of one arm: how the tool followed its master
// and what it touched (mm, N).
nlohmann::json BoxArmJson(const ServedArmResult& a) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  double sq = 0, mx = 0, fmax = 0;
  int n = 0, contact = 0;
  for (const TrialSample& sm : a.samples) {
    const double e = (sm.tip - sm.command).norm();
    sq += e * e;
    mx = std::max(mx, e);
    fmax = std::max(fmax, sm.env_force.norm());
    contact += sm.contact;
    ++n;
  }
  return {{"tip_tracking_mm", {{"rms", num(n ? teleop::kMm * std::sqrt(sq / n) : NAN)},
                               {"max", num(n ? teleop::kMm * mx : NAN)}}},
          {"max_tool_force_N", fmax},
          {"contact_periods", contact},
          {"unreachable_periods", a.unreachable_periods},
          {"link", LinkStatsJson(a.link)},
          {"holds", HoldsJson(a.holds)}};
}

}  // namespace

nlohmann::json ServeReport(const ServeSession& s, const ServeResult& r) {
  const ServeOptions& o = s.options;
  const bool box = s.box != nullptr;
  nlohmann::json j;
  if (!box) {
    j = MetricsJson(r.trial.metrics);
    j["scene"] = s.run.scene_path;
    j["sample_depth_mm"] = s.run.depth;
    j["arm"] = r.arms.at(0).name;
    j["link"] = LinkStatsJson(r.arms.at(0).link);
    j["holds"] = HoldsJson(r.arms.at(0).holds);
  } else {
    j["stable"] = r.trial.metrics.stable();
    if (!r.trial.metrics.stable()) j["stop_reason"] = StopReasonText(r.trial.metrics.run);
    j["simulated_s"] = r.trial.metrics.simulated;
    j["scene"] = s.box_path;
    nlohmann::json arms = nlohmann::json::object();
    for (const ServedArmResult& a : r.arms) arms[a.name] = BoxArmJson(a);
    j["arms"] = arms;
    nlohmann::json unrouted = LinkStatsJson(r.unrouted);
    j["unrouted"] = {{"datagrams", unrouted["datagrams"]}, {"bad", unrouted["dropped"]["bad"]}};
  }
  j["controller"] = teleop::ControllerName(s.run.kind);
  j["gains"] = PalpationGainsJson(s.run.kind, s.run.gains);
  j["gains_source"] = o.run.gains.empty() ? "rtwin teleop design (optimum)" : o.run.gains;
  j["seed"] = o.run.common.seed;
  j["ended_by"] = r.ended_by;
  j["scheduler"] = r.scheduler;
  j["options"] = {{"scene", box ? "box" : "palpation"},
                  {"arms", s.arm_names},
                  {"listen", s.listen.ToString()},
                  {"reply", s.fixed_reply ? s.reply.ToString() : "the master's address"},
                  {"hold_timeout_ms", 1e3 * o.hold_timeout_s},
                  {"resume_packets", o.resume_packets},
                  {"duration_s", o.run.common.duration},
                  {"scale", o.run.common.scale},
                  {"master_rotation_wxyz", o.master_rotation_wxyz},
                  {"max_packet_bytes", o.limits.max_bytes},
                  {"max_packets_per_period", o.max_packets_per_period},
                  {"realtime_priority", o.realtime_priority}};
  j["wall_s"] = r.trial.wall_seconds;
  j["cpu_s"] = r.trial.cpu_seconds;
  j["real_time_factor"] = r.trial.metrics.simulated / std::max(1e-9, r.trial.wall_seconds);
  nlohmann::json units = MetricsUnitsJson();
  units.update(nlohmann::json{{"gains.kf", "1"},
                              {"gains.alpha", "1"},
                              {"options.scale", "m/m"},
                              {"options.master_rotation_wxyz", "1"},
                              {"options.max_packets_per_period", "count"},
                              {"options.resume_packets", "count"},
                              {"options.realtime_priority", "SCHED_FIFO priority (0: normal)"},
                              {"real_time_factor", "1"},
                              {"unrouted.*", "count"},
                              {"arms.*.*_periods", "count"}});
  j["units"] = units;
  RequireFiniteJson(j, "teleop serve: report.json");
  return j;
}

void WriteServeTrials(const ServeSession& s, const ServeResult& r,
                      const std::function<std::string(const std::string& name)>& file) {
  const std::string what = fmt::format("served session, controller {}", teleop::ControllerName(s.run.kind));
  if (s.box == nullptr) {
    const LinkStats& l = r.arms.at(0).link;
    WriteTrialCsv(file("trial.csv"), r.trial,
                  fmt::format("{}, sample {} mm, master {} ({})", what, s.run.depth, l.master_address,
                              teleop::MasterFormatName(l.format)));
    return;
  }
  for (const ServedArmResult& a : r.arms) {
    PalpationTrialResult one;
    one.samples = a.samples;
    WriteTrialCsv(file("trial_" + a.name + ".csv"), one,
                  fmt::format("{}, training box, {} arm, master {}", what, a.name, a.link.master_address));
  }
}

// ---- the reference master ----------------------------------------------
namespace {

// A recorded master trajectory: times, positions (world, m), F_h and phases.
struct Recording {
  std::vector<double> t;
  std::vector<Vec3> master_W, hand;
  std::vector<teleop::OperatorPhase> phase;
};

Recording ReadMasterRecording(const std::string& path) {
  const CsvTable csv = ReadCsv(path);
  const int ct = csv.RequireColumn("t");
  const int cx = csv.RequireColumn("master_x"), cy = csv.RequireColumn("master_y"), cz = csv.RequireColumn("master_z");
  const int hx = csv.RequireColumn("hand_fx"), hy = csv.RequireColumn("hand_fy"), hz = csv.RequireColumn("hand_fz");
  const int cp = csv.FindColumn("phase");
  Recording r;
  if (csv.rows.size() < 2) throw InputError(path, 0, 0, "a master recording needs at least 2 rows");
  if (csv.rows.size() > 2000000) throw InputError(path, 0, 0, "more than 2,000,000 rows");
  for (const CsvRow& row : csv.rows) {
    const double t = csv.Number(row, ct);
    if (!r.t.empty() && !(t > r.t.back())) csv.Fail(row, ct, "t must increase");
    r.t.push_back(t);
    r.master_W.emplace_back(csv.Number(row, cx), csv.Number(row, cy), csv.Number(row, cz));
    r.hand.emplace_back(csv.Number(row, hx), csv.Number(row, hy), csv.Number(row, hz));
    teleop::OperatorPhase ph = teleop::OperatorPhase::kFree;
    if (cp >= 0) {
      const std::string& w = row.fields[static_cast<std::size_t>(cp)];
      bool found = false;
      for (auto p : {teleop::OperatorPhase::kFree, teleop::OperatorPhase::kApproach, teleop::OperatorPhase::kScan,
                     teleop::OperatorPhase::kLift}) {
        if (w == teleop::PhaseName(p)) {
          ph = p;
          found = true;
        }
      }
      if (!found) csv.Fail(row, cp, "phase: one of free, approach, scan, lift");
    }
    r.phase.push_back(ph);
  }
  return r;
}

}  // namespace

ReferenceMasterResult RunReferenceMaster(const ReferenceMasterOptions& o, const volatile int* stop) {
  CheckRange(o.rate_hz, 10.0, 10000.0, "rate_hz", " Hz");
  if (!o.arm.empty() && o.arm != "left" && o.arm != "right") {
    throw OptionError("arm", fmt::format("left or right (got '{}')", o.arm));
  }
  if (o.realtime_priority < 0 || o.realtime_priority > 99) {
    throw OptionError("realtime_priority", fmt::format("must be in [0, 99] (got {})", o.realtime_priority));
  }
  // Past the longest session (1200 s) the time is never reached: a slip, since a
  // negative value is how one says never.
  if (!std::isfinite(o.stop_sending_at) || o.stop_sending_at > 1200.0) {
    throw OptionError("stop_sending_at", fmt::format("must be at most 1200 s, negative: never (got {})", o.stop_sending_at));
  }
  if (!std::isfinite(o.answer_wait_s) || o.answer_wait_s < 0.0 || o.answer_wait_s > 0.9 / o.rate_hz) {
    throw OptionError("answer_wait_s",
                      fmt::format("must be in [0, 0.9 / rate_hz] = [0, {:.6g}] s (got {})", 0.9 / o.rate_hz,
                                  o.answer_wait_s));
  }
  const UdpAddress server = ParseUdpAddress(o.server, "server");
  TeleopRunOptions ro = o.run;
  const double duration = ro.common.duration;
  CheckRange(duration, 1.0, kMaxServeSeconds, "duration", " s");
  ro.common.duration = std::min(duration, 60.0);
  TeleopRun run = PrepareTeleopRun(ro);
  run.trial = MakePalpationTrialOptions(o.run.common, run.kind, run.gains, o.run.common.seed);
  std::optional<Recording> rec;
  if (!o.replay_csv.empty()) rec = ReadMasterRecording(o.replay_csv);

  // The operator's plan from the scene, as the in-process trial makes it.
  const twin::PalpationScene& scene = *run.scene;
  twin::DataPtr data = twin::MakeData(scene.model.get());
  twin::ResetPalpation(scene, data.get());
  const Vec3 tip0 = twin::ProbeTipPosition(scene.probe, data.get());
  const twin::GelGeometry& gel = scene.gel;
  const int direction = PalpationTrialController::ScanDirection(run.trial);
  teleop::RemoteMaster master(teleop::PhantomModel(), run.trial, run.trial.seed, gel.p_WoGel_W, tip0,
                              teleop::MakeScanPlan(tip0, gel.p_WoGel_W, gel.long_axis_W, run.trial.scan_half_length,
                                                   direction));
  UdpSocket socket;
  ReferenceMasterResult r;
  std::vector<char> buffer(65536);
  std::optional<teleop::SlaveReply> newest;
  std::int64_t newest_arrival = 0;
  double last_echo = -std::numeric_limits<double>::infinity();
  Vec3 force = Vec3::Zero();
  const std::int64_t period_ns = static_cast<std::int64_t>(std::llround(1e9 / o.rate_hz));
  const double period = 1.0 / o.rate_hz;
  const std::int64_t answer_wait_ns = static_cast<std::int64_t>(std::llround(o.answer_wait_s * 1e9));
  r.scheduler = SetRealtime(o.realtime_priority);
  const std::int64_t t0 = MonotonicNs();
  std::uint64_t seq = 0;
  std::size_t rec_i = 0;
  // Replies are read as they come (timestamped on arrival, while the loop
  // waits for its next period) and at the start of each period.
  auto drain = [&] {
    for (int i = 0; i < 256; ++i) {
      UdpDatagram d;
      if (!socket.Receive(buffer.data(), buffer.size(), &d)) break;
      if (d.truncated) {
        ++r.bad_replies;
        continue;
      }
      const auto reply = teleop::ParseSlaveReply(std::string_view(buffer.data(), d.size));
      if (!reply) {
        ++r.bad_replies;
        continue;
      }
      ++r.replies;
      if (reply->hold) ++r.hold_replies;
      // The first answer to each packet: later replies (the server's rate
      // above ours, a hold) echo the same send time again.
      if (!reply->hold && reply->t_send_echo > last_echo) {
        r.rtt_ms.push_back(static_cast<float>(1e3 * (Seconds(d.arrival_ns) - reply->t_send_echo)));
        last_echo = reply->t_send_echo;
      }
      if (!newest || reply->t_reply >= newest->t_reply) {
        newest = reply;
        newest_arrival = d.arrival_ns;
      }
    }
  };
  for (std::int64_t k = 0;; ++k) {
    if (stop != nullptr && *stop) break;
    const double t = static_cast<double>(k) * period;
    if (t >= duration - 0.5 * period) break;
    drain();  // the newest reply's force is displayed until the next one
    if (newest) force = newest->force_M;
    teleop::MasterMessage packet;
    if (rec) {
      while (rec_i + 1 < rec->t.size() && rec->t[rec_i + 1] <= t) ++rec_i;
      const std::size_t j = std::min(rec_i + 1, rec->t.size() - 1);
      const double a = j == rec_i ? 0.0 : std::clamp((t - rec->t[rec_i]) / (rec->t[j] - rec->t[rec_i]), 0.0, 1.0);
      const Vec3 p_W = (1.0 - a) * rec->master_W[rec_i] + a * rec->master_W[j];
      packet.position_M = (p_W - gel.p_WoGel_W) / run.trial.scale;
      packet.hand_force = (1.0 - a) * rec->hand[rec_i] + a * rec->hand[j];
      packet.phase = rec->phase[rec_i];
    } else {
      std::optional<Vec3> seen;
      if (newest) seen = newest->tip_W;
      master.Sense(t, seen, &packet);
    }
    const bool sending = o.stop_sending_at < 0.0 || t < o.stop_sending_at;
    if (sending) {
      packet.seq = seq++;
      packet.arm = o.arm;
      const std::int64_t now = MonotonicNs();
      packet.t_send = Seconds(now);
      if (newest) {
        packet.echo_t_reply = newest->t_reply;
        packet.echo_held_s = Seconds(now - newest_arrival);
      }
      if (socket.Send(server, teleop::FormatMasterMessage(packet))) {
        ++r.sent;
        if (o.sent_counter != nullptr) o.sent_counter->fetch_add(1);
      } else {
        ++r.send_failed;
      }
    }
    // Wait (a part of the period) for the answer to this very packet, so
    // that the device steps with the force of its own position when the link
    // is fast enough: the loop the in-process trial closes. Else the newest.
    if (sending && answer_wait_ns > 0) {
      const std::int64_t until = std::min(t0 + k * period_ns + answer_wait_ns, t0 + (k + 1) * period_ns);
      for (std::int64_t now = MonotonicNs(); now < until; now = MonotonicNs()) {
        if (newest && newest->seq && *newest->seq == *packet.seq) break;
        if (socket.WaitReadable(until - now)) drain();
      }
      if (newest && newest->seq && *newest->seq == *packet.seq) ++r.answered_in_period;
    }
    if (newest) force = newest->force_M;
    if (!rec) master.Actuate(force);
    ++r.periods;
    const std::int64_t deadline = t0 + (k + 1) * period_ns;
    if (MonotonicNs() > deadline) {
      ++r.overruns;
      continue;
    }
    for (std::int64_t now = MonotonicNs(); now < deadline && !(stop != nullptr && *stop); now = MonotonicNs()) {
      if (socket.WaitReadable(deadline - now)) drain();
    }
  }
  r.wall_s = Seconds(MonotonicNs() - t0);
  ClearRealtime(o.realtime_priority);
  return r;
}

nlohmann::json ReferenceMasterJson(const ReferenceMasterOptions& o, const ReferenceMasterResult& r) {
  nlohmann::json j = {{"server", o.server},
                      {"rate_hz", o.rate_hz},
                      {"source", o.replay_csv.empty() ? "simulated operator" : o.replay_csv},
                      {"sent", r.sent},
                      {"send_failed", r.send_failed},
                      {"replies", r.replies},
                      {"bad_replies", r.bad_replies},
                      {"hold_replies", r.hold_replies},
                      {"answered_in_period", r.answered_in_period},
                      {"answer_wait_ms", 1e3 * o.answer_wait_s},
                      {"periods", r.periods},
                      {"overruns", r.overruns},
                      {"round_trip_ms", Distribution(r.rtt_ms)},
                      {"wall_s", r.wall_s},
                      {"scheduler", r.scheduler},
                      {"units", {{"sent", "count"},
                                 {"send_failed", "count"},
                                 {"replies", "count"},
                                 {"bad_replies", "count"},
                                 {"hold_replies", "count"},
                                 {"answered_in_period", "count"},
                                 {"overruns", "count"}}}};
  RequireFiniteJson(j, "reference master: report");
  return j;
}

}  // namespace rtw::experiments
