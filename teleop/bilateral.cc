#include "rtwin/teleop/bilateral.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/control/discrete.h"

namespace rtw::teleop {

ImpedanceAxes::ImpedanceAxes(double m, double b, double k, double period) {
  if (!(m > 0.0) || !(b >= 0.0) || !(k >= 0.0) || !(period > 0.0)) {
    throw std::invalid_argument("ImpedanceAxes: need m > 0, b >= 0, k >= 0, period > 0");
  }
  Eigen::MatrixXd a(2, 2), bb(2, 1), c = Eigen::MatrixXd::Identity(2, 2), d = Eigen::MatrixXd::Zero(2, 1);
  a << 0.0, 1.0, -k / m, -b / m;
  bb << 0.0, 1.0 / m;
  d_ = control::DiscretizeZoh(control::StateSpace(a, bb, c, d), period);
  ad_ = d_.A;
  bd_ = d_.B.col(0);
}

void ImpedanceAxes::Step(const Vec3& force) {
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector2d s = ad_ * Eigen::Vector2d(x_[i], v_[i]) + bd_ * force[i];
    x_[i] = s[0];
    v_[i] = s[1];
  }
}

void ImpedanceAxes::Reset(const Vec3& x, const Vec3& v) {
  x_ = x;
  v_ = v;
}

double Quantize(double x, double q) { return q > 0.0 ? q * std::round(x / q) : x; }
Vec3 Quantize(const Vec3& x, double q) { return {Quantize(x[0], q), Quantize(x[1], q), Quantize(x[2], q)}; }

MasterDevice::MasterDevice(const Axis& axis, double k_hop, double tau_hop, const MasterOptions& opt)
    : opt_(opt),
      k_hop_(k_hop),
      tau_hop_(tau_hop),
      axes_(axis.M, axis.B + k_hop * tau_hop, axis.K + k_hop, opt.period) {
  if (opt.velocity_cutoff_hz > 0.0) {
    filter_a_ = std::exp(-2.0 * std::numbers::pi * opt.velocity_cutoff_hz * opt.period);
  }
}

void MasterDevice::Reset(const Vec3& x) {
  axes_.Reset(x, Vec3::Zero());
  last_encoder_ = Encoder();
  v_est_.setZero();
}

void MasterDevice::Step(const Vec3& intent_force, const Vec3& motor_force) {
  axes_.Step(intent_force + motor_force);
  const Vec3 e = Encoder();
  const Vec3 raw = (e - last_encoder_) / opt_.period;
  last_encoder_ = e;
  v_est_ = filter_a_ * v_est_ + (1.0 - filter_a_) * raw;
}

Vec3 MasterDevice::HandForce(const Vec3& intent_force) const {
  return intent_force - k_hop_ * (position() + tau_hop_ * velocity());
}

void Clutch::Engage(const Vec3& master, const Vec3& slave) {
  origin_master_ = master;
  origin_slave_ = slave;
  engaged_ = true;
}

Vec3 Clutch::ToSlave(const Vec3& master) const {
  if (!engaged_) return hold_;
  return origin_slave_ + scale_ * (master - origin_master_);
}

Vec3 Clutch::ToMaster(const Vec3& slave) const { return origin_master_ + (slave - origin_slave_) / scale_; }

ForceSensorModel::ForceSensorModel(const ForceSensorOptions& opt, std::uint64_t seed) : opt_(opt), rng_(seed) {
  if (!(opt.rate_hz > 0.0) || !(opt.delay >= 0.0) || !(opt.quantum >= 0.0) || !(opt.noise_sd >= 0.0)) {
    throw std::invalid_argument("force sensor: need rate > 0 and delay, quantum, noise >= 0");
  }
}

