#include "rtwin/src/demo_trajectory.h"

#include <algorithm>
#include <cmath>

#include "rtwin/src/se3.h"

namespace rtw {
namespace {

constexpr double kNeedleRadius = 0.026 / kPi;  // semicircle of 26 mm arc length

struct Key {
  double t;                  // s, fraction of the duration
  Eigen::Vector3d p;         // tip position in S (m)
  Eigen::Quaterniond q;      // orientation of T in S
};

// Minimum-jerk blend 0 -> 1.
double MinJerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
}

Pose<double> Interpolate(const std::vector<Key>& keys, double u) {
  if (u <= keys.front().t) return PoseFromQuaternion(keys.front().p, keys.front().q);
  for (std::size_t k = 1; k < keys.size(); ++k) {
    if (u <= keys[k].t) {
      const Key& a = keys[k - 1];
      const Key& b = keys[k];
      const double s = MinJerk((u - a.t) / (b.t - a.t));
      return PoseFromQuaternion(a.p + s * (b.p - a.p), a.q.slerp(s, b.q));
    }
  }
  return PoseFromQuaternion(keys.back().p, keys.back().q);
}

Eigen::Quaterniond Orientation(const Eigen::Matrix3d& R) { return Eigen::Quaterniond(R); }

}  // namespace

std::vector<TimedPose> DemoTipTrajectory(Arm arm, double duration, double rate) {
  const Eigen::Matrix3d R_SF = PortFrameInTarget(arm).R;
  // Needle centre above the midpoint of entry (y = -5 mm) and exit (+5 mm).
  const double h = std::sqrt(kNeedleRadius * kNeedleRadius - 0.005 * 0.005);
  const Eigen::Vector3d c(0, 0, h);
  const auto about_needle = [](double phi) { return RotX(phi); };
  std::vector<Key> keys;
  std::vector<TimedPose> out;
  if (arm == Arm::kRight) {
    // Grasper bent 40 deg by the wrist, holding the needle's tail.
    const Eigen::Matrix3d R0 = R_SF * RotX(40.0 * kDeg);
    const Eigen::Vector3d grip0 = c + Eigen::Vector3d(0, -kNeedleRadius, 0.0);
    const double phi0 = -70.0 * kDeg, phi1 = 70.0 * kDeg;
    keys.push_back({0.00, Eigen::Vector3d(0.03, -0.02, 0.04), Orientation(R0)});
    keys.push_back({0.25, c + about_needle(phi0) * (grip0 - c),
                    Orientation(about_needle(phi0) * R0)});
    // Needle drive as a series of keys on the circle (rotation about c).
    const int n = 8;
    for (int k = 1; k <= n; ++k) {
      const double phi = phi0 + (phi1 - phi0) * k / n;
      keys.push_back({0.25 + 0.45 * k / n, c + about_needle(phi) * (grip0 - c),
                      Orientation(about_needle(phi) * R0)});
    }
    keys.push_back({1.00, Eigen::Vector3d(0.03, 0.03, 0.05),
                    Orientation(R_SF * RotX(20.0 * kDeg) * RotZ(60.0 * kDeg))});
  } else {
    const Eigen::Matrix3d R0 = R_SF * RotX(30.0 * kDeg);
    keys.push_back({0.00, Eigen::Vector3d(-0.02, 0.02, 0.03), Orientation(R0)});
    keys.push_back({0.30, Eigen::Vector3d(-0.008, 0.008, 0.002),
                    Orientation(R0 * RotZ(-30.0 * kDeg))});
    keys.push_back({0.70, Eigen::Vector3d(-0.006, 0.01, 0.004),
                    Orientation(R0 * RotZ(-40.0 * kDeg))});
    keys.push_back({1.00, Eigen::Vector3d(-0.03, 0.02, 0.05),
                    Orientation(R_SF * RotX(50.0 * kDeg) * RotZ(90.0 * kDeg))});
  }
  const int samples = std::max(1, static_cast<int>(std::lround(duration * rate)) + 1);
  out.reserve(samples);
  for (int i = 0; i < samples; ++i) {
    const double t = i / rate;
    out.push_back({t, Interpolate(keys, duration > 0 ? t / duration : 0.0)});
  }
  return out;
}

std::vector<TimedPose> DemoWristTrajectory(const SlaveGeometry& geometry, Arm arm,
                                           double duration, double rate) {
  const Pose<double> X_FS = PortFrameInTarget(arm).inverse();
  const Pose<double> X_TE =
      Pose<double>::Translation(Eigen::Vector3d(0, 0, geometry.wrist_to_tip));
  std::vector<TimedPose> out = DemoTipTrajectory(arm, duration, rate);
  for (TimedPose& s : out) s.X = X_FS * s.X * X_TE;
  return out;
}

}  // namespace rtw
