#include "experiments/teleop_serve.h"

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

#include "src/base/cpu_clock.h"
#include "src/base/csv.h"
#include "src/base/errors.h"
#include "src/base/json_file.h"
#include "twin/model.h"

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

// The master side of a served trial: the newest packet of the network's
// master, the server's clutch, the slave half of the controller
// (teleop::RemoteSlave) and the heartbeat hold. Reads the socket at the
// start of each period and replies at its end.
class ServedMaster : public teleop::MasterSide {
 public:
  ServedMaster(ServeSession& s, const Vec3& neutral_W, const Vec3& tip0_W, double period, LinkStats* stats,
               std::vector<HoldEvent>* holds)
      : s_(s),
        o_(s.options),
        trial_(s.run.trial),
        neutral_W_(neutral_W),
        R_WM_(Rotation(s.options.master_rotation_wxyz)),
        period_(period),
        clutch_(s.run.trial.scale),
        slave_(teleop::PhantomModel(), s.run.trial.controller, s.run.trial.gains, period,
               s.run.trial.bilateral.master.velocity_cutoff_hz),
        sensor_(s.run.trial.sensor, teleop::MixSeed(s.run.trial.seed, 2)),
        stats_(stats),
        holds_(holds),
        command_W_(tip0_W),
        x_B_((tip0_W - neutral_W) / s.run.trial.scale) {
    slave_.Reset(x_B_);
    last_.master_W = last_.command_prev_W = last_.command_W = tip0_W;
    buffer_.resize(o_.limits.max_bytes + 1);
  }

  // Waits for the first valid packet (the session's clock starts at its
  // arrival); false when none came within wait_s or *stop was set.
  bool WaitForStream(const volatile int* stop) {
    const std::int64_t end = MonotonicNs() + static_cast<std::int64_t>(o_.wait_s * kNsPerS);
    while (!(stop != nullptr && *stop)) {
      const std::int64_t now = MonotonicNs();
      if (now >= end) return false;
      s_.socket->WaitReadable(std::min<std::int64_t>(end - now, 100000000LL));
      Drain();
      if (have_packet_) {
        // The periods start a quarter period after the first packet came:
        // a master at the loop's rate has its packet in before the period
        // that reads it (not a few microseconds after).
        t0_ns_ = newest_arrival_ + static_cast<std::int64_t>(0.25 * period_ * kNsPerS);
        return true;
      }
    }
    return false;
  }
  std::int64_t t0_ns() const { return t0_ns_; }

  const teleop::TeleoperatorPeriod& Step(double t, const Vec3& tip_W, const Vec3& env_force_W) override {
    const std::int64_t seq_before = accepted_count_;
    Drain();
    const std::int64_t now = MonotonicNs();
    const Vec3 sensed = sensor_.Update(t, env_force_W);
    last_.sensed_force = sensed;
    last_.command_prev_W = command_W_;
    const bool fresh = accepted_count_ > seq_before;
    if (fresh) ++stats_->used;

    // The heartbeat: a live stream silent for hold_timeout_s holds.
    if (state_ == State::kLive && Seconds(now - newest_arrival_) > o_.hold_timeout_s) {
      state_ = State::kHold;
      slave_.Hold();
      holds_->push_back({t, -1.0, 1e3 * Seconds(now - newest_arrival_)});
      fresh_run_ = 0;
    }
    if (state_ != State::kLive && fresh_run_ >= (state_ == State::kWaiting ? 1 : o_.resume_packets)) {
      // (Re-)engage on the newest position: no jump of the slave.
      clutch_.Engage(R_WM_ * newest_.position_M, command_W_);
      x_B_ = (command_W_ - neutral_W_) / trial_.scale;
      slave_.Reset(x_B_);
      if (state_ == State::kHold && !holds_->empty()) holds_->back().t_end = t;
      state_ = State::kLive;
    }
    if (state_ == State::kLive) {
      x_B_ = (clutch_.ToSlave(R_WM_ * newest_.position_M) - neutral_W_) / trial_.scale;
      // The master's position of this period, mapped to the slave (as the
      // in-process trial's master_W: the position its packet carries).
      last_.master_W = neutral_W_ + trial_.scale * x_B_;
      std::optional<Vec3> v;
      if (newest_.velocity_M) v = R_WM_ * *newest_.velocity_M;
      slave_.Step(x_B_, v, env_force_W, sensed);
      command_W_ = neutral_W_ + trial_.scale * slave_.command_M();
      force_B_ = slave_.display_force();
      last_.hand_force = newest_.hand_force ? Vec3(R_WM_ * *newest_.hand_force) : Vec3(-force_B_);
    } else {
      force_B_.setZero();
      last_.hand_force = Vec3::Zero();
      last_.master_W = neutral_W_ + trial_.scale * x_B_;
    }
    last_.command_W = command_W_;
    last_.phase = newest_.phase.value_or(TimelinePhase(trial_.op, t));
    Reply(t, tip_W);
    return last_;
  }
  const teleop::TeleoperatorPeriod& last() const override { return last_; }
  const Vec3& master_position() const override { return x_B_; }
  bool holding() const { return state_ != State::kLive; }

