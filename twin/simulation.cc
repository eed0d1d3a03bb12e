#include "rtwin/twin/simulation.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/csv.h"
#include "rtwin/twin/model.h"

namespace rtw::twin {
namespace {

ActuatedJoints Lerp(const ActuatedJoints& a, const ActuatedJoints& b, double s) {
  ActuatedJoints out;
  for (int i = 0; i < 3; ++i) out.l[i] = a.l[i] + s * (b.l[i] - a.l[i]);
  out.t6 = a.t6 + s * (b.t6 - a.t6);
  out.m5 = a.m5 + s * (b.m5 - a.m5);
  out.m6 = a.m6 + s * (b.m6 - a.m6);
  out.grip = a.grip + s * (b.grip - a.grip);
  return out;
}

ActuatedJoints Slope(const ActuatedJoints& a, const ActuatedJoints& b, double dt) {
  ActuatedJoints out;
  for (int i = 0; i < 3; ++i) out.l[i] = (b.l[i] - a.l[i]) / dt;
  out.t6 = (b.t6 - a.t6) / dt;
  out.m5 = (b.m5 - a.m5) / dt;
  out.m6 = (b.m6 - a.m6) / dt;
  out.grip = (b.grip - a.grip) / dt;
  return out;
}

}  // namespace

ServoTarget SampleTrajectory(const ArmTrajectory& traj, double t) {
  ServoTarget target;
  const auto& s = traj.samples;
  if (s.empty()) return target;
  if (t <= s.front().t) {
    target.position = s.front().q;
    return target;
  }
  if (t >= s.back().t) {
    target.position = s.back().q;
    return target;
  }
  const auto it = std::upper_bound(s.begin(), s.end(), t,
                                   [](double x, const JointSample& js) { return x < js.t; });
  const JointSample& b = *it;
  const JointSample& a = *(it - 1);
  target.position = Lerp(a.q, b.q, (t - a.t) / (b.t - a.t));
  target.velocity = Slope(a.q, b.q, b.t - a.t);
  return target;
}

std::vector<ArmTrajectory> ReadJointTrajectories(const std::string& path,
                                                 const std::vector<ArmBinding>& arms,
                                                 double* t_end) {
  const CsvTable table = ReadCsv(path);
  const char* names[] = {"t", "arm", "l1", "l2", "l3", "t6", "m5", "m6", "grip"};
  int col[9];
  for (int k = 0; k < 9; ++k) col[k] = table.RequireColumn(names[k]);
  std::vector<ArmTrajectory> out(arms.size());
  *t_end = 0;
  for (const CsvRow& row : table.rows) {
    const std::string& side = row.fields[col[1]];
    if (side != "left" && side != "right") {
      table.Fail(row, col[1], fmt::format("arm must be 'left' or 'right', got '{}'", side));
    }
    int k = -1;
    for (std::size_t i = 0; i < arms.size(); ++i) {
      // The arm alone (prefix "") takes either name.
      if (arms[i].prefix == side + "_" || (arms.size() == 1 && arms[i].prefix.empty())) {
        k = static_cast<int>(i);
      }
    }
    if (k < 0) table.Fail(row, col[1], fmt::format("the scene has no arm '{}'", side));
    JointSample js;
    js.t = table.Number(row, col[0]);
    js.q.l = {table.Number(row, col[2]), table.Number(row, col[3]), table.Number(row, col[4])};
    js.q.t6 = table.Number(row, col[5]);
    js.q.m5 = table.Number(row, col[6]);
    js.q.m6 = table.Number(row, col[7]);
    js.q.grip = table.Number(row, col[8]);
    auto& samples = out[k].samples;
    if (js.t < 0) {
      table.Fail(row, col[0], fmt::format("time {:g} s is negative (the simulation starts at 0)",
                                          js.t));
    }
    if (js.t > kMaxTrajectoryTime) {
      table.Fail(row, col[0],
                 fmt::format("time {:g} s is beyond the longest simulated run ({:g} s)", js.t,
                             kMaxTrajectoryTime));
    }
    if (!samples.empty() && js.t <= samples.back().t) {
      table.Fail(row, col[0], fmt::format("time {} does not increase (previous sample of "
                                          "this arm: {})",
                                          js.t, samples.back().t));
    }
    if (!samples.empty() && js.t - samples.back().t > kMaxSampleGap) {
      table.Fail(row, col[0],
                 fmt::format("{:g} s after the previous sample of this arm (at {:g} s): gaps "
                             "longer than {:g} s are refused (a typo in the time column?)",
                             js.t - samples.back().t, samples.back().t, kMaxSampleGap));
    }
    samples.push_back(js);
    *t_end = std::max(*t_end, js.t);
  }
  return out;
}

ActuatedJoints ActuatedFromQpos(const ArmBinding& a, const double* qpos) {
  ActuatedJoints j;
  for (int i = 0; i < 3; ++i) j.l[i] = qpos[a.q_leg[i]];
  j.t6 = qpos[a.q_t6];
  j.m5 = qpos[a.q_yaw];
  j.m6 = qpos[a.q_roll];
  j.grip = qpos[a.q_jaw_left] + qpos[a.q_jaw_right];
  return j;
}

void TrajectoryController::Update(const mjModel*, const mjData*, double t,
                                  std::span<ServoTarget> targets) {
  for (std::size_t k = 0; k < targets.size() && k < trajectories_.size(); ++k) {
    if (!trajectories_[k].samples.empty()) targets[k] = SampleTrajectory(trajectories_[k], t);
  }
}

std::vector<ActuatedJoints> TrajectoryStarts(const std::vector<ArmBinding>& arms,
                                             const std::vector<ArmTrajectory>& trajectories,
                                             const double* qpos) {
  std::vector<ActuatedJoints> start(arms.size());
  for (std::size_t k = 0; k < arms.size(); ++k) {
    start[k] = k < trajectories.size() && !trajectories[k].samples.empty()
                   ? trajectories[k].samples.front().q
                   : ActuatedFromQpos(arms[k], qpos);
  }
  return start;
}

SimulationSummary Simulate(const mjModel* m, mjData* d, const std::vector<ArmBinding>& arms,
                           const std::vector<SlaveGeometry>& geometries,
                           const std::vector<ArmTrajectory>& trajectories,
                           const SimulationOptions& options,
                           const std::function<void(const ArmStepRecord&)>& sink) {
  const std::size_t n = arms.size();
  if (geometries.size() != n || trajectories.size() != n) {
    throw std::invalid_argument("Simulate: one geometry and one trajectory per arm");
  }
  // Arms without samples hold where they are.
  std::vector<ArmTrajectory> plans = trajectories;
  for (std::size_t k = 0; k < n; ++k) {
    if (plans[k].samples.empty()) plans[k].samples.push_back({0.0, ActuatedFromQpos(arms[k], d->qpos)});
  }
  TrajectoryController controller(plans);
  SteppingLoop loop(m, d, arms, &controller, options.loop);
  const StartStatus started = loop.StartAtRest(geometries, TrajectoryStarts(arms, plans, d->qpos));
  if (!started.ok()) {
    throw std::invalid_argument(fmt::format("arm '{}': first sample (t = {} s) is not "
                                            "reachable: {}",
                                            arms[started.arm].prefix,
                                            plans[started.arm].samples.front().t,
                                            StatusWord(started.status)));
  }

  // Which arm each equality constraint belongs to.
  std::vector<int> eq_arm(m->neq, -1);
  for (std::size_t k = 0; k < n; ++k) {
    for (int e : arms[k].equalities) eq_arm[e] = static_cast<int>(k);
  }

  SimulationSummary summary;
  const int steps = static_cast<int>(std::lround(options.duration / m->opt.timestep));
  std::vector<double> residual(n);
  for (int step = 0; step < steps; ++step) {
    loop.Step();
    ++summary.steps;
    // Equality residuals of the constraints MuJoCo just solved.
    std::fill(residual.begin(), residual.end(), 0.0);
    for (int i = 0; i < d->nefc; ++i) {
      if (d->efc_type[i] != mjCNSTR_EQUALITY) continue;
      const int k = eq_arm[d->efc_id[i]];
      if (k >= 0) residual[k] = std::max(residual[k], std::abs(d->efc_pos[i]));
    }
    for (std::size_t k = 0; k < n; ++k) {
      ArmStepRecord r;
      r.t = loop.time();
      r.arm = static_cast<int>(k);
      const int s = arms[k].site_wrist;
      r.X_WE.p = Eigen::Vector3d(d->site_xpos + 3 * s);
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) r.X_WE.R(i, j) = d->site_xmat[9 * s + 3 * i + j];
      }
      r.error = loop.errors()[k];
      r.equality_residual = residual[k];
      r.heartbeat_ok = !loop.watchdog().tripped;
      summary.max_equality_residual = std::max(summary.max_equality_residual, residual[k]);
      if (sink) sink(r);
    }
  }
  summary.watchdog_tripped = loop.watchdog().tripped;
  summary.watchdog_tripped_at = loop.watchdog().tripped_at - (d->time - loop.time());
  return summary;
}

}  // namespace rtw::twin
