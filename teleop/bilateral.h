// The 3-axis teleoperator of the palpation experiment (rtw::teleop;
// docs/teleop.md, "Teleoperation in the twin"): the Phantom 1.5 master
// (eq. 4.47 per axis, discretised exactly with a zero-order hold at the
// control rate, encoder quantisation), the operator (arm impedance Z_hop of
// 4.49, intent, tremor, seeded noise), the slave force-sensor signal model,
// a communication channel, motion scaling with a clutch, and the bilateral
// controllers PERR / KFF / P+FF of spec section 2 plus the ideal `probe`.
//
// Units SI (m, N, s; stiffness N/m, damping N s/m), in the master's frame,
// whose axes are the slave world's axes (z up). Pure models: no MuJoCo here
// (experiments/palpation_trial.h couples them to the twin).
#ifndef RTW_TELEOP_BILATERAL_H_
#define RTW_TELEOP_BILATERAL_H_

#include <cstdint>
#include <deque>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "rtwin/control/state_space.h"
#include "rtwin/teleop/model.h"
#include "rtwin/teleop/two_port.h"

namespace rtw::teleop {

using Vec3 = Eigen::Vector3d;

// Three identical decoupled axes m x'' + b x' + k x = u, advanced exactly over
// one period of a zero-order-held force u (control::DiscretizeZoh); m kg,
// b N s/m, k N/m. State per axis (x m, v m/s).
class ImpedanceAxes {
 public:
  ImpedanceAxes(double m, double b, double k, double period);
  void Step(const Vec3& force);
  void Reset(const Vec3& x, const Vec3& v);
  const Vec3& position() const { return x_; }
  const Vec3& velocity() const { return v_; }
  // The per-axis discrete model (input force N, outputs x m and v m/s).
  const control::StateSpace& discrete() const { return d_; }

 private:
  control::StateSpace d_;
  Eigen::Matrix2d ad_;
  Eigen::Vector2d bd_;
  Vec3 x_ = Vec3::Zero(), v_ = Vec3::Zero();
};

// x rounded to the nearest multiple of q (q <= 0: unchanged).
double Quantize(double x, double q);
Vec3 Quantize(const Vec3& x, double q);

// The Phantom master with the operator's hand on it. The hand couples through
// Z_hop = k_hop (tau_hop s + 1) (spec 1: F_h = F_h* - Z_hop x_m), which is part
// of the continuous plant that is discretised, so the hand-device coupling is
// exact too: (M s^2 + (B + k_hop tau_hop) s + K + k_hop) x_m = F_h* + F_mc.
// k_hop = 0 gives the bare device of eq. 4.47.
struct MasterOptions {
  double period = 1e-3;           // s
  double encoder_quantum = 0.03 / kMm;  // m (spec 6, d_pos: 0.03 mm)
  // First-order low-pass on the encoder's backward difference (the velocity
  // the controller sees), Hz; 0: the raw difference.
  double velocity_cutoff_hz = 150.0;
};
class MasterDevice {
 public:
  // k_hop N/m, tau_hop s.
  MasterDevice(const Axis& axis, double k_hop, double tau_hop, const MasterOptions& opt = {});
  // One period with the hand intent force F_h* and the motor force F_mc (N).
  void Step(const Vec3& intent_force, const Vec3& motor_force);
  void Reset(const Vec3& x);
  const Vec3& position() const { return axes_.position(); }  // true, m
  const Vec3& velocity() const { return axes_.velocity(); }
  Vec3 Encoder() const { return Quantize(position(), opt_.encoder_quantum); }
  // The velocity estimate from the encoder (filtered backward difference).
  const Vec3& VelocityEstimate() const { return v_est_; }
  // F_h = F_h* - Z_hop x_m: the force between hand and device (N).
  Vec3 HandForce(const Vec3& intent_force) const;
  const ImpedanceAxes& axes() const { return axes_; }

