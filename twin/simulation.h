// Simulation of the twin following joint trajectories through the servo at
// 1 kHz (one control step per MuJoCo step), with the heartbeat watchdog.
#ifndef RTW_TWIN_SIMULATION_H_
#define RTW_TWIN_SIMULATION_H_

#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/servo.h"
#include "rtwin/twin/stepping_loop.h"

namespace rtw::twin {

struct JointSample {
  double t = 0;  // s
  ActuatedJoints q;
};

// Samples of one arm, strictly increasing in time. Between samples the target
// is interpolated linearly (with the slope as velocity feed-forward); before
// the first and after the last it holds.
struct ArmTrajectory {
  std::vector<JointSample> samples;
};

ServoTarget SampleTrajectory(const ArmTrajectory& trajectory, double t);

// Limits of ReadJointTrajectories: samples at 0..kMaxTrajectoryTime s (the
// longest `sim --duration`), at most kMaxSampleGap s apart, so that a typo
// such as t = 1e6 is an error instead of a run that never ends.
inline constexpr double kMaxTrajectoryTime = 3600.0;
inline constexpr double kMaxSampleGap = 60.0;

// Follows one joint trajectory per arm, in the loop's arm order.
class TrajectoryController : public Controller {
 public:
  explicit TrajectoryController(std::vector<ArmTrajectory> trajectories)
      : trajectories_(std::move(trajectories)) {}
  void Update(const mjModel* model, const mjData* data, double t,
              std::span<ServoTarget> targets) override;
  const std::vector<ArmTrajectory>& trajectories() const { return trajectories_; }

 private:
  std::vector<ArmTrajectory> trajectories_;
};

// The first sample of every arm, or the arm's configuration in `qpos` for an
// arm without samples: the start of StartAtRest.
std::vector<ActuatedJoints> TrajectoryStarts(const std::vector<ArmBinding>& arms,
                                             const std::vector<ArmTrajectory>& trajectories,
                                             const double* qpos);

// Reads a joint-trajectory CSV `t,arm,l1,l2,l3,t6,m5,m6,grip` (s, left|right,
// m, rad, m; docs/formats.md) into one trajectory per arm of `arms` (matched
// by prefix). Throws InputError (file:line:column) for a malformed row, an
// arm the model does not have, or time not increasing within an arm.
// *t_end is the last time stamp.
std::vector<ArmTrajectory> ReadJointTrajectories(const std::string& path,
                                                 const std::vector<ArmBinding>& arms,
                                                 double* t_end);

// The actuated values of the arm in qpos (legs, t6, yaw, roll, grip).
ActuatedJoints ActuatedFromQpos(const ArmBinding& arm, const double* qpos);

struct SimulationOptions {
  double duration = 1.0;  // s
  LoopOptions loop;       // servo gains, heartbeat, watchdog
};

// One arm at one control step.
struct ArmStepRecord {
  double t = 0;
  int arm = 0;                 // index into the bindings
  Pose<double> X_WE;           // E (the wrist_center site) in the world W
  TrackingError error{};       // target - measured, see servo.h
  double equality_residual = 0;  // largest |residual| of the arm's equalities
  bool heartbeat_ok = true;    // false once the watchdog cut the power
};

struct SimulationSummary {
  int steps = 0;
  bool watchdog_tripped = false;
  double watchdog_tripped_at = -1;
  double max_equality_residual = 0;
};

// Starts every arm that has a trajectory at its first sample (FullQpos, at
// rest); arms with an empty trajectory hold their current configuration.
// Steps for options.duration, calling `sink` for every arm after every step.
// Throws SimulationError on any MuJoCo warning or unstable state, and
// std::invalid_argument when a first sample is unreachable.
SimulationSummary Simulate(const mjModel* model, mjData* data,
                           const std::vector<ArmBinding>& arms,
                           const std::vector<SlaveGeometry>& geometries,
                           const std::vector<ArmTrajectory>& trajectories,
                           const SimulationOptions& options,
                           const std::function<void(const ArmStepRecord&)>& sink);

}  // namespace rtw::twin

#endif  // RTW_TWIN_SIMULATION_H_
