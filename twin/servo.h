// Joint-space control of the twin at 1 kHz: a PID servo per actuated joint
// (legs, gross rotation, the three wrist motors through the coupling) and the
// heartbeat watchdog that cuts every actuator when the control program stops
// beating (thesis sec. 2.5).
//
// Model/data split: gains in ServoConfig, integrator state in ServoState; the
// functions keep nothing hidden.
#ifndef RTW_TWIN_SERVO_H_
#define RTW_TWIN_SERVO_H_

#include <array>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "twin/arm_binding.h"

namespace rtw::twin {

struct PidGains {
  double kp = 0;       // per unit error
  double ki = 0;       // per unit error and second
  double kd = 0;       // per unit velocity error
  double i_limit = 0;  // bound on |ki * integral| (actuator units)
};

// Gains tuned for the nominal MJCF (mjcf/rtw/README.md): legs in N/m,
// gross rotation and wrist motors in N m/rad.
struct ServoConfig {
  PidGains leg{4.0e4, 2.0e5, 1.2e3, 120.0};
  PidGains gross_rotation{2.0, 20.0, 0.05, 0.2};
  PidGains wrist_motor{0.3, 3.0, 0.005, 0.05};
};

// Per arm: the integral of each actuated joint's error, in the order legs
// 1-3, gross rotation, wrist motors 1-3.
struct ServoState {
  std::array<double, 7> integral{};
};

// Targets of one arm: positions and (optional) velocities.
struct ServoTarget {
  ActuatedJoints position;
  ActuatedJoints velocity;  // feed-forward; zeros for set points
};

// Tracking errors (target - measured) of one arm's actuated joints, same
// order as ServoState: legs (m), gross rotation (rad), wrist motors (rad).
using TrackingError = std::array<double, 7>;

// Computes the arm's actuator commands into d->ctrl (clamped to ctrlrange) and
// updates the integrators; returns the tracking errors.
TrackingError ServoUpdate(const mjModel* model, mjData* data, const ArmBinding& arm,
                          const ServoConfig& config, const ServoTarget& target,
                          double dt, ServoState* state);

// Heartbeat watchdog: when no heartbeat came for longer than `timeout`, every
// actuator command is cut (and stays cut: the real robot needs a reset).
struct Watchdog {
  double timeout = 0.010;        // s
  double last_heartbeat = 0.0;   // s
  bool tripped = false;
  double tripped_at = -1.0;      // s, when it tripped
};

// Records a heartbeat at time t.
inline void Heartbeat(Watchdog* w, double t) { w->last_heartbeat = t; }

// Checks the watchdog at time t. Returns true when it trips at this call;
// once tripped, CutPower must be applied every step.
bool WatchdogExpired(Watchdog* w, double t);

// Sets every actuator command of the model to zero.
void CutPower(const mjModel* model, mjData* data);

}  // namespace rtw::twin

#endif  // RTW_TWIN_SERVO_H_
