// The one stepping loop of the twin and its controller seam.
//
// Every caller that drives the twin (sim, render, replay --sim, the dynamics
// calibration's synthetic recordings, the benchmarks, teleoperation) goes
// through SteppingLoop: per control period (one MuJoCo step, 1 kHz in the
// bundled models) it sends the heartbeat, checks the watchdog, asks the
// Controller for one ServoTarget per arm, runs the joint servo, cuts the power
// once the watchdog tripped, and steps with StepChecked (any MuJoCo warning or
// unstable state throws SimulationError with the time and the cause; the loop
// keeps the Fault and never steps again: docs/twin.md, "Faults during a run").
//
// A run is SteppingLoop::Run: it steps to a time or until the controller asks
// to stop or a fault ends it, and returns a RunStatus (the reason as an enum,
// the time, a message) instead of throwing.
//
// A new controller is one class derived from Controller.
#ifndef RTW_TWIN_STEPPING_LOOP_H_
#define RTW_TWIN_STEPPING_LOOP_H_

#include <functional>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "rtwin/src/geometry.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/servo.h"

namespace rtw::twin {

// Computes the servo targets of every arm once per control period.
class Controller {
 public:
  virtual ~Controller() = default;
  // Targets for the control period that starts at `t` (s since the loop
  // started). `targets` has one entry per arm of the loop, in the loop's arm
  // order, holding the previous period's targets. `data` is the state at `t`
  // (positions, velocities, sensors of the last step).
  virtual void Update(const mjModel* model, const mjData* data, double t,
                      std::span<ServoTarget> targets) = 0;
  // Called after the servo wrote data->ctrl and before the step: a controller
  // may set actuators the servo does not drive (a tool force, say). Not called
  // once the watchdog has cut the power.
  virtual void AfterServo(const mjModel* /*model*/, mjData* /*data*/, double /*t*/) {}
  // Why the run must stop after the current period (the state diverged, a
  // target was unreachable), or empty to go on. SteppingLoop::Run asks after
  // every step.
  virtual std::string StopRequest() const { return {}; }
};

// Why a run stopped.
enum class StopReason {
  kReachedEnd,      // it ran to the requested time
  kControllerStop,  // the controller asked to stop (Controller::StopRequest)
  kFault,           // a MuJoCo warning or a bad state (SteppingLoop::fault())
};
// "reached_end", "controller_stop", "fault".
const char* StopReasonName(StopReason reason);

// How a run ended (Drake's SimulatorStatus): the reason, the loop time of the
// last completed step and a message (empty when it reached the end; the
// controller's request; SimulationError's what() for a fault).
struct RunStatus {
  StopReason reason = StopReason::kReachedEnd;
  double time_s = 0;  // s since the loop started
  std::string message;
  bool reached_end() const { return reason == StopReason::kReachedEnd; }
};

// Called after every step of SteppingLoop::Run (a video's frames, a recorder).
using StepObserver = std::function<void()>;

// Targets from a function of time (benchmarks, synthetic excitations).
class FunctionController : public Controller {
 public:
  using TargetFunction = std::function<void(double t, std::span<ServoTarget> targets)>;
  explicit FunctionController(TargetFunction f) : f_(std::move(f)) {}
  void Update(const mjModel*, const mjData*, double t, std::span<ServoTarget> targets) override {
    f_(t, targets);
  }

 private:
  TargetFunction f_;
};

struct LoopOptions {
  ServoConfig servo;
  // The control program stops sending heartbeats from this time on (s since
  // the loop started): a crashed controller, for the watchdog tests.
  double heartbeat_stop_at = std::numeric_limits<double>::infinity();
  double watchdog_timeout = 0.010;  // s
};

// Result of starting the arms: which arm's start configuration FullQpos
// could not reach, and why.
struct StartStatus {
  Status status = Status::kOk;
  int arm = -1;  // index into the loop's arms; -1 when every arm started
  bool ok() const { return status == Status::kOk; }
};

// The loop over one model and data. It keeps the per-arm servo integrators,
// the last targets and tracking errors, and the watchdog: the loop's state,
// apart from mjData. The model, data and controller must outlive it.
class SteppingLoop {
 public:
  SteppingLoop(const mjModel* model, mjData* data, std::vector<ArmBinding> arms,
               Controller* controller, LoopOptions options = {});

  // Puts every arm k at `start[k]` (FullQpos with `geometries[k]`), at rest,
  // and runs mj_forward; the loop's clock starts at data->time. Stops at the
  // first arm that cannot be placed (data then holds the arms before it).
  StartStatus StartAtRest(const std::vector<SlaveGeometry>& geometries,
                          const std::vector<ActuatedJoints>& start);
  // Starts the clock at data->time as it is (the caller set the state).
  void StartHere();

  // One control period and one MuJoCo step: Control() then Advance().
  void Step() {
    Control();
    Advance();
  }
  // Heartbeat, watchdog, controller targets, servo, power cut: d->ctrl for
  // the next step. Split from Advance() for callers that record the commands.
  void Control();
  // StepChecked: throws SimulationError on a MuJoCo warning or bad state,
  // with the fault's time in the loop's clock (time() of the step that
  // failed). The loop keeps the fault; Control() and Advance() throw it again.
  void Advance();
  // Steps while time() < t - timestep/2.
  void StepUntil(double t);
  // The run: Step() while time() < t_end - timestep/2, after each step calls
  // `after_step` (when given) and then asks the controller's StopRequest().
  // A fault ends it with StopReason::kFault (never a SimulationError thrown);
  // exceptions of the controller or the observer propagate.
  RunStatus Run(double t_end, const StepObserver& after_step = nullptr);

  // s since the loop started.
  double time() const { return data_->time - t0_; }
  int steps() const { return steps_; }
  const std::vector<ArmBinding>& arms() const { return arms_; }
  // Tracking errors (target - measured) of the last Control(), per arm.
  const std::vector<TrackingError>& errors() const { return errors_; }
  const std::vector<ServoTarget>& targets() const { return targets_; }
  const Watchdog& watchdog() const { return watchdog_; }
  // The fault that stopped the loop, if one did. The data then hold what
  // MuJoCo left (after a bad qpos/qvel/qacc: its reset state).
  const std::optional<Fault>& fault() const { return fault_; }
  const mjModel* model() const { return model_; }
  mjData* data() const { return data_; }

 private:
  const mjModel* model_;
  mjData* data_;
  std::vector<ArmBinding> arms_;
  Controller* controller_;
  LoopOptions options_;
  std::vector<ServoState> servo_states_;
  std::vector<ServoTarget> targets_;
  std::vector<TrackingError> errors_;
  Watchdog watchdog_;
  double t0_ = 0;
  int steps_ = 0;
  std::optional<Fault> fault_;
};

}  // namespace rtw::twin

#endif  // RTW_TWIN_STEPPING_LOOP_H_
