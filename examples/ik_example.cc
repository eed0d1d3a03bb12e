// Inverse kinematics of the RTW slave (rtw::core): a short line of wrist
// poses X_FE in the port frame F, solved with the closed-form IK of the
// reference geometry, then the Newton FK from the actuated joints back to
// the pose. Prints one row per pose and exits 1 if any pose is unreachable
// or the round trip is off by more than 1e-9 m / 1e-9 rad.
//
//   ik_example
#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>

#include <rtwin/src/geometry.h>
#include <rtwin/src/kinematics.h>
#include <rtwin/src/se3.h>

int main() {
  const rtw::SlaveGeometry g = rtw::ReferenceGeometry();
  rtw::IkOptions ik;  // approximate leg model, limits checked
  std::printf("%8s %8s %10s %10s %10s %8s %8s %8s  %s\n", "z_m", "tilt_deg", "l1_m", "l2_m", "l3_m",
              "t6_deg", "m5_deg", "m6_deg", "fk_error_m");
  int failures = 0;
  for (int i = 0; i <= 4; ++i) {
    // The wrist 8-12 cm inside the port, the tool tilted more and more about x.
    const double z = -0.08 - 0.01 * i;
    const double tilt = 0.1 * i;  // rad
    const rtw::Pose<double> X_FE = rtw::PoseFromQuaternion(
        Eigen::Vector3d(0.005 * i, 0.0, z),
        Eigen::Quaterniond(Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX())));
    const rtw::IkSolution<double> s = rtw::SolveIk(g, X_FE, ik);
    if (s.status != rtw::Status::kOk) {
      std::printf("pose %d: %s\n", i, rtw::StatusWord(s.status));
      ++failures;
      continue;
    }
    const rtw::FkSolution<double> f = rtw::SolveFk(g, s.q.l, s.q.t[5], s.q.m5, s.q.m6);
    const double dp = (f.X_FE.p - X_FE.p).norm();
    const double dr = Eigen::AngleAxisd(f.X_FE.R.transpose() * X_FE.R).angle();
    std::printf("%8.3f %8.1f %10.5f %10.5f %10.5f %8.2f %8.2f %8.2f  %.2e\n", z, tilt * 180 / M_PI,
                s.q.l[0], s.q.l[1], s.q.l[2], s.q.t[5] * 180 / M_PI, s.q.m5 * 180 / M_PI,
                s.q.m6 * 180 / M_PI, dp);
    if (f.status != rtw::Status::kOk || dp > 1e-9 || dr > 1e-9) ++failures;
  }
  std::printf("ik_example: %d of 5 poses failed\n", failures);
  return failures == 0 ? 0 : 1;
}
