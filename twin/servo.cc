#include "twin/servo.h"

#include <algorithm>
#include <cmath>

namespace rtw::twin {
namespace {

double Pid(const PidGains& g, double error, double velocity_error, double dt,
           double* integral) {
  *integral += error * dt;
  // Anti-windup: the integral's contribution stays within i_limit.
  if (g.ki > 0) {
    const double bound = g.i_limit / g.ki;
    *integral = std::clamp(*integral, -bound, bound);
  }
  return g.kp * error + g.ki * *integral + g.kd * velocity_error;
}

void SetCtrl(const mjModel* m, mjData* d, int actuator, double u) {
  if (m->actuator_ctrllimited[actuator]) {
    u = std::clamp(u, m->actuator_ctrlrange[2 * actuator], m->actuator_ctrlrange[2 * actuator + 1]);
  }
  d->ctrl[actuator] = u;
}

}  // namespace

TrackingError ServoUpdate(const mjModel* m, mjData* d, const ArmBinding& a,
                          const ServoConfig& c, const ServoTarget& target, double dt,
                          ServoState* s) {
  TrackingError e{};
  for (int i = 0; i < 3; ++i) {
    e[i] = target.position.l[i] - d->qpos[a.q_leg[i]];
    const double ev = target.velocity.l[i] - d->qvel[a.v_leg[i]];
    SetCtrl(m, d, a.act_leg[i], Pid(c.leg, e[i], ev, dt, &s->integral[i]));
  }
  e[3] = target.position.t6 - d->qpos[a.q_t6];
  SetCtrl(m, d, a.act_t6,
          Pid(c.gross_rotation, e[3], target.velocity.t6 - d->qvel[a.v_t6], dt, &s->integral[3]));
  const Eigen::Vector3d motors =
      MotorAngles(a, target.position.m5, target.position.m6, target.position.grip);
  const Eigen::Vector3d motor_speeds =
      MotorAngles(a, target.velocity.m5, target.velocity.m6, target.velocity.grip);
  for (int k = 0; k < 3; ++k) {
    e[4 + k] = motors[k] - d->qpos[a.q_motor[k]];
    const double ev = motor_speeds[k] - d->qvel[a.v_motor[k]];
    SetCtrl(m, d, a.act_motor[k], Pid(c.wrist_motor, e[4 + k], ev, dt, &s->integral[4 + k]));
  }
  return e;
}

bool WatchdogExpired(Watchdog* w, double t) {
  if (w->tripped) return false;
  if (t - w->last_heartbeat > w->timeout) {
    w->tripped = true;
    w->tripped_at = t;
    return true;
  }
  return false;
}

void CutPower(const mjModel* m, mjData* d) {
  for (int i = 0; i < m->nu; ++i) d->ctrl[i] = 0;
}

}  // namespace rtw::twin
