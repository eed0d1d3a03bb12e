#include "rtwin/twin/servo.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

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

std::array<double, 7> GravityFeedForward(const mjModel* m, const mjData* d,
                                         const ArmBinding& a) {
  std::array<double, 7> u{};
  const int n = static_cast<int>(a.dofs.size());
  if (d->nefc == 0 || n == 0) return u;
  // Columns of the arm's dofs; the actuators are motors on single joints.
  std::vector<int> column(m->nv, -1);
  for (int k = 0; k < n; ++k) column[a.dofs[k]] = k;
  std::vector<int> rows;
  for (int r = 0; r < d->nefc; ++r) {
    if (d->efc_type[r] != mjCNSTR_EQUALITY) continue;
    if (std::find(a.equalities.begin(), a.equalities.end(), d->efc_id[r]) == a.equalities.end()) {
      continue;
    }
    rows.push_back(r);
  }
  const int na = 7;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, na + static_cast<int>(rows.size()));
  const int act_dof[7] = {a.v_leg[0], a.v_leg[1], a.v_leg[2], a.v_t6,
                          a.v_motor[0], a.v_motor[1], a.v_motor[2]};
  for (int k = 0; k < na; ++k) A(column[act_dof[k]], k) = 1;
  const bool sparse = mj_isSparse(m);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const int r = rows[i];
    if (sparse) {
      const int adr = d->efc_J_rowadr[r];
      for (int k = 0; k < d->efc_J_rownnz[r]; ++k) {
        const int c = column[d->efc_J_colind[adr + k]];
        if (c >= 0) A(c, na + static_cast<int>(i)) = d->efc_J[adr + k];
      }
    } else {
      for (int v = 0; v < m->nv; ++v) {
        if (column[v] >= 0) A(column[v], na + static_cast<int>(i)) = d->efc_J[r * m->nv + v];
      }
    }
  }
  Eigen::VectorXd g(n);
  for (int k = 0; k < n; ++k) g[k] = d->qfrc_bias[a.dofs[k]] - d->qfrc_passive[a.dofs[k]];
  const Eigen::VectorXd x = A.completeOrthogonalDecomposition().solve(g);
  for (int k = 0; k < na; ++k) u[k] = std::isfinite(x[k]) ? x[k] : 0.0;
  return u;
}

TrackingError ServoUpdate(const mjModel* m, mjData* d, const ArmBinding& a,
                          const ServoConfig& c, const ServoTarget& raw_target, double dt,
                          ServoState* s, int* clamped) {
  ServoTarget target = raw_target;
  const int mask = ClampToRanges(m, a, &target.position);
  if (clamped != nullptr) *clamped = mask;
  // A clamped value holds at its limit: no velocity feed-forward.
  for (int i = 0; i < 3; ++i) {
    if (mask & (1 << i)) target.velocity.l[i] = 0;
  }
  if (mask & (1 << 3)) target.velocity.t6 = 0;
  if (mask & (1 << 4)) target.velocity.m5 = 0;
  if (mask & (1 << 5)) target.velocity.m6 = 0;
  if (mask & (1 << 6)) target.velocity.grip = 0;
  std::array<double, 7> ff{};
  if (c.gravity_feedforward) {
    if (s->feedforward_age < 0 || s->feedforward_age >= c.feedforward_every) {
      s->feedforward = GravityFeedForward(m, d, a);
      // No constraint rows yet (before the first mj_forward): solve again next period.
      s->feedforward_age = d->nefc > 0 ? 0 : -1;
    }
    if (s->feedforward_age >= 0) ++s->feedforward_age;
    ff = s->feedforward;
  }
  TrackingError e{};
  for (int i = 0; i < 3; ++i) {
    e[i] = target.position.l[i] - d->qpos[a.q_leg[i]];
    const double ev = target.velocity.l[i] - d->qvel[a.v_leg[i]];
    const double friction =
        c.friction_feedforward
            ? m->dof_frictionloss[a.v_leg[i]] * std::tanh(target.velocity.l[i] / c.friction_speed)
            : 0.0;
    SetCtrl(m, d, a.act_leg[i], ff[i] + friction + Pid(c.leg, e[i], ev, dt, &s->integral[i]));
  }
  e[3] = target.position.t6 - d->qpos[a.q_t6];
  SetCtrl(m, d, a.act_t6,
          ff[3] + Pid(c.gross_rotation, e[3], target.velocity.t6 - d->qvel[a.v_t6], dt,
                      &s->integral[3]));
  const Eigen::Vector3d motors =
      MotorAngles(a, target.position.m5, target.position.m6, target.position.grip);
  const Eigen::Vector3d motor_speeds =
      MotorAngles(a, target.velocity.m5, target.velocity.m6, target.velocity.grip);
  for (int k = 0; k < 3; ++k) {
    e[4 + k] = motors[k] - d->qpos[a.q_motor[k]];
    const double ev = motor_speeds[k] - d->qvel[a.v_motor[k]];
    SetCtrl(m, d, a.act_motor[k],
            ff[4 + k] + Pid(c.wrist_motor, e[4 + k], ev, dt, &s->integral[4 + k]));
  }
  return e;
}

int TimeoutPeriods(const Watchdog& w) {
  return std::max(1, static_cast<int>(std::ceil(w.timeout / w.period - 1e-9)));
}

bool WatchdogExpired(Watchdog* w, double t) {
  if (w->tripped) return false;
  // Whole periods since the last beat (the times are multiples of the period
  // up to rounding).
  const long missed = std::lround((t - w->last_heartbeat) / w->period);
  if (missed > TimeoutPeriods(*w)) {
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