 private:
  MasterOptions opt_;
  double k_hop_, tau_hop_;
  ImpedanceAxes axes_;
  Vec3 last_encoder_ = Vec3::Zero(), v_est_ = Vec3::Zero();
  double filter_a_ = 0.0;
};

// Motion scaling and the clutch (indexing): slave = origin_slave + scale *
// (master - origin_master) while engaged; while disengaged the slave command
// holds and the master moves freely; re-engaging takes the current master and
// slave positions as the new origins (no jump).
class Clutch {
 public:
  explicit Clutch(double scale = 1.0) : scale_(scale) {}
  void Engage(const Vec3& master, const Vec3& slave);
  // Holds the slave at the command of `master` and frees the master.
  void Disengage(const Vec3& master) {
    hold_ = ToSlave(master);
    engaged_ = false;
  }
  bool engaged() const { return engaged_; }
  double scale() const { return scale_; }
  // Slave position (slave frame, m) for a master position; `hold` while open.
  Vec3 ToSlave(const Vec3& master) const;
  Vec3 ToMaster(const Vec3& slave) const;

 private:
  double scale_;
  bool engaged_ = false;
  Vec3 origin_master_ = Vec3::Zero(), origin_slave_ = Vec3::Zero(), hold_ = Vec3::Zero();
};

// Force sensor signal model (spec 7 and 6): sampled at rate_hz (the sample
// is taken at the first control tick at or after each sampling instant),
// white Gaussian noise added, quantised to `quantum`, and available `delay`
// s after sampling; between samples the last available one holds.
struct ForceSensorOptions {
  double rate_hz = 540.0;
  double delay = 0.006;    // s
  double quantum = 0.025;  // N
  double noise_sd = 0.01;  // N per axis (a documented choice; 0: none)
};
class ForceSensorModel {
 public:
  ForceSensorModel(const ForceSensorOptions& opt, std::uint64_t seed);
  // The reading at control tick t (s) given the true force at t.
  Vec3 Update(double t, const Vec3& true_force);
  const ForceSensorOptions& options() const { return opt_; }

 private:
  ForceSensorOptions opt_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  long next_sample_ = 0;
  std::deque<std::pair<double, Vec3>> pending_;  // (available at, value)
  Vec3 out_ = Vec3::Zero();
};

// Accelerometer signal model (spec 6): the acceleration through the
// conditioning low-pass l_acc, white noise of density rho (sd rho / sqrt(T)),
// quantised to d_acc (KalmanParameters, SI: m/s^2).
class Accelerometer {
 public:
  Accelerometer(const KalmanParameters& k, std::uint64_t seed);
  Vec3 Update(const Vec3& acceleration);

 private:
  double a_, sd_, quantum_;
  Vec3 state_ = Vec3::Zero();
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
};

// A one-way network channel: each packet sent at t arrives at t + delay +
// U(0, jitter), or is lost with probability `loss`; the receiver uses the
// newest packet (by send time) that has arrived and holds it otherwise.
struct ChannelOptions {
  double delay = 0.0;   // s
  double jitter = 0.0;  // s
  double loss = 0.0;    // probability in [0, 1)
};
// Throws std::invalid_argument naming the field for negative or NaN values.
void ValidateChannel(const ChannelOptions& c);

template <typename T>
class Channel {
 public:
  Channel(const ChannelOptions& opt, std::uint64_t seed) : opt_(opt), rng_(seed) {}
  void Send(double t, const T& value) {
    if (opt_.loss > 0.0 && uniform_(rng_) < opt_.loss) return;
    const double arrive = t + opt_.delay + (opt_.jitter > 0.0 ? opt_.jitter * uniform_(rng_) : 0.0);
    in_flight_.push_back({arrive, t, value});
  }
  // The newest arrived packet at t; `fallback` until the first one arrives.
  const T& Receive(double t, const T& fallback) {
    for (auto it = in_flight_.begin(); it != in_flight_.end();) {
      if (it->arrive <= t + 1e-12) {
        if (!have_ || it->sent > latest_sent_) {
          latest_ = it->value;
          latest_sent_ = it->sent;
          have_ = true;
        }
        it = in_flight_.erase(it);
      } else {
        ++it;
      }
    }
    return have_ ? latest_ : fallback;
  }