 private:
  enum class State { kWaiting, kLive, kHold };

  void Drain() {
    for (int i = 0; i < o_.max_packets_per_period; ++i) {
      UdpDatagram d;
      if (!s_.socket->Receive(buffer_.data(), buffer_.size(), &d)) return;
      ++stats_->datagrams;
      if (d.truncated || d.size > o_.limits.max_bytes) {
        ++stats_->bad[static_cast<int>(teleop::PacketError::kTooLarge)];
        continue;
      }
      if (have_packet_ && state_ != State::kHold && !(d.from == peer_)) {
        ++stats_->foreign;  // one master per stream
        continue;
      }
      const teleop::ParsedPacket p =
          teleop::ParseMasterPacket(std::string_view(buffer_.data(), d.size), o_.limits);
      if (!p.ok()) {
        ++stats_->bad[static_cast<int>(p.error)];
        if (last_bad_detail_.empty()) last_bad_detail_ = p.detail;
        continue;
      }
      const teleop::MasterMessage& m = p.message;
      if (have_packet_ && !(d.from == peer_)) {
        // A new master after a hold: a new stream, its own ordering.
        have_packet_ = false;
        stats_->have_seq = false;
      }
      if (have_packet_) {
        if (m.seq && newest_.seq) {
          if (*m.seq == *newest_.seq) {
            ++stats_->duplicate;
            continue;
          }
          if (*m.seq < *newest_.seq) {
            ++stats_->out_of_order;
            continue;
          }
        } else if (!(m.t_send > newest_.t_send)) {
          ++stats_->out_of_order;
          continue;
        }
        const double gap_ms = 1e3 * Seconds(d.arrival_ns - newest_arrival_);
        stats_->interarrival_ms.push_back(static_cast<float>(gap_ms));
        // The silence before a packet decides whether it continues a fresh stream.
        fresh_run_ = gap_ms <= 1e3 * o_.hold_timeout_s ? fresh_run_ + 1 : 1;
      } else {
        fresh_run_ = 1;
        stats_->format = m.format;
        stats_->master_address = d.from.ToString();
      }
      // One-way delay up to a constant (the clocks' offset): its variation
      // is the jitter; beyond the fastest packet's by a period is late.
      const double transit = Seconds(d.arrival_ns) - m.t_send;
      min_transit_ = std::min(min_transit_, transit);
      transits_.push_back(transit);
      if (m.seq) {
        if (!stats_->have_seq) {
          stats_->first_seq = *m.seq;
          stats_->have_seq = true;
        }
        stats_->last_seq = std::max(stats_->last_seq, *m.seq);
        ++seq_count_;
      }
      if (m.echo_t_reply) {
        const double rtt = Seconds(d.arrival_ns) - *m.echo_t_reply - m.echo_held_s;
        if (rtt >= 0.0 && rtt < 60.0) stats_->rtt_ms.push_back(static_cast<float>(1e3 * rtt));
      }
      newest_ = m;
      newest_arrival_ = d.arrival_ns;
      peer_ = d.from;
      have_packet_ = true;
      ++accepted_count_;
      ++stats_->accepted;
    }
  }

