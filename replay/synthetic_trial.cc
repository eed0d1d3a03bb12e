#include "rtwin/replay/synthetic_trial.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/se3.h"

namespace rtw::replay {
namespace {

using Vec = Eigen::Vector3d;
using Mat = Eigen::Matrix3d;

constexpr double kNeedleRadius = 0.026 / kPi;  // 26 mm semicircle
constexpr double kBite = 0.010;                // entry to exit (m)

// The six suturing targets, generated from mjcf/rtw/suturing_targets.json
// (cmake/rtw_reference_geometry.cmake): kTargetAnglesDeg.
#include "rtw_suturing_targets.inc"

double MinJerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
}

// Rotation of the tool frame T: -z along the jaws g, x the jaw hinge (the
// part of x_hint normal to g).
Mat ToolRotation(const Vec& g, const Vec& x_hint) {
  const Vec z = -g.normalized();
  Vec x = x_hint - x_hint.dot(z) * z;
  if (x.norm() < 1e-9) x = z.unitOrthogonal();
  x.normalize();
  Mat R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return R;
}

// Unit direction in S: `heading` from +y_S towards -x_S (to the surgeon's
// left), `pitch` above the horizontal (negative: pointing down).
Vec Direction(double heading, double pitch) {
  return Vec(-std::sin(heading) * std::cos(pitch), std::cos(heading) * std::cos(pitch),
             std::sin(pitch));
}

// Natural hold: jaws along `g`, hinge horizontal, then rolled by `roll`.
Mat NaturalRotation(const Vec& g, double roll) {
  Vec x = g.cross(Vec::UnitZ());
  if (x.norm() < 1e-6) x = Vec::UnitX();
  return ToolRotation(g, RotationAboutAxis(g.normalized(), roll) * x.normalized());
}

// One piece of a hand's path between t0 and t1, minimum-jerk in time.
struct Piece {
  enum class Kind { kMove, kRotate, kOrbit };
  Kind kind = Kind::kMove;
  double t0 = 0, t1 = 0;
  Pose<double> start, end;  // kMove: end pose
  Vec axis = Vec::UnitZ();  // kRotate / kOrbit: unit axis through `point`
  Vec point = Vec::Zero();
  double angle = 0;         // rad

  Pose<double> At(double t) const {
    const double s = t1 > t0 ? MinJerk((t - t0) / (t1 - t0)) : 1.0;
    switch (kind) {
      case Kind::kMove: {
        const Eigen::Quaterniond qa(start.R), qb(end.R);
        return Pose<double>::Make(qa.slerp(s, qb).toRotationMatrix(),
                                  start.p + s * (end.p - start.p));
      }
      case Kind::kRotate: {  // the whole pose turns about the line
        const Mat R = RotationAboutAxis(axis, s * angle);
        return Pose<double>::Make(R * start.R, point + R * (start.p - point));
      }
      case Kind::kOrbit: {  // the tip circles the line, orientation kept
        const Mat R = RotationAboutAxis(axis, s * angle);
        return Pose<double>::Make(start.R, point + R * (start.p - point));
      }
    }
    return start;
  }
};

// The path of one hand's tool tip: contiguous pieces from t = 0.
class HandPath {
 public:
  explicit HandPath(const Pose<double>& start) : pose_(start) {}

  double time() const { return time_; }
  const Pose<double>& pose() const { return pose_; }

  void MoveTo(const Pose<double>& target, double duration) {
    Piece p;
    p.kind = Piece::Kind::kMove;
    p.start = pose_;
    p.end = target;
    Append(p, duration);
  }
  // Turns the tool about the line (axis through point) by angle.
  void Rotate(const Vec& axis, const Vec& point, double angle, double duration) {
    Piece p;
    p.kind = Piece::Kind::kRotate;
    p.start = pose_;
    p.axis = axis.normalized();
    p.point = point;
    p.angle = angle;
    Append(p, duration);
  }
  // Moves the tip around the line by angle, orientation fixed.
  void Orbit(const Vec& axis, const Vec& point, double angle, double duration) {
    Piece p;
    p.kind = Piece::Kind::kOrbit;
    p.start = pose_;
    p.axis = axis.normalized();
    p.point = point;
    p.angle = angle;
    Append(p, duration);
  }
  void Hold(double duration) { MoveTo(pose_, duration); }
  void HoldUntil(double t) {
    if (t > time_) Hold(t - time_);
  }