Vec3 ForceSensorModel::Update(double t, const Vec3& true_force) {
  const double dt = 1.0 / opt_.rate_hz;
  // Take the samples whose instants have come (at most one per tick at 540 Hz
  // against 1 kHz; a slower loop takes each due instant with the value now).
  while (next_sample_ * dt <= t + 1e-12) {
    Vec3 v = true_force;
    if (opt_.noise_sd > 0.0) {
      for (int i = 0; i < 3; ++i) v[i] += opt_.noise_sd * noise_(rng_);
    }
    pending_.push_back({next_sample_ * dt + opt_.delay, Quantize(v, opt_.quantum)});
    ++next_sample_;
  }
  while (!pending_.empty() && pending_.front().first <= t + 1e-12) {
    out_ = pending_.front().second;
    pending_.pop_front();
  }
  return out_;
}

Accelerometer::Accelerometer(const KalmanParameters& k, std::uint64_t seed)
    : a_(std::exp(-2.0 * std::numbers::pi * k.lambda_acc_hz * k.T)),
      sd_(k.rho / std::sqrt(k.T)),
      quantum_(k.d_acc),
      rng_(seed) {}

Vec3 Accelerometer::Update(const Vec3& acceleration) {
  state_ = a_ * state_ + (1.0 - a_) * acceleration;
  Vec3 y = state_;
  for (int i = 0; i < 3; ++i) y[i] += sd_ * noise_(rng_);
  return Quantize(y, quantum_);
}

void ValidateChannel(const ChannelOptions& c) {
  if (!std::isfinite(c.delay) || c.delay < 0.0) {
    throw std::invalid_argument(fmt::format("channel delay: must be a finite number >= 0 (got {})", c.delay));
  }
  if (!std::isfinite(c.jitter) || c.jitter < 0.0) {
    throw std::invalid_argument(fmt::format("channel jitter: must be a finite number >= 0 (got {})", c.jitter));
  }
  if (!std::isfinite(c.loss) || c.loss < 0.0 || c.loss >= 1.0) {
    throw std::invalid_argument(fmt::format("channel loss: must be in [0, 1) (got {})", c.loss));
  }
}

const char* ControllerName(ControllerKind k) {
  switch (k) {
    case ControllerKind::kPerr: return "perr";
    case ControllerKind::kKff: return "kff";
    case ControllerKind::kPff: return "pff";
    case ControllerKind::kProbe: return "probe";
  }
  return "?";
}

std::optional<ControllerKind> ParseController(const std::string& s) {
  for (ControllerKind k : {ControllerKind::kPerr, ControllerKind::kKff, ControllerKind::kPff, ControllerKind::kProbe}) {
    if (s == ControllerName(k)) return k;
  }
  return std::nullopt;
}

Architecture ControllerArchitecture(ControllerKind k) {
  switch (k) {
    case ControllerKind::kPerr: return Architecture::kPerr;
    case ControllerKind::kKff: return Architecture::kKff;
    case ControllerKind::kPff: return Architecture::kPff;
    case ControllerKind::kProbe: break;
  }
  throw std::invalid_argument("the probe controller has no two-port architecture");
}

Axis ProbeAxis(const Axis& master) { return Axis{master.M, master.B, 0.0, 0.0}; }

Bilateral::Bilateral(const Model& m, ControllerKind kind, const Gains& gains, const BilateralOptions& opt,
                     std::uint64_t seed)
    : kind_(kind),
      gains_(gains),
      opt_(opt),
      master_(kind == ControllerKind::kProbe ? ProbeAxis(m.master) : m.master, opt.k_hop, opt.tau_hop, opt.master),
      slave_(m.slave.M, m.slave.B + m.slave.Dx, m.slave.K, opt.master.period),
      to_slave_(opt.channel, seed ^ 0x9e3779b97f4a7c15ULL),
      to_master_(opt.channel, seed ^ 0xc2b2ae3d27d4eb4fULL) {
  ValidateChannel(opt.channel);
  if (kind != ControllerKind::kProbe) ValidateGains(gains);
}

void Bilateral::Reset(const Vec3& x) {
  master_.Reset(x);
  slave_.Reset(x, Vec3::Zero());
  master_rest_ = {master_.Encoder(), Vec3::Zero()};
  slave_rest_ = {x, Vec3::Zero(), Vec3::Zero()};
}