 private:
  struct Packet {
    double arrive, sent;
    T value;
  };
  ChannelOptions opt_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  std::deque<Packet> in_flight_;
  T latest_{};
  double latest_sent_ = 0.0;
  bool have_ = false;
};

// The controllers of the experiment.
enum class ControllerKind { kPerr, kKff, kPff, kProbe };
const char* ControllerName(ControllerKind k);  // "perr", "kff", "pff", "probe"
std::optional<ControllerKind> ParseController(const std::string& s);
// The two-port architecture of PERR/KFF/PFF (kProbe has none: throws).
Architecture ControllerArchitecture(ControllerKind k);

// The hand-held probe of the ideal teleoperator (kProbe): the master's mass
// and damping, no spring.
Axis ProbeAxis(const Axis& master);

// The bilateral teleoperator of spec section 2 on three axes. The RTW slave
// is a stiff position-controlled robot; the Phantom slave axis of the design,
// Z_s x_s = F_sc + F_e, is rendered as an admittance: a simulated slave axis
// (ZOH, like the master) driven by the motor force F_sc and the contact force
// F_e (undelayed: the physical coupling of a real slave), whose position is
// the Cartesian command of the robot. Then per period, on each axis,
//   F_sc = C (x_m' - x_s),   F_mc = K_f [ -(1 - a) C (x_m - x_s') + a F_e^ ]
// with C = K_p + K_d s, x_m' the master packet at the slave (encoder and
// velocity estimate through the channel), x_s' and F_e^ (the force-sensor
// reading) the slave packet at the master. kProbe, the ideal teleoperator:
// the hand holds the probe, a body of the master's mass and damping with no
// spring or motor, M x'' + B x' = F_h + F_e; master and slave positions are
// the probe's and the hand feels F_e directly.
struct BilateralOptions {
  MasterOptions master;
  ChannelOptions channel;
  double k_hop = 1510.0, tau_hop = 0.0219;  // operator arm (4.49), N/m (1.51 N/mm), s
};
class Bilateral {
 public:
  Bilateral(const Model& m, ControllerKind kind, const Gains& gains, const BilateralOptions& opt,
            std::uint64_t seed);
  // Puts master and slave at rest at x (m).
  void Reset(const Vec3& x);
  // One control period at time t: hand intent force F_h*, the true contact
  // force F_e on the slave and the force-sensor reading of it (N).
  void Step(double t, const Vec3& intent_force, const Vec3& env_force, const Vec3& sensed_force);
  ControllerKind kind() const { return kind_; }
  const Vec3& master_position() const;  // m
  const Vec3& slave_position() const;   // the slave command, m
  const Vec3& slave_velocity() const;
  // F_h of the last Step (hand on device or probe), N.
  const Vec3& hand_force() const { return hand_force_; }
  const Vec3& master_motor_force() const { return f_mc_; }
  const Vec3& slave_motor_force() const { return f_sc_; }
  const Gains& gains() const { return gains_; }