  Pose<double> At(double t) const {
    const auto it = std::upper_bound(pieces_.begin(), pieces_.end(), t,
                                     [](double x, const Piece& p) { return x < p.t1; });
    if (it == pieces_.end()) return pose_;
    return it->At(t);
  }

 private:
  void Append(Piece p, double duration) {
    p.t0 = time_;
    p.t1 = time_ + duration;
    pieces_.push_back(p);
    time_ = p.t1;
    pose_ = p.At(p.t1);
  }

  Pose<double> pose_;
  double time_ = 0;
  std::vector<Piece> pieces_;
};

// Slow hand drift: a few sinusoids per axis for position and orientation.
struct Drift {
  struct Wave {
    double amplitude, frequency, phase;
  };
  std::array<std::vector<Wave>, 6> waves;  // x, y, z (m), then rotation vector (rad)

  Drift(std::mt19937_64& rng, double position_rms, double rotation_rms) {
    std::uniform_real_distribution<double> freq(0.1, 1.5), phase(0.0, 2.0 * kPi);
    constexpr int kWaves = 4;
    for (int axis = 0; axis < 6; ++axis) {
      // RMS of the sum of kWaves sinusoids of amplitude A is A sqrt(kWaves / 2).
      const double rms = axis < 3 ? position_rms : rotation_rms;
      const double amplitude = rms / std::sqrt(kWaves / 2.0);
      for (int k = 0; k < kWaves; ++k) {
        waves[axis].push_back({amplitude, freq(rng), phase(rng)});
      }
    }
  }
  Eigen::Matrix<double, 6, 1> At(double t) const {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    for (int axis = 0; axis < 6; ++axis) {
      for (const Wave& w : waves[axis]) {
        d[axis] += w.amplitude * std::sin(2.0 * kPi * w.frequency * t + w.phase);
      }
    }
    return d;
  }
};

// Every random choice of the task, drawn once so that both build passes
// (nominal timing, then scaled) see the same motion.
struct TaskParameters {
  double beta_drive, phi_grasp, th_drive;      // driving grasp and rotation
  double beta_regrasp, phi_regrasp, th_extract;
  double right_heading, right_pitch, right_roll;
  double left_heading, left_pitch, left_roll;
  double pick_heading, pick_pitch, pick_roll;  // needle pickup from the surface
  double hold_heading, hold_pitch;             // forceps steadying the tissue
  double tip_pitch;                            // forceps on the needle tip
  Vec rest_right, rest_left, needle_P;         // rest positions (S), needle on P
  double pull_out, pull_up;                    // suture pull after extraction (m)
  std::array<double, 3> wrap_radius, tail_pitch, tail_heading, spread, pull_roll;