const Vec3& Bilateral::master_position() const { return master_.position(); }
const Vec3& Bilateral::slave_position() const {
  return kind_ == ControllerKind::kProbe ? master_.position() : slave_.position();
}
const Vec3& Bilateral::slave_velocity() const {
  return kind_ == ControllerKind::kProbe ? master_.velocity() : slave_.velocity();
}

void Bilateral::Step(double t, const Vec3& intent_force, const Vec3& env_force, const Vec3& sensed_force) {
  hand_force_ = master_.HandForce(intent_force);
  if (kind_ == ControllerKind::kProbe) {
    f_mc_.setZero();
    f_sc_.setZero();
    master_.Step(intent_force, env_force);  // the contact force acts on the hand-held probe
    return;
  }
  const double kp = gains_.kp, kd = gains_.kd, a = gains_.alpha;
  // Packets of this period; what arrives is the newest one through the channel.
  const MasterPacket mp{master_.Encoder(), master_.VelocityEstimate()};
  const SlavePacket sp{slave_.position(), slave_.velocity(), sensed_force};
  to_slave_.Send(t, mp);
  to_master_.Send(t, sp);
  const MasterPacket& mr = to_slave_.Receive(t, master_rest_);
  const SlavePacket& sr = to_master_.Receive(t, slave_rest_);
  // Slave side: position controller on the (received) master position.
  f_sc_ = kp * (mr.x - slave_.position()) + kd * (mr.v - slave_.velocity());
  // Master side: force feedback from the position error and/or the sensor.
  const Vec3 c_err = kp * (mp.x - sr.x) + kd * (mp.v - sr.v);
  f_mc_ = gains_.kf * (-(1.0 - a) * c_err + a * sr.f);
  master_.Step(intent_force, f_mc_);
  slave_.Step(f_sc_ + env_force);
}

const char* PhaseName(OperatorPhase p) {
  switch (p) {
    case OperatorPhase::kFree: return "free";
    case OperatorPhase::kApproach: return "approach";
    case OperatorPhase::kScan: return "scan";
    case OperatorPhase::kLift: return "lift";
  }
  return "?";
}

Vec3 MinJerk(const Vec3& a, const Vec3& b, double s) {
  s = std::clamp(s, 0.0, 1.0);
  const double h = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
  return a + h * (b - a);
}

Operator::Operator(const OperatorOptions& opt, const ScanPlan& plan, std::uint64_t seed)
    : opt_(opt), plan_(plan), rng_(seed) {
  if (!(opt.t_free > 0.0 && opt.t_free < opt.t_scan && opt.t_scan < opt.t_lift && opt.t_lift <= opt.duration)) {
    throw std::invalid_argument("operator: need 0 < t_free < t_scan < t_lift <= duration");
  }
  if (!(opt.k_hop >= 0.0) || !(opt.target_force >= 0.0)) {
    throw std::invalid_argument("operator: k_hop and target_force must be >= 0");
  }
  std::uniform_real_distribution<double> u(0.0, 1.0);
  tremor_hz_ = 8.0 + 4.0 * u(rng_);
  for (double& p : tremor_phase_) p = 2.0 * std::numbers::pi * u(rng_);
}

OperatorPhase Operator::Phase(double t) const {
  if (t < opt_.t_free) return OperatorPhase::kFree;
  if (t < opt_.t_scan) return OperatorPhase::kApproach;
  if (t < opt_.t_lift) return OperatorPhase::kScan;
  return OperatorPhase::kLift;
}

