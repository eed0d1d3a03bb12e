// A controller of your own driving the MuJoCo twin (rtw::twin): the arm
// starts at rest at the IK solution of a wrist pose 10 cm inside the port,
// then a Controller ramps the wrist yaw by 0.3 rad over 0.5 s and holds it;
// the twin's stepping loop (heartbeat, watchdog, 1 kHz PID servo, mj_step)
// runs it for 1 s. Prints the yaw commanded and reached and exits 1 if the
// run faults or the yaw is off by more than 0.01 rad at the end.
//
//   twin_controller_example ARM_XML     (e.g. <prefix>/share/rtwin/mjcf/rtw/rtw_arm.xml)
#include <cmath>
#include <cstdio>
#include <exception>
#include <span>

#include <rtwin/src/kinematics.h>
#include <rtwin/twin/arm_binding.h>
#include <rtwin/twin/model.h>
#include <rtwin/twin/simulation.h>
#include <rtwin/twin/stepping_loop.h>

namespace {

// Yaw ramp on top of a start configuration: targets once per control period.
class YawRamp : public rtw::twin::Controller {
 public:
  YawRamp(rtw::twin::ActuatedJoints start, double delta_rad, double ramp_s)
      : start_(start), delta_(delta_rad), ramp_(ramp_s) {}
  void Update(const mjModel*, const mjData*, double t,
              std::span<rtw::twin::ServoTarget> targets) override {
    rtw::twin::ServoTarget& target = targets[0];
    target.position = start_;
    target.position.m5 += delta_ * std::fmin(1.0, t / ramp_);
    target.velocity = {};
    target.velocity.m5 = t < ramp_ ? delta_ / ramp_ : 0.0;  // feed-forward (rad/s)
  }

 private:
  rtw::twin::ActuatedJoints start_;
  double delta_, ramp_;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: twin_controller_example ARM_XML\n");
    return 2;
  }
  try {
    rtw::twin::ModelPtr m = rtw::twin::LoadModel(argv[1]);
    rtw::twin::DataPtr d = rtw::twin::MakeData(m.get());
    const rtw::twin::ArmBinding arm = rtw::twin::BindArm(m.get(), "");
    const rtw::SlaveGeometry g = rtw::twin::GeometryFromModel(m.get(), arm);

    rtw::Pose<double> X_FE;
    X_FE.p = Eigen::Vector3d(0.0, 0.0, -0.10);  // m, in the port frame F
    const rtw::IkSolution<double> ik = rtw::SolveIk(g, X_FE);
    if (ik.status != rtw::Status::kOk) {
      std::fprintf(stderr, "twin_controller_example: start pose: %s\n", rtw::StatusWord(ik.status));
      return 1;
    }
    rtw::twin::ActuatedJoints start = rtw::twin::ActuatedFromIk(ik.q);
    start.m5 = 0.4;  // rad: away from the yaw singularity at 0

    YawRamp ramp(start, 0.3, 0.5);
    rtw::twin::SteppingLoop loop(m.get(), d.get(), {arm}, &ramp);
    const rtw::twin::StartStatus started = loop.StartAtRest({g}, {start});
    if (!started.ok()) {
      std::fprintf(stderr, "twin_controller_example: start: %s\n",
                   rtw::StatusWord(started.status));
      return 1;
    }
    const rtw::twin::RunStatus run = loop.Run(1.0);
    if (!run.reached_end()) {
      std::fprintf(stderr, "twin_controller_example: %s at t = %.3f s: %s\n",
                   rtw::twin::StopReasonName(run.reason), run.time_s, run.message.c_str());
      return 1;
    }
    const rtw::twin::ActuatedJoints reached = rtw::twin::ActuatedFromQpos(arm, d->qpos);
    const double commanded = start.m5 + 0.3;
    std::printf("twin_controller_example: %d steps to t = %.3f s, yaw commanded %.4f rad, "
                "reached %.4f rad\n",
                loop.steps(), loop.time(), commanded, reached.m5);
    return std::abs(reached.m5 - commanded) < 0.01 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "twin_controller_example: %s\n", e.what());
    return 1;
  }
}