  explicit TaskParameters(std::mt19937_64& rng) {
    const auto u = [&rng](double a, double b) {
      return std::uniform_real_distribution<double>(a, b)(rng);
    };
    beta_drive = u(20, 40) * kDeg;
    phi_grasp = u(130, 150) * kDeg;
    th_drive = u(100, 120) * kDeg;
    beta_regrasp = u(-10, 10) * kDeg;  // jitter of the re-grasp tilt
    phi_regrasp = u(12, 18) * kDeg;
    th_extract = u(80, 110) * kDeg;
    right_heading = u(10, 35) * kDeg;
    right_pitch = u(-40, -20) * kDeg;
    right_roll = u(-30, 30) * kDeg;
    left_heading = u(-35, -10) * kDeg;
    left_pitch = u(-40, -20) * kDeg;
    left_roll = u(-30, 30) * kDeg;
    pick_heading = right_heading + u(-20, 70) * kDeg;
    pick_pitch = u(-75, -45) * kDeg;
    pick_roll = u(-45, 45) * kDeg;
    hold_heading = left_heading + u(-25, 25) * kDeg;
    hold_pitch = u(-80, -55) * kDeg;
    tip_pitch = u(-60, -35) * kDeg;
    // One draw per statement: the arguments of a constructor call are
    // evaluated in an order the compiler picks (GCC last first, clang first
    // first), which made a different trial under each. z, y, x is the order
    // GCC used, which keeps the bundled trials.
    const auto around = [&u](double x, double y, double z, double half) {
      const double dz = u(-half, half);
      const double dy = u(-half, half);
      const double dx = u(-half, half);
      return Vec(x + dx, y + dy, z + dz);
    };
    rest_right = around(0.06, -0.05, 0.06, 0.01);
    rest_left = around(-0.06, -0.05, 0.06, 0.01);
    {
      const double dy = u(-0.005, 0.005);
      const double dx = u(-0.005, 0.005);
      needle_P = Vec(0.012 + dx, -0.025 + dy, 0.0);
    }
    pull_out = u(0.04, 0.06);
    pull_up = u(0.05, 0.07);
    for (int k = 0; k < 3; ++k) {
      wrap_radius[k] = u(0.018, 0.028);
      tail_pitch[k] = u(-65, -35) * kDeg;
      tail_heading[k] = right_heading + u(-20, 50) * kDeg;
      spread[k] = u(0.045, 0.065);
      pull_roll[k] = u(15, 40) * kDeg;
    }
  }
};

// Builds both hands' paths. Durations are nominal x jitter x `scale`; each
// pause gets `pause_extra` seconds more.
struct Timeline {
  HandPath left{Pose<double>()}, right{Pose<double>()};
  std::vector<SynthPhase> phases;
  std::vector<std::pair<double, double>> rests;  // idle and pauses (drift damped)
  int pauses = 0;
};

Timeline BuildTimeline(const TaskParameters& P, const Pose<double>& X_SP,
                       std::uint64_t seed, double scale, double pause_extra) {
  std::mt19937_64 timing(seed * 0x9E3779B97F4A7C15ULL + 17);
  std::uniform_real_distribution<double> jitter(0.85, 1.15);
  const auto D = [&](double nominal) { return nominal * jitter(timing) * scale; };

  const Mat& R_SP = X_SP.R;
  const auto InP = [&](double x, double y, double z) { return X_SP * Vec(x, y, z); };
  const Vec a = R_SP.col(0), s = R_SP.col(1), n = R_SP.col(2);
  const double h = std::sqrt(kNeedleRadius * kNeedleRadius - 0.25 * kBite * kBite);
  const Vec entry = InP(0, -0.5 * kBite, 0), exit = InP(0, 0.5 * kBite, 0);
  const Vec centre = InP(0, 0, h), mid = X_SP.p;

  const Mat R_right = NaturalRotation(Direction(P.right_heading, P.right_pitch), P.right_roll);
  const Mat R_left = NaturalRotation(Direction(P.left_heading, P.left_pitch), P.left_roll);

  // Driver grasp on the needle at arc angle `angle` from the entry point:
  // jaws tilted `gamma` from the needle axis (sigma a, sigma = +-1) towards
  // the centre (negative: away from it), hinge along +-(`hinge`) the needle's
  // tangent.
  const auto NeedleGrasp = [&](double angle, double gamma, double sigma, double hinge) {
    const Vec p = centre + RotationAboutAxis(a, angle) * (entry - centre);
    const Vec rho = (p - centre).normalized();
    const Vec g = std::cos(gamma) * sigma * a - std::sin(gamma) * rho;
    return Pose<double>::Make(ToolRotation(g, hinge * a.cross(rho)), p);
  };
  // The hinge sign of a grasp that keeps the tool nearest a rotation.
  const auto HingeNear = [&](double angle, double gamma, double sigma, const Mat& R) {
    const Pose<double> X = NeedleGrasp(angle, gamma, sigma, 1.0);
    return X.R.col(0).dot(R.col(0)) >= 0 ? 1.0 : -1.0;
  };

  Timeline T;
  T.right = HandPath(Pose<double>::Make(R_right, P.rest_right));
  T.left = HandPath(Pose<double>::Make(R_left, P.rest_left));
  double phase_start = 0;
  const auto Sync = [&](const std::string& name) {
    const double t = std::max(T.left.time(), T.right.time());
    T.left.HoldUntil(t);
    T.right.HoldUntil(t);
    T.phases.push_back({name, phase_start, t});
    phase_start = t;
  };
  const auto Pause = [&] {
    ++T.pauses;
    const double d = D(0.4) + pause_extra;
    T.left.Hold(d);
    T.right.Hold(d);
    Sync("pause");
    T.rests.push_back({T.phases.back().t_start, T.phases.back().t_end});
  };

  // Idle at rest.
  T.left.Hold(D(1.5));
  T.right.Hold(D(1.5));
  Sync("idle");
  T.rests.push_back({-1e300, T.phases.back().t_end});

  // Pick up the needle lying flat beside the entry point.
  const Vec needle = X_SP * P.needle_P;
  const Pose<double> pick = Pose<double>::Make(
      NaturalRotation(Direction(P.pick_heading, P.pick_pitch), P.pick_roll), needle + 0.001 * n);
  T.right.MoveTo(Pose<double>::Make(pick.R, pick.p + 0.02 * n), D(1.1));
  T.right.MoveTo(pick, D(0.6));
  T.right.Hold(D(0.4));  // close the jaws
  T.right.MoveTo(Pose<double>::Make(pick.R, pick.p + 0.03 * n), D(0.6));
  T.left.MoveTo(Pose<double>::Make(R_left, Vec(-0.03, -0.02, 0.04)), D(1.3));
  Sync("pickup");
  Pause();

  // Load the needle into the driving grasp, the forceps steadying it.
  const Pose<double> drive0 =
      NeedleGrasp(-P.phi_grasp, P.beta_drive, 1.0,
                  HingeNear(-P.phi_grasp, P.beta_drive, 1.0, R_right));
  const Pose<double> pre_entry = Pose<double>::Make(drive0.R, drive0.p + 0.015 * n);
  T.right.MoveTo(pre_entry, D(1.5));
  T.left.Hold(D(0.3));
  T.left.MoveTo(Pose<double>::Make(R_left, pre_entry.p + Vec(-0.008, -0.004, -0.004)), D(1.0));
  T.left.Hold(D(0.5));
  T.left.MoveTo(Pose<double>::Make(R_left, Vec(-0.03, -0.02, 0.04)), D(0.6));
  Sync("load");

  // Needle tip onto the entry point; forceps press the tissue beyond the exit.
  T.right.MoveTo(drive0, D(0.8));
  const Mat R_hold = NaturalRotation(Direction(P.hold_heading, P.hold_pitch), P.left_roll);
  T.left.MoveTo(Pose<double>::Make(R_hold, exit + 0.008 * s - 0.0015 * n), D(1.0));
  Sync("position");
  Pause();

  // Drive: supination about the needle's centre.
  T.right.Rotate(a, centre, P.th_drive, D(2.5));
  T.left.Hold(D(1.0));
  Sync("drive");

  // Forceps take the needle tip; the driver lets go and re-grasps near the tip.
  const Vec tip = centre + RotationAboutAxis(a, P.th_drive) * (entry - centre);
  const Mat R_tip = NaturalRotation(Direction(P.left_heading, P.tip_pitch), P.left_roll);
  T.left.MoveTo(Pose<double>::Make(R_tip, tip + 0.001 * n + 0.002 * s), D(0.9));
  T.left.Hold(D(0.4));
  T.right.Hold(D(1.3));  // until the forceps hold the tip
  const Pose<double> released = T.right.pose();
  T.right.MoveTo(Pose<double>::Make(released.R, released.p + 0.01 * released.R.col(2)), D(0.5));
  // Re-grasp near the tip with the forearm pronated back (it cannot keep
  // supinating): of the jaw directions perpendicular to the needle's tangent
  // (tilted up to 75 deg either way from the needle axis; the shaft stays
  // behind the needle's plane) and both hinge signs, the one that leaves the
  // least forearm twist about a, and is near the natural hold, then jittered.
  const auto Twist = [&](const Mat& R_from, const Mat& R_to) {  // about a (rad)
    const Eigen::AngleAxisd d(R_to * R_from.transpose());
    return d.angle() * d.axis().dot(a);
  };
  const double twist_released = Twist(R_right, drive0.R) + P.th_drive;
  const Mat R_released = RotationAboutAxis(a, P.th_drive) * drive0.R;
  const double regrasp_angle = P.th_drive - P.phi_regrasp;
  double best_gamma = 0, best_sigma = 1, best_hinge = 1, best_cost = 1e9;
  for (double sigma : {1.0, -1.0}) {
    for (double gamma = -75 * kDeg; gamma <= 75.01 * kDeg; gamma += 5 * kDeg) {
      for (double hinge : {1.0, -1.0}) {
        const Pose<double> X = NeedleGrasp(regrasp_angle, gamma, sigma, hinge);
        const double cost = std::abs(twist_released + Twist(R_released, X.R)) +
                            0.5 * RotationDistance(X.R, R_right);
        if (cost < best_cost) {
          best_cost = cost;
          best_gamma = gamma;
          best_sigma = sigma;
          best_hinge = hinge;
        }
      }
    }
  }
  const Pose<double> regrasp =
      NeedleGrasp(regrasp_angle, std::clamp(best_gamma + P.beta_regrasp, -80 * kDeg, 80 * kDeg),
                  best_sigma, best_hinge);
  T.right.MoveTo(Pose<double>::Make(regrasp.R, regrasp.p + 0.01 * n), D(0.7));
  T.right.MoveTo(regrasp, D(0.5));
  T.right.Hold(D(0.3));
  Sync("regrasp");
  T.left.MoveTo(Pose<double>::Make(R_tip, T.left.pose().p + 0.012 * n), D(0.5));

  // Extract along the needle's curve, then pull the suture through.
  T.right.Rotate(a, centre, P.th_extract, D(1.6));
  T.right.MoveTo(Pose<double>::Make(R_right, exit + P.pull_out * s + P.pull_up * n), D(1.6));
  T.left.MoveTo(Pose<double>::Make(R_left, Vec(-0.03, -0.02, 0.04)), D(1.0));
  Sync("extract");
  Pause();

  // Hand the needle and long strand to the forceps.
  const Vec over = mid + 0.025 * n;
  T.left.MoveTo(Pose<double>::Make(R_left, T.right.pose().p + Vec(-0.006, 0, -0.002)), D(1.1));
  T.left.Hold(D(0.3));
  T.right.Hold(D(1.4));
  T.right.MoveTo(Pose<double>::Make(R_right, over), D(1.0));
  T.left.MoveTo(Pose<double>::Make(R_left, exit + 0.04 * s + 0.04 * n), D(0.9));
  Sync("handoff");

  // Instrument tie: surgeon's knot (2 wraps) and two half hitches (1 wrap),
  // alternating wrap direction and the side of the tail.
  const int wraps[3] = {2, 1, 1};
  for (int k = 0; k < 3; ++k) {
    const double dir = k % 2 == 0 ? 1.0 : -1.0;
    const double side = k % 2 == 0 ? -1.0 : 1.0;  // tail at the entry side first
    const std::string name = k == 0 ? "surgeons_knot" : fmt::format("half_hitch_{}", k);
    // Wrap the long strand around the driver's jaws.
    const Pose<double> R0 = T.right.pose();
    const Vec jaw = -R0.R.col(2);
    Vec u = s - s.dot(jaw) * jaw;
    if (u.norm() < 1e-6) u = jaw.unitOrthogonal();
    const Vec wrap_start = R0.p - side * P.wrap_radius[k] * u.normalized() + 0.005 * n;
    T.left.MoveTo(Pose<double>::Make(R_left, wrap_start), D(0.8));
    Sync(name + "_approach");
    const double wrap_time = D(1.1) * wraps[k];
    T.left.Orbit(jaw, R0.p, dir * 2.0 * kPi * wraps[k], wrap_time);
    T.right.Rotate(jaw, R0.p, -dir * 25.0 * kDeg, wrap_time);
    Sync(name + "_wrap");
    // Catch the tail lying beyond the entry (exit) point.
    const Vec tail = (side < 0 ? entry : exit) + side * 0.012 * s + 0.002 * n;
    const Mat R_tail =
        NaturalRotation(Direction(P.tail_heading[k], P.tail_pitch[k]), P.right_roll);
    T.right.MoveTo(Pose<double>::Make(R_tail, tail + 0.015 * n), D(0.7));
    T.right.MoveTo(Pose<double>::Make(R_tail, tail), D(0.4));
    T.right.Hold(D(0.3));
    Sync(name + "_tail");
    // Pull through and spread the hands to tighten the throw.
    const Mat R_pull = RotationAboutAxis(Vec(-R_tail.col(2)), dir * P.pull_roll[k]) * R_tail;
    T.right.MoveTo(Pose<double>::Make(R_pull, mid + side * P.spread[k] * s + 0.02 * n), D(1.0));
    T.left.MoveTo(Pose<double>::Make(R_left, mid - side * P.spread[k] * s + 0.02 * n), D(1.0));
    T.left.Hold(D(0.5));
    T.right.Hold(D(0.5));
    Sync(name + "_tighten");
    if (k < 2) {
      T.right.MoveTo(Pose<double>::Make(R_right, over), D(0.9));
      T.left.MoveTo(Pose<double>::Make(R_left, mid - side * 0.04 * s + 0.04 * n), D(0.9));
      Sync(name + "_reset");
      Pause();
    }
  }

  // Let go, back to rest, idle.
  T.right.MoveTo(Pose<double>::Make(R_right, P.rest_right), D(1.2));
  T.left.MoveTo(Pose<double>::Make(R_left, P.rest_left), D(1.2));
  Sync("retract");
  T.left.Hold(D(2.0));
  T.right.Hold(D(2.0));
  Sync("idle");
  T.rests.push_back({T.phases.back().t_start, 1e300});
  return T;
}

// Drift envelope: 1 while working, 0.2 at rest (idle and pauses), minimum-jerk
// ramps of 0.5 s centred on the rest's ends.
double Envelope(const std::vector<std::pair<double, double>>& rests, double t) {
  double rest = 0;
  for (const auto& [a, b] : rests) {
    const double in = std::min(MinJerk((t - a) / 0.5 + 0.5), MinJerk((b - t) / 0.5 + 0.5));
    rest = std::max(rest, in);
  }
  return 1.0 - 0.8 * rest;
}

}  // namespace