Vec3 Operator::IntentForce(double t, const Vec3& felt_force, const std::optional<Vec3>& seen) {
  const double dt = first_ ? 0.0 : t - last_t_;
  last_t_ = t;
  const OperatorPhase ph = Phase(t);
  // Force loop: the push is -F_h,z; push too weak -> intend deeper.
  if (ph == OperatorPhase::kApproach || ph == OperatorPhase::kScan) {
    const double push = -felt_force.z();
    depth_offset_ -= opt_.force_gain * (opt_.target_force - push) * dt;
    depth_offset_ = std::clamp(depth_offset_, -0.015, 0.006);  // m
  }
  Vec3 x;
  const double half = 0.5 * opt_.t_free;
  const Vec3 down = Vec3(0.0, 0.0, 1.0);
  if (ph == OperatorPhase::kFree) {
    x = t < half ? MinJerk(plan_.start, plan_.waypoint, t / half)
                 : MinJerk(plan_.waypoint, plan_.above, (t - half) / half);
  } else if (ph == OperatorPhase::kApproach) {
    x = MinJerk(plan_.above, plan_.scan_from, (t - opt_.t_free) / (0.6 * (opt_.t_scan - opt_.t_free)));
    x += depth_offset_ * down;
  } else if (ph == OperatorPhase::kScan) {
    // There and back: each half is scanned in both directions.
    const double s = (t - opt_.t_scan) / (opt_.t_lift - opt_.t_scan);
    const double tri = s < 0.5 ? 2.0 * s : 2.0 - 2.0 * s;
    x = plan_.scan_from + tri * (plan_.scan_to - plan_.scan_from);
    const double ramp = std::min(1.0, (t - opt_.t_scan) / 0.5);
    x += (depth_offset_ - ramp * opt_.palpation_amplitude *
                              std::sin(2.0 * std::numbers::pi * opt_.palpation_hz * (t - opt_.t_scan))) * down;
  } else {
    const Vec3 end = plan_.scan_from + depth_offset_ * down;
    x = MinJerk(end, end + opt_.lift_height * down, (t - opt_.t_lift) / std::max(1e-3, opt_.duration - opt_.t_lift));
  }
  // Visual correction of the plan by the seen probe position.
  if (seen && dt > 0.0) {
    const Vec3 err = x - *seen;
    const int axes = ph == OperatorPhase::kFree ? 3 : 2;
    for (int i = 0; i < axes; ++i) visual_[i] += opt_.visual_gain * err[i] * dt;
    for (int i = 0; i < 3; ++i) visual_[i] = std::clamp(visual_[i], -0.030, 0.030);  // m
  }
  x += visual_;
  // Tremor (a displacement at 8-12 Hz) and low-passed force noise.
  for (int i = 0; i < 3; ++i) {
    x[i] += opt_.tremor_amplitude * std::sin(2.0 * std::numbers::pi * tremor_hz_ * t + tremor_phase_[i]);
  }
  if (opt_.noise_sd > 0.0 && dt > 0.0) {
    const double a = std::exp(-2.0 * std::numbers::pi * 5.0 * dt);
    const double g = opt_.noise_sd * std::sqrt(1.0 - a * a);
    for (int i = 0; i < 3; ++i) noise_[i] = a * noise_[i] + g * normal_(rng_);
  }
  const Vec3 v = first_ || dt <= 0.0 ? Vec3::Zero() : Vec3((x - last_x_int_) / dt);
  first_ = false;
  last_x_int_ = x;
  x_int_ = x;
  return opt_.k_hop * (x + opt_.tau_hop * v) + noise_;
}

double ObserverSigma(const ObserverOptions& o) {
  constexpr double kZ75 = 0.6744897501960817;  // the 75th percentile of N(0, 1)
  return o.weber / (std::sqrt(2.0) * kZ75);
}

int ObserverAnswer(const ObserverOptions& o, double k_minus, double k_plus, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  const double s = ObserverSigma(o);
  const double pm = k_minus * (1.0 + s * n(rng));
  const double pp = k_plus * (1.0 + s * n(rng));
  return pp > pm ? +1 : -1;
}

double Slope(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = std::min(x.size(), y.size());
  if (n < 3) return 0.0;
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < n; ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= n;
  my /= n;
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
  }
  return sxx > 0.0 ? sxy / sxx : 0.0;
}

}  // namespace rtw::teleop
