// Joint-space control of the twin at 1 kHz: a PID servo per actuated joint
// (legs, gross rotation, the three wrist motors through the coupling) with
// the commands clamped to the MJCF joint ranges and a gravity feed-forward,
// and the heartbeat watchdog that cuts every actuator when the control program
// stops beating (thesis sec. 2.5), its timeout counted in whole periods.
//
// Model/data split: gains in ServoConfig, integrator state in ServoState; the
// functions keep nothing hidden.
#ifndef RTW_TWIN_SERVO_H_
#define RTW_TWIN_SERVO_H_

#include <array>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "rtwin/twin/arm_binding.h"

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
  // Adds the actuator efforts that hold the arm against gravity at the
  // current configuration (GravityFeedForward).
  bool gravity_feedforward = true;
  // Control periods between two solves of the feed-forward (it changes with
  // the configuration only; the solve costs about as much as a step of the
  // arm alone).
  int feedforward_every = 10;
  // Adds the legs' Coulomb friction (the MJCF frictionloss of the
  // self-locking lead screws) in the direction of the commanded velocity,
  // smoothed over friction_speed (m/s).
  bool friction_feedforward = true;
  double friction_speed = 5e-4;
};

// Per arm: the integral of each actuated joint's error, in the order legs
// 1-3, gross rotation, wrist motors 1-3, and the cached gravity feed-forward.
struct ServoState {
  std::array<double, 7> integral{};
  std::array<double, 7> feedforward{};  // the last GravityFeedForward
  int feedforward_age = -1;             // periods since it was solved; -1: never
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
// updates the integrators; returns the tracking errors against the target
// clamped to the joint ranges (ClampToRanges; a clamped value gets no velocity
// feed-forward). `clamped`, when given, receives ClampToRanges' mask.
TrackingError ServoUpdate(const mjModel* model, mjData* data, const ArmBinding& arm,
                          const ServoConfig& config, const ServoTarget& target,
                          double dt, ServoState* state, int* clamped = nullptr);

// Actuator efforts (legs N, gross rotation and wrist motors N m; order of
// ServoState) that hold the arm still against gravity: the least-squares
// solution u of B u + J_eq^T lambda = qfrc_bias over the arm's dofs, with B the
// actuators' transmission and J_eq the arm's equality constraints (closed
// loops, fulcrum, cables) as the last mj_forward left them in `data`. Zero
// when data holds no constraint rows yet.
std::array<double, 7> GravityFeedForward(const mjModel* model, const mjData* data,
                                         const ArmBinding& arm);

// Heartbeat watchdog: when no heartbeat came for longer than `timeout`, every
// actuator command is cut (and stays cut: the real robot needs a reset). The
// timeout counts whole control periods: TimeoutPeriods(w) periods without a
// heartbeat are tolerated, the check one period later trips, whatever the
// rounding of the times.
struct Watchdog {
  double timeout = 0.010;        // s
  double period = 0.001;         // s, the control period (one check per period)
  double last_heartbeat = 0.0;   // s
  bool tripped = false;
  double tripped_at = -1.0;      // s, when it tripped
};

// The timeout in whole periods: ceil(timeout / period), at least 1.
int TimeoutPeriods(const Watchdog& w);

// Records a heartbeat at time t.
inline void Heartbeat(Watchdog* w, double t) { w->last_heartbeat = t; }

// Checks the watchdog at time t. Returns true when it trips at this call;
// once tripped, CutPower must be applied every step.
bool WatchdogExpired(Watchdog* w, double t);

// Sets every actuator command of the model to zero.
void CutPower(const mjModel* model, mjData* data);

}  // namespace rtw::twin

#endif  // RTW_TWIN_SERVO_H_