Pose<double> TargetSurfaceFrame(int target) {
  if (target < 1 || target > 6) {
    throw OptionError("target", fmt::format("must be 1..6 (kinematics.md), got {}", target));
  }
  // R_SP = (Rz(turn) Rx(tilt)) Rz(incision) (mjcf/rtw/suturing_targets.json).
  // Identity factors (no tilt, no turn) are left out and the products taken
  // in this order, so that R is bit for bit the frame it always was.
  const double* a = kTargetAnglesDeg[target - 1];
  const Mat incision = RotZ(a[0] * kDeg);
  if (a[1] == 0 && a[2] == 0) return Pose<double>::Make(incision, Vec::Zero());
  Mat surface = RotX(a[1] * kDeg);
  if (a[2] != 0) surface = RotZ(a[2] * kDeg) * surface;
  return Pose<double>::Make(surface * incision, Vec::Zero());
}

namespace {
constexpr double kMaxSynthSamples = 2e6;
}  // namespace

SynthResult SynthesizeTrial(const SynthOptions& o) {
  const Pose<double> X_SP = TargetSurfaceFrame(o.target);
  if (!(o.rate > 0 && o.rate <= 10000)) {
    throw OptionError("rate", fmt::format("must be in (0, 10000] Hz, got {}", o.rate));
  }
  std::mt19937_64 rng(o.seed);
  const TaskParameters params(rng);
  const Drift drift(rng, 0.8e-3, 1.2 * kDeg);

  // Pass 1 at natural speed gives the nominal duration; pass 2 fits the
  // requested one: speed scaled within [0.6, 1.25], the rest as pauses.
  const Timeline nominal = BuildTimeline(params, X_SP, o.seed, 1.0, 0.0);
  const double t_nominal = nominal.phases.back().t_end;
  double scale = 1.0, extra = 0.0;
  if (o.duration > 0) {
    if (o.duration < 0.6 * t_nominal) {
      throw OptionError("duration", fmt::format(
          "{:g} s is too short for the task with seed {} "
          "(at least {:.1f} s; nominal {:.1f} s)",
          o.duration, o.seed, 0.6 * t_nominal, t_nominal));
    }
    scale = std::min(o.duration / t_nominal, 1.25);
    extra = (o.duration - scale * t_nominal) / (nominal.pauses + 1);
  }
  const Timeline T = BuildTimeline(params, X_SP, o.seed, scale, extra);
  const double t_end = o.duration > 0 ? o.duration : t_nominal;
  // The trial is held in memory, both hands at every sample.
  if (!(t_end * o.rate <= kMaxSynthSamples)) {
    throw OptionError("duration", fmt::format("duration x rate must be at most {:.0e} samples (got {:g} s x {:g} Hz)",
                                              kMaxSynthSamples, t_end, o.rate));
  }

  SynthResult out;
  out.nominal_duration = t_nominal;
  out.phases = T.phases;
  out.phases.back().t_end = t_end;
  Trial& trial = out.trial;
  trial.name = fmt::format("synth_target{}_seed{}", o.target, o.seed);
  trial.format = "synthetic";
  trial.comments = {
      fmt::format("rtwin synth-trial --seed {} --target {} --duration {:g} --rate {:g}",
                  o.seed, o.target, t_end, o.rate),
      "seeded open-suturing model (docs/replay.md); tracker frame X = S (training box); "
      "tracked frame = grasper tip T with E's axes",
      fmt::format("tracker noise {:g} mm, {:g} deg (1 sigma per axis); nominal task {:.1f} s",
                  o.position_noise * 1e3, o.rotation_noise / kDeg, t_nominal)};
  for (const SynthPhase& p : out.phases) {
    if (p.name == "pause") continue;
    trial.comments.push_back(fmt::format("phase {} {:.3f} {:.3f}", p.name, p.t_start, p.t_end));
  }

  std::mt19937_64 noise_rng(o.seed ^ 0xD1B54A32D192ED03ULL);
  std::normal_distribution<double> noise(0.0, 1.0);
  const auto samples = static_cast<std::int64_t>(std::floor(t_end * o.rate + 1e-9)) + 1;
  trial.streams = {Stream{"left", {}, {}}, Stream{"right", {}, {}}};
  for (Stream& s : trial.streams) {
    s.t.reserve(samples);
    s.X.reserve(samples);
  }
  // The left hand's drift is the right's shifted in time (independent enough
  // for replay, and one set of waves keeps the model small).
  const double left_shift = 7.3;
  for (std::int64_t i = 0; i < samples; ++i) {
    const double t = static_cast<double>(i) / o.rate;
    const double envelope = o.drift ? Envelope(T.rests, t) : 0.0;
    for (int hand = 0; hand < 2; ++hand) {
      Pose<double> X = hand == 0 ? T.left.At(t) : T.right.At(t);
      const Eigen::Matrix<double, 6, 1> d = envelope * drift.At(t + hand * left_shift);
      Vec rv = d.tail<3>();
      Vec dp = d.head<3>();
      for (int k = 0; k < 3; ++k) {
        dp[k] += o.position_noise * noise(noise_rng);
        rv[k] += o.rotation_noise * noise(noise_rng);
      }
      const double angle = rv.norm();
      const Mat dR = angle > 0 ? RotationAboutAxis(Vec(rv / angle), angle) : Mat::Identity();
      X = Pose<double>::Make(dR * X.R, X.p + dp);
      trial.streams[hand].t.push_back(t);
      trial.streams[hand].X.push_back(X);
    }
  }
  return out;
}

}  // namespace rtw::replay