  void Reply(double t, const Vec3& tip_W) {
    if (!have_packet_) return;
    teleop::SlaveReply r;
    r.seq = newest_.seq;
    r.t_send_echo = newest_.t_send;
    r.t_reply = Seconds(MonotonicNs());
    r.t = t;
    r.force_M = R_WM_.transpose() * force_B_;
    r.tip_W = tip_W;
    r.hold = state_ != State::kLive;
    const UdpAddress& to = s_.fixed_reply ? s_.reply : peer_;
    if (s_.socket->Send(to, teleop::FormatSlaveReply(r, newest_.format))) {
      ++stats_->replies;
    } else {
      ++stats_->replies_failed;
    }
  }

 public:
  // The figures that need the whole session.
  void Finish() {
    for (double tr : transits_) {
      const double v = tr - min_transit_;
      stats_->transit_variation_ms.push_back(static_cast<float>(1e3 * v));
      if (v > period_) ++stats_->late;
    }
    if (stats_->have_seq) {
      const std::int64_t span = static_cast<std::int64_t>(stats_->last_seq - stats_->first_seq) + 1;
      stats_->lost = std::max<std::int64_t>(0, span - seq_count_);
    }
  }
  const std::string& first_bad_detail() const { return last_bad_detail_; }

 private:
  ServeSession& s_;
  const ServeOptions& o_;
  const TrialOptions& trial_;
  Vec3 neutral_W_;
  Eigen::Matrix3d R_WM_;
  double period_;
  teleop::Clutch clutch_;
  teleop::RemoteSlave slave_;
  teleop::ForceSensorModel sensor_;
  LinkStats* stats_;
  std::vector<HoldEvent>* holds_;
  std::vector<char> buffer_;
  State state_ = State::kWaiting;
  bool have_packet_ = false;
  teleop::MasterMessage newest_;
  std::int64_t newest_arrival_ = 0, t0_ns_ = 0, accepted_count_ = 0, seq_count_ = 0;
  int fresh_run_ = 0;
  UdpAddress peer_;
  double min_transit_ = std::numeric_limits<double>::infinity();
  std::vector<double> transits_;
  Vec3 command_W_, x_B_, force_B_ = Vec3::Zero();
  teleop::TeleoperatorPeriod last_;
  std::string last_bad_detail_;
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
  CheckRange(c.duration, 1.0, kMaxServeSeconds, "duration", " s");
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
  // The run's checks (the trial's timeline is the session's duration).
  TeleopRunOptions ro = o.run;
  ro.common.duration = std::min(c.duration, 60.0);
  s.run = PrepareTeleopRun(ro);
  s.run.trial = MakePalpationTrialOptions(c, s.run.kind, s.run.gains, c.seed);
  if (std::abs(s.run.scene->model->opt.timestep - 1e-3) > 1e-9) {
    throw InputError(s.run.scene_path, 0, 0, "teleop serve: the scene's timestep must be 1 ms");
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

ServeResult RunServe(ServeSession& s, const volatile int* stop,
                     const std::function<void(double, const LinkStats&)>& progress) {
  ServeResult r;
  const twin::PalpationScene& scene = *s.run.scene;
  twin::InstallWarningHandler();
  const mjModel* model = scene.model.get();
  twin::DataPtr data = twin::MakeData(model);
  twin::ResetPalpation(scene, data.get());
  const double period = model->opt.timestep;
  const Vec3 tip0 = twin::ProbeTipPosition(scene.probe, data.get());
  auto master = std::make_unique<ServedMaster>(s, scene.gel.p_WoGel_W, tip0, period, &r.link, &r.holds);
  ServedMaster* served = master.get();
  PalpationTrialController ctrl(scene, s.run.trial, std::move(master), /*record=*/true);
  if (!served->WaitForStream(stop)) {
    r.ended_by = (stop != nullptr && *stop) ? "signal" : "no_master";
    r.trial.metrics = ctrl.Metrics();
    r.trial.metrics.run = {twin::StopReason::kControllerStop, 0.0, "no master packet"};
    served->Finish();
    return r;
  }
  r.scheduler = SetRealtime(s.options.realtime_priority);
  twin::SteppingLoop loop(model, data.get(), {scene.arm}, &ctrl);
  loop.StartHere();
  const std::int64_t t0 = served->t0_ns();
  SleepUntilNs(t0, stop);
  const std::int64_t period_ns = static_cast<std::int64_t>(std::llround(period * 1e9));
  std::int64_t k = 0, wake = t0;
  const double c0 = ThreadCpuSeconds();
  double next_progress = 1.0;
  auto pace = [&] {
    ++k;
    const std::int64_t deadline = t0 + k * period_ns;
    const std::int64_t now = MonotonicNs();
    ++r.link.periods;
    r.link.work_ms.push_back(static_cast<float>(1e-6 * static_cast<double>(now - wake)));
    if (now > deadline) {
      ++r.link.overruns;
      r.link.max_overrun_ms = std::max(r.link.max_overrun_ms, 1e-6 * static_cast<double>(now - deadline));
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
      progress(loop.time(), r.link);
      next_progress += 1.0;
    }
  }
  if (!run.reached_end()) r.ended_by = run.reason == twin::StopReason::kFault ? "fault" : "unstable";
  r.link.wall_s = Seconds(MonotonicNs() - t0);
  ClearRealtime(s.options.realtime_priority);
  served->Finish();
  r.trial.metrics = ctrl.Metrics();
  r.trial.metrics.run = run;
  r.trial.metrics.simulated = loop.time();
  if (r.trial.metrics.stable()) {
    const int answer = teleop::ObserverAnswer(s.run.trial.observer, r.trial.metrics.felt_stiffness[0],
                                              r.trial.metrics.felt_stiffness[1],
                                              teleop::MixSeed(s.run.trial.seed, 5));
    r.trial.metrics.answer = answer;
    r.trial.metrics.correct = answer == r.trial.metrics.rod_side;
  }
  r.trial.samples = ctrl.samples();
  r.trial.wall_seconds = r.link.wall_s;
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
  return {{"master_address", l.master_address},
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

nlohmann::json ServeReport(const ServeSession& s, const ServeResult& r) {
  nlohmann::json j = MetricsJson(r.trial.metrics);
  const ServeOptions& o = s.options;
  j["controller"] = teleop::ControllerName(s.run.kind);
  j["sample_depth_mm"] = s.run.depth;
  j["scene"] = s.run.scene_path;
  j["gains"] = PalpationGainsJson(s.run.kind, s.run.gains);
  j["gains_source"] = o.run.gains.empty() ? "rtwin teleop design (optimum)" : o.run.gains;
  j["seed"] = o.run.common.seed;
  j["ended_by"] = r.ended_by;
  j["scheduler"] = r.scheduler;
  j["link"] = LinkStatsJson(r.link);
  nlohmann::json holds = nlohmann::json::array();
  for (const HoldEvent& h : r.holds) {
    holds.push_back({{"t_start_s", h.t_start},
                     {"t_end_s", h.t_end >= 0.0 ? nlohmann::json(h.t_end) : nlohmann::json(nullptr)},
                     {"silent_ms", h.silent_ms}});
  }
  j["holds"] = holds;
  j["options"] = {{"listen", s.listen.ToString()},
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
  j["units"] = "lengths mm, forces N, stiffness N/mm, time s; link times ms";
  RequireFiniteJson(j, "teleop serve: report.json");
  return j;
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
  if (o.realtime_priority < 0 || o.realtime_priority > 99) {
    throw OptionError("realtime_priority", fmt::format("must be in [0, 99] (got {})", o.realtime_priority));
  }
  if (!std::isfinite(o.stop_sending_at)) throw OptionError("stop_sending_at", "must be a finite number");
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
      const std::int64_t now = MonotonicNs();
      packet.t_send = Seconds(now);
      if (newest) {
        packet.echo_t_reply = newest->t_reply;
        packet.echo_held_s = Seconds(now - newest_arrival);
      }
      if (socket.Send(server, teleop::FormatMasterMessage(packet))) {
        ++r.sent;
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
                      {"units", "times ms unless named _s"}};
  RequireFiniteJson(j, "reference master: report");
  return j;
}

}  // namespace rtw::experiments