 private:
  struct MasterPacket {
    Vec3 x = Vec3::Zero(), v = Vec3::Zero();
  };
  struct SlavePacket {
    Vec3 x = Vec3::Zero(), v = Vec3::Zero(), f = Vec3::Zero();
  };
  ControllerKind kind_;
  Gains gains_;
  BilateralOptions opt_;
  MasterDevice master_;
  ImpedanceAxes slave_;
  Channel<MasterPacket> to_slave_;
  Channel<SlavePacket> to_master_;
  MasterPacket master_rest_;  // what the other side holds before the first packet
  SlavePacket slave_rest_;
  Vec3 hand_force_ = Vec3::Zero(), f_mc_ = Vec3::Zero(), f_sc_ = Vec3::Zero();
};

// The operator: intent trajectory, force regulation, tremor and noise.
// Hand intent force F_h* = Z_hop x_int + tremor + noise (so F_h = Z_hop
// (x_int - x_m) + ...: the arm pulls the hand toward the intended position
// through its impedance). The plan (master frame, m), by phase:
//   free     [0, t_free):     min-jerk from `start` to `waypoint` and on to
//                             `above` (free-space moves, tracking metric);
//   approach [t_free, t_scan): down from `above` to the scan start on the
//                             surface; the force loop starts;
//   scan     [t_scan, t_lift): along the line from scan_from to scan_to and
//                             back at constant speed (each half scanned in
//                             both directions), the normal intent regulated to
//                             the target push force (integral loop on the
//                             felt force, gain force_gain) plus a palpation
//                             oscillation of the depth;
//   lift     [t_lift, end]:   up by lift_height.
// A visual loop corrects the plan by the error of the seen probe.
struct OperatorOptions {
  double k_hop = 1510.0, tau_hop = 0.0219;  // N/m, s (4.49 nominal: 1.51 N/mm)
  double target_force = 1.0;                // N, normal push during the scan
  double force_gain = 0.008;                // m/(N s) (8 mm/(N s))
  double palpation_amplitude = 0.0008;      // m, depth oscillation (0.8 mm)
  double palpation_hz = 2.0;
  // Visual correction (the operator watches the probe): an integral of the
  // error between the planned and the seen probe position, 1/s; on every
  // axis in free space, on the lateral ones (x, y) in contact phases.
  double visual_gain = 1.5;
  double tremor_amplitude = 3e-5;  // m, physiological tremor (0.03 mm), 8-12 Hz
  double noise_sd = 0.01;          // N, low-passed (5 Hz) force noise
  double t_free = 2.0, t_scan = 3.0, t_lift = 9.5, duration = 10.0;
  double lift_height = 0.008;  // m
};
struct ScanPlan {
  Vec3 start, waypoint, above, scan_from, scan_to;  // m
};
enum class OperatorPhase { kFree, kApproach, kScan, kLift };
const char* PhaseName(OperatorPhase p);

class Operator {
 public:
  Operator(const OperatorOptions& opt, const ScanPlan& plan, std::uint64_t seed);
  // F_h* for the period at t; `felt_force` is F_h of the last period (the
  // force the hand pushes on the device; its -z part is the push); `seen`
  // the probe's position mapped to the master frame (m), when seen.
  Vec3 IntentForce(double t, const Vec3& felt_force, const std::optional<Vec3>& seen = std::nullopt);
  OperatorPhase Phase(double t) const;
  const Vec3& intent_position() const { return x_int_; }
  const OperatorOptions& options() const { return opt_; }

 private:
  OperatorOptions opt_;
  ScanPlan plan_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  double tremor_hz_, tremor_phase_[3];
  Vec3 noise_ = Vec3::Zero();
  double depth_offset_ = 0.0;  // m, the force loop's state
  Vec3 visual_ = Vec3::Zero();  // m, the visual correction's state
  double last_t_ = 0.0;
  Vec3 x_int_ = Vec3::Zero(), last_x_int_ = Vec3::Zero();
  bool first_ = true;
};

// Min-jerk blend from a to b, s in [0, 1].
Vec3 MinJerk(const Vec3& a, const Vec3& b, double s);

// The model observer of the 2AFC (docs/teleop.md): perceived stiffness of
// each half = felt stiffness * (1 + sigma n), n ~ N(0, 1), with sigma =
// weber / (sqrt(2) z_0.75) so that a difference of one Weber fraction is
// detected 75 % of the time; answers the half with the larger perceived
// stiffness: -1 or +1.
struct ObserverOptions {
  double weber = 0.22;  // stiffness JND as a fraction (a documented choice)
};
double ObserverSigma(const ObserverOptions& o);
int ObserverAnswer(const ObserverOptions& o, double k_minus, double k_plus, std::uint64_t seed);

// Least-squares slope of y on x (0 for fewer than 3 points or no spread).
double Slope(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace rtw::teleop

#endif  // RTW_TELEOP_BILATERAL_H_
