#include "rtwin/calibration/dynamics.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>

#include <ceres/ceres.h>
#include <fmt/format.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/parallel.h"
#include "rtwin/src/se3.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/servo.h"
#include "rtwin/twin/stepping_loop.h"

namespace rtw::calibration {
namespace {

using Clock = std::chrono::steady_clock;

// Optimiser coordinates: logarithms of the positive parameters, friction
// loss as is (it may be zero).
constexpr bool kLog[kNumDynamic] = {true, false, true, true, true, true};
// The solver keeps the log coordinates within this factor of the model's
// values.
constexpr double kLogBound = 1e3;
// Central-difference steps in those coordinates.
constexpr double kStep[kNumDynamic] = {1e-3, 1e-2, 1e-3, 1e-3, 1e-3, 1e-3};

std::array<double, kNumDynamic> ToX(const DynamicParameters& p) {
  std::array<double, kNumDynamic> v = p.ToArray(), x{};
  for (int k = 0; k < kNumDynamic; ++k) {
    x[k] = kLog[k] ? std::log(std::max(v[k], 1e-300)) : v[k];
  }
  return x;
}

DynamicParameters FromX(const double* x) {
  std::array<double, kNumDynamic> v{};
  for (int k = 0; k < kNumDynamic; ++k) v[k] = kLog[k] ? std::exp(x[k]) : std::max(x[k], 0.0);
  return DynamicParameters::FromArray(v);
}

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};

// The actuated joint values of a sample for FullQpos; the wrist from the
// joint-side readings when recorded, else through the nominal coupling.
twin::ActuatedJoints Actuated(const RecordingSample& s, const twin::ArmBinding& arm) {
  twin::ActuatedJoints j;
  j.l = s.leg;
  j.t6 = s.gross_rotation;
  const Eigen::Vector3d motors(s.motor[0], s.motor[1], s.motor[2]);
  const Eigen::Vector3d w = arm.coupling * motors;
  j.m5 = s.wrist ? (*s.wrist)[0] : w[0];
  j.m6 = s.wrist ? (*s.wrist)[1] : w[1];
  j.grip = w[2];
  return j;
}

// Readings of a sample as a vector: legs 1-3, gross rotation, motors 1-3,
// then yaw and roll when recorded.
std::vector<double> Readings(const RecordingSample& s) {
  std::vector<double> r = {s.leg[0],   s.leg[1],   s.leg[2],  s.gross_rotation,
                           s.motor[0], s.motor[1], s.motor[2]};
  if (s.wrist) {
    r.push_back((*s.wrist)[0]);
    r.push_back((*s.wrist)[1]);
  }
  return r;
}

void Detrend(double* r, int rows, int width);

struct Segment {
  int start = 0;   // sample index of the initial state
  int length = 0;  // samples simulated after it
  std::vector<double> qpos, qvel;
};

// Everything a rollout needs, shared read-only by the threads.
struct Replay {
  const mjModel* base = nullptr;
  twin::ArmBinding arm;
  std::vector<RecordingSample> samples;
  std::vector<Segment> segments;
  int substeps = 1;  // model steps per sample interval
  int stride = 1;
  bool wrist = false;
  std::vector<double> scale;  // residual scale per reading
  int num_residuals = 0;
  bool detrend = true;

  // Residuals (simulated - recorded) / scale of all segments; false when
  // the simulation fails (unstable, MuJoCo warning).
  bool Rollout(mjModel* m, mjData* d, const DynamicParameters& p, double* out) const {
    ApplyDynamics(m, arm, p);
    int r = 0;
    const int width = static_cast<int>(scale.size());
    try {
      for (const Segment& seg : segments) {
        const int first = r;
        mj_resetData(m, d);
        mju_copy(d->qpos, seg.qpos.data(), m->nq);
        mju_copy(d->qvel, seg.qvel.data(), m->nv);
        mj_forward(m, d);
        for (int k = 0; k < seg.length; ++k) {
          const RecordingSample& s = samples[seg.start + k];
          const std::array<double, 7>& u = *s.command;
          for (int i = 0; i < 3; ++i) d->ctrl[arm.act_leg[i]] = u[i];
          d->ctrl[arm.act_t6] = u[3];
          for (int i = 0; i < 3; ++i) d->ctrl[arm.act_motor[i]] = u[4 + i];
          for (int sub = 0; sub < substeps; ++sub) twin::StepChecked(m, d);
          if ((k + 1) % stride != 0) continue;
          const std::vector<double> rec = Readings(samples[seg.start + k + 1]);
          const double sim[9] = {d->qpos[arm.q_leg[0]],   d->qpos[arm.q_leg[1]],
                                 d->qpos[arm.q_leg[2]],   d->qpos[arm.q_t6],
                                 d->qpos[arm.q_motor[0]], d->qpos[arm.q_motor[1]],
                                 d->qpos[arm.q_motor[2]], d->qpos[arm.q_yaw],
                                 d->qpos[arm.q_roll]};
          for (std::size_t i = 0; i < rec.size(); ++i) out[r++] = (sim[i] - rec[i]) / scale[i];
        }
        if (detrend) Detrend(out + first, (r - first) / width, width);
      }
    } catch (const twin::SimulationError&) {
      return false;
    }
    return r == num_residuals;
  }
};

// Removes the least-squares line (offset and slope in time) from every
// channel of one segment's residuals (rows x width, row-major): what an
// error of the reconstructed initial position and velocity does to first
// order, so that it does not bias the parameters (variable projection).
void Detrend(double* r, int rows, int width) {
  if (rows < 3) return;
  const double mean_t = 0.5 * (rows - 1);
  double stt = 0;
  for (int i = 0; i < rows; ++i) stt += (i - mean_t) * (i - mean_t);
  for (int c = 0; c < width; ++c) {
    double mean = 0, sty = 0;
    for (int i = 0; i < rows; ++i) mean += r[i * width + c];
    mean /= rows;
    for (int i = 0; i < rows; ++i) sty += (i - mean_t) * r[i * width + c];
    const double slope = sty / stt;
    for (int i = 0; i < rows; ++i) r[i * width + c] -= mean + slope * (i - mean_t);
  }
}

// Local quadratic least-squares fit of readings around sample k (window
// +-w): smoothed value and rate of every reading.
void LocalFit(const std::vector<RecordingSample>& s, int k, int w, double dt,
              std::vector<double>* value, std::vector<double>* rate) {
  const int lo = std::max(0, k - w), hi = std::min(static_cast<int>(s.size()) - 1, k + w);
  const std::size_t n = Readings(s[k]).size();
  Eigen::MatrixXd A(hi - lo + 1, 3);
  Eigen::MatrixXd B(hi - lo + 1, static_cast<int>(n));
  for (int i = lo; i <= hi; ++i) {
    const double t = (i - k) * dt;
    A.row(i - lo) << 1, t, t * t;
    const std::vector<double> r = Readings(s[i]);
    for (std::size_t j = 0; j < n; ++j) B(i - lo, static_cast<int>(j)) = r[j];
  }
  const Eigen::MatrixXd c = A.colPivHouseholderQr().solve(B);
  value->resize(n);
  rate->resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    (*value)[j] = c(0, static_cast<int>(j));
    (*rate)[j] = c(1, static_cast<int>(j));
  }
}

RecordingSample WithReadings(RecordingSample s, const std::vector<double>& r) {
  for (int i = 0; i < 3; ++i) s.leg[i] = r[i];
  s.gross_rotation = r[3];
  for (int i = 0; i < 3; ++i) s.motor[i] = r[4 + i];
  if (r.size() > 7) s.wrist = std::array<double, 2>{r[7], r[8]};
  return s;
}

// Full qpos of a set of readings (FullQpos). The wrist motors follow the
// wrist joints through the coupling: the cables start unstretched. Setting
// them from the motor readings instead would start every segment with the
// readings' quantisation as a spurious stretch, which the fit answers with
// softer cables (a 2x bias of cable.timeconst in synthetic tests).
void StateOf(const mjModel* m, mjData* scratch, const twin::ArmBinding& arm,
             const SlaveGeometry& g, const RecordingSample& s, double* qpos) {
  mju_copy(qpos, m->qpos0, m->nq);
  if (twin::FullQpos(m, scratch, arm, g, Actuated(s, arm), qpos) != Status::kOk) {
    throw std::invalid_argument(
        fmt::format("line {}: the recorded joints are not reachable by the model", s.line));
  }
}

// Integrated autocorrelation time (in residual samples) of the residuals
// along the segments, averaged over channels: 1 + 2 sum of the lag
// correlations until they fall below 0.05.
double CorrelationTime(const Replay& replay, const std::vector<double>& r) {
  const int width = static_cast<int>(replay.scale.size());
  const int rows = static_cast<int>(r.size()) / width / static_cast<int>(replay.segments.size());
  double tau_sum = 0;
  int channels = 0;
  for (int c = 0; c < width; ++c) {
    std::vector<double> acf(rows, 0.0);
    for (std::size_t s = 0; s < replay.segments.size(); ++s) {
      const double* seg = r.data() + s * rows * width;
      for (int lag = 0; lag < rows; ++lag) {
        for (int i = 0; i + lag < rows; ++i) acf[lag] += seg[i * width + c] * seg[(i + lag) * width + c];
      }
    }
    if (acf[0] <= 0) continue;
    double tau = 1;
    for (int lag = 1; lag < rows / 2; ++lag) {
      const double rho = acf[lag] / acf[0];
      if (rho < 0.05) break;
      tau += 2 * rho;
    }
    tau_sum += tau;
    ++channels;
  }
  return channels > 0 ? std::max(1.0, tau_sum / channels) : 1.0;
}

// The least-squares problem: one residual block, parameters x (6), Jacobian
// by central differences over rollouts in parallel threads.
class RolloutCost : public ceres::CostFunction {
 public:
  RolloutCost(const Replay& replay, const std::array<bool, kNumDynamic>& free, int threads,
              int* rollouts)
      : replay_(replay), free_(free), rollouts_(rollouts) {
    set_num_residuals(replay.num_residuals);
    mutable_parameter_block_sizes()->push_back(kNumDynamic);
    for (int t = 0; t < std::max(1, threads); ++t) {
      models_.emplace_back(mj_copyModel(nullptr, replay.base));
      datas_.push_back(twin::MakeData(models_.back().get()));
    }
  }

  bool Evaluate(double const* const* p, double* residual, double** jacobian) const override {
    const double* x = p[0];
    // Rollout 0 at x, then +- steps of the free coordinates.
    std::vector<std::array<double, kNumDynamic>> points;
    std::array<double, kNumDynamic> x0{};
    std::copy(x, x + kNumDynamic, x0.begin());
    points.push_back(x0);
    std::vector<int> columns;
    if (jacobian != nullptr) {
      for (int k = 0; k < kNumDynamic; ++k) {
        if (!free_[k]) continue;
        columns.push_back(k);
        for (double sign : {1.0, -1.0}) {
          std::array<double, kNumDynamic> xp = x0;
          xp[k] += sign * kStep[k];
          points.push_back(xp);
        }
      }
    }
    const int nr = num_residuals();
    std::vector<std::vector<double>> out(points.size(), std::vector<double>(nr));
    std::vector<char> ok(points.size(), 0);
    ParallelForEach(static_cast<std::int64_t>(points.size()), static_cast<int>(models_.size()),
                    [&](int worker, std::int64_t i) {
                      ok[i] = replay_.Rollout(models_[worker].get(), datas_[worker].get(),
                                              FromX(points[i].data()), out[i].data());
                    });
    *rollouts_ += static_cast<int>(points.size());
    if (!ok[0]) return false;
    std::copy(out[0].begin(), out[0].end(), residual);
    if (jacobian != nullptr && jacobian[0] != nullptr) {
      double* J = jacobian[0];
      std::fill(J, J + nr * kNumDynamic, 0.0);
      for (std::size_t c = 0; c < columns.size(); ++c) {
        const int k = columns[c];
        const std::vector<double>& plus = out[1 + 2 * c];
        const std::vector<double>& minus = out[2 + 2 * c];
        if (!ok[1 + 2 * c] || !ok[2 + 2 * c]) return false;
        for (int i = 0; i < nr; ++i) J[i * kNumDynamic + k] = (plus[i] - minus[i]) / (2 * kStep[k]);
      }
    }
    return true;
  }

 private:
  const Replay& replay_;
  std::array<bool, kNumDynamic> free_;
  int* rollouts_;
  std::vector<std::unique_ptr<mjModel, ModelDeleter>> models_;
  std::vector<twin::DataPtr> datas_;
};

double Quantize(double x, double step) { return step > 0 ? step * std::round(x / step) : x; }

}  // namespace

std::array<double, kNumDynamic> DynamicParameters::ToArray() const {
  return {leg_damping, leg_frictionloss, leg_armature, leg_gear, motor_damping, cable_timeconst};
}

DynamicParameters DynamicParameters::FromArray(const std::array<double, kNumDynamic>& v) {
  DynamicParameters p;
  p.leg_damping = v[0];
  p.leg_frictionloss = v[1];
  p.leg_armature = v[2];
  p.leg_gear = v[3];
  p.motor_damping = v[4];
  p.cable_timeconst = v[5];
  return p;
}

const std::array<const char*, kNumDynamic>& DynamicNames() {
  static const std::array<const char*, kNumDynamic> kNames = {
      "leg.damping", "leg.frictionloss", "leg.armature",
      "leg.gear",    "motor.damping",    "cable.timeconst"};
  return kNames;
}

const std::array<const char*, kNumDynamic>& DynamicUnits() {
  static const std::array<const char*, kNumDynamic> kUnits = {"N s/m", "N", "kg", "1", "N m s/rad", "s"};
  return kUnits;
}

DynamicParameters ReadDynamics(const mjModel* m, const twin::ArmBinding& arm) {
  DynamicParameters p;
  const int leg = arm.v_leg[0];
  p.leg_damping = m->dof_damping[leg];
  p.leg_frictionloss = m->dof_frictionloss[leg];
  p.leg_armature = m->dof_armature[leg];
  p.leg_gear = m->actuator_gear[6 * arm.act_leg[0]];
  p.motor_damping = m->dof_damping[arm.v_motor[0]];
  const int cable = twin::RequireId(m, mjOBJ_EQUALITY, arm.prefix + "yaw_cable");
  p.cable_timeconst = m->eq_solref[mjNREF * cable];
  return p;
}

void ApplyDynamics(mjModel* m, const twin::ArmBinding& arm, const DynamicParameters& p) {
  for (int i = 0; i < 3; ++i) {
    const int v = arm.v_leg[i];
    m->dof_damping[v] = p.leg_damping;
    m->dof_frictionloss[v] = p.leg_frictionloss;
    m->dof_armature[v] = p.leg_armature;
    m->actuator_gear[6 * arm.act_leg[i]] = p.leg_gear;
    m->dof_damping[arm.v_motor[i]] = p.motor_damping;
  }
  for (const char* name : {"yaw_cable", "roll_cable", "grip_cable"}) {
    const int e = mj_name2id(m, mjOBJ_EQUALITY, (arm.prefix + name).c_str());
    if (e >= 0) m->eq_solref[mjNREF * e] = p.cable_timeconst;
  }
}

std::array<ParameterRange, kNumDynamic> DynamicRanges(const mjModel* model,
                                                      const twin::ArmBinding& arm,
                                                      const DynamicParameters& nominal,
                                                      double fitted_gear) {
  std::array<ParameterRange, kNumDynamic> r;
  const std::array<double, kNumDynamic> v = nominal.ToArray();
  const char* const units[kNumDynamic] = {"N s/m", "N", "kg", "", "N m s/rad", "s"};
  for (int k = 0; k < kNumDynamic; ++k) {
    r[k].unit = units[k];
    // The model's values come from its drive train or were chosen plausible
    // (mjcf/rtw/README.md, "Drive train", "Masses and inertias");
    // identification refines them (the synthetic truth is 5-20% off). A
    // decade away, the model is not of the machine that was recorded, or
    // the fit ran away.
    if (kLog[k] && v[k] > 0) {
      r[k].lo = v[k] / 10;
      r[k].hi = v[k] * 10;
      r[k].why = fmt::format("within a factor 10 of the model's {:.6g}", v[k]);
    }
  }
  // Friction: the solver's bound 0, and the legs moved, so it is below the
  // largest force their actuators can apply.
  ParameterRange& friction = r[1];
  friction.lo = 0;
  friction.lo_is_bound = true;
  const int act = arm.act_leg[0];
  if (model->actuator_ctrllimited[act]) {
    const double umax = std::max(std::abs(model->actuator_ctrlrange[2 * act]),
                                 std::abs(model->actuator_ctrlrange[2 * act + 1]));
    friction.hi = umax * std::abs(fitted_gear);
    friction.why = fmt::format(
        "from the solver's bound 0 to the leg actuator's largest force {:.6g} N", friction.hi);
  } else {
    friction.why = "the solver's bound 0";
  }
  // Cable: MuJoCo's refsafe uses max(timeconst, 2 timestep), so nothing
  // shorter can be seen; a time constant above 1 / (2 pi 5 Hz) puts the
  // cables' own mode below the 5 Hz bandwidth the millirobot is built for
  // (thesis Table 2.1, spec/robot.md).
  ParameterRange& cable = r[5];
  cable.lo = 2 * model->opt.timestep;
  cable.hi = 1 / (2 * kPi * 5.0);
  cable.why =
      "from 2 timesteps, the shortest MuJoCo applies, to 1/(2 pi 5 Hz): the 5 Hz bandwidth of "
      "thesis Table 2.1";
  return r;
}

DynamicsResult IdentifyDynamics(const mjModel* model, const std::string& prefix,
                                const Recording& rec, const DynamicsOptions& o) {
  const auto t0 = Clock::now();
  const auto progress = [&](const std::string& s) {
    if (o.progress) o.progress(s);
  };
  Replay replay;
  replay.base = model;
  replay.arm = twin::BindArm(model, prefix);
  replay.samples = rec.samples;
  const std::vector<RecordingSample>& s = replay.samples;
  if (s.size() < 20) throw std::invalid_argument(rec.source + ": too few samples for dynamics");
  for (const RecordingSample& x : s) {
    if (!x.command) {
      throw std::invalid_argument(fmt::format(
          "{}:{}: dynamic identification needs the actuator commands (columns cmd_leg1.."
          "cmd_motor3) in every row",
          rec.source, x.line));
    }
  }
  replay.wrist = s.front().wrist.has_value();
  const double dt = s[1].t - s[0].t;
  const double ratio = dt / model->opt.timestep;
  if (std::abs(ratio - std::round(ratio)) > 1e-6 || std::round(ratio) < 1) {
    throw std::invalid_argument(fmt::format(
        "{}: the sample interval {} s is not a multiple of the model timestep {} s", rec.source,
        dt, model->opt.timestep));
  }
  for (std::size_t k = 1; k < s.size(); ++k) {
    if (std::abs(s[k].t - s[k - 1].t - dt) > 1e-6 * dt + 1e-9) {
      throw std::invalid_argument(fmt::format("{}:{}: samples must be evenly spaced ({} s)",
                                              rec.source, s[k].line, dt));
    }
  }
  replay.substeps = static_cast<int>(std::lround(ratio));
  replay.stride = std::max(1, o.residual_stride);
  replay.scale = {o.sigma_leg,   o.sigma_leg,   o.sigma_leg,   o.sigma_angle, o.sigma_motor,
                  o.sigma_motor, o.sigma_motor, o.sigma_angle, o.sigma_angle};
  if (!replay.wrist) replay.scale.resize(7);

  // Segments with their initial states from smoothed readings (a local
  // quadratic fit gives value and rate; the rate maps to qvel through two
  // nearby full configurations).
  const SlaveGeometry g = twin::GeometryFromModel(model, replay.arm);
  twin::DataPtr scratch = twin::MakeData(model);
  const int seg_len = std::max(replay.stride, static_cast<int>(std::lround(o.segment / dt)));
  const int window = 5;  // samples each side of the local fit
  for (int start = window; start + seg_len < static_cast<int>(s.size()); start += seg_len) {
    Segment seg;
    seg.start = start;
    seg.length = seg_len - (seg_len % replay.stride);
    std::vector<double> value, rate;
    LocalFit(s, start, window, dt, &value, &rate);
    seg.qpos.resize(model->nq);
    StateOf(model, scratch.get(), replay.arm, g, WithReadings(s[start], value), seg.qpos.data());
    const double h = 1e-4;
    std::vector<double> vp(value), vm(value), qp(model->nq), qm(model->nq);
    for (std::size_t j = 0; j < value.size(); ++j) {
      vp[j] += h * rate[j];
      vm[j] -= h * rate[j];
    }
    StateOf(model, scratch.get(), replay.arm, g, WithReadings(s[start], vp), qp.data());
    StateOf(model, scratch.get(), replay.arm, g, WithReadings(s[start], vm), qm.data());
    seg.qvel.resize(model->nv);
    mj_differentiatePos(model, seg.qvel.data(), 2 * h, qm.data(), qp.data());
    replay.segments.push_back(seg);
    replay.num_residuals += static_cast<int>(seg.length / replay.stride * replay.scale.size());
  }
  if (replay.segments.size() < 2) {
    throw std::invalid_argument(fmt::format(
        "{}: the recording is shorter than two segments of {} s", rec.source, o.segment));
  }

  DynamicsResult res;
  res.nominal = ReadDynamics(model, replay.arm);
  res.segments = static_cast<int>(replay.segments.size());
  res.residuals = replay.num_residuals;
  std::array<bool, kNumDynamic> user_frozen{};
  for (const std::string& key : o.freeze) {
    bool found = false;
    for (int k = 0; k < kNumDynamic; ++k) {
      if (key == DynamicNames()[k] || std::string(DynamicNames()[k]).rfind(key + ".", 0) == 0) {
        user_frozen[k] = found = true;
      }
    }
    if (!found) {
      throw OptionError("freeze", fmt::format(
                                      "'{}' is not a dynamic parameter (leg.damping, leg.frictionloss, "
                                      "leg.armature, leg.gear, motor.damping, cable.timeconst, or 'leg', "
                                      "'motor', 'cable')",
                                      key));
    }
  }

  // Identifiability at the nominal point.
  std::array<double, kNumDynamic> x = ToX(res.nominal);
  std::array<bool, kNumDynamic> all{};
  all.fill(true);
  const auto group_rms = [&](const std::vector<double>& r) {
    std::array<double, 4> sum{}, n{};
    const std::size_t width = replay.scale.size();
    for (std::size_t i = 0; i < r.size(); ++i) {
      const std::size_t j = i % width;
      const int grp = j < 3 ? 0 : j == 3 ? 1 : j < 7 ? 2 : 3;
      sum[grp] += std::pow(r[i] * replay.scale[j], 2);
      ++n[grp];
    }
    std::array<double, 4> out{};
    for (int k = 0; k < 4; ++k) out[k] = n[k] > 0 ? std::sqrt(sum[k] / n[k]) : 0.0;
    return out;
  };
  {
    RolloutCost probe(replay, all, o.threads, &res.rollouts);
    std::vector<double> r(replay.num_residuals), J(replay.num_residuals * kNumDynamic);
    const double* params[1] = {x.data()};
    double* jac[1] = {J.data()};
    if (!probe.Evaluate(params, r.data(), jac)) {
      throw std::runtime_error("dynamics: the replay fails with the nominal parameters");
    }
    res.rms_before = group_rms(r);
    Eigen::MatrixXd Jm = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                                  Eigen::RowMajor>>(J.data(), replay.num_residuals,
                                                                    kNumDynamic);
    std::vector<int> order, excluded;
    for (int k = 0; k < kNumDynamic; ++k) (user_frozen[k] ? excluded : order).push_back(k);
    res.identifiability = AnalyzeIdentifiability(Jm, order, excluded, o.rank_tolerance);
  }
  std::array<bool, kNumDynamic> free{};
  for (int k : res.identifiability.estimated) free[k] = true;
  progress(fmt::format("dynamics: {} segments, {} residuals; rank {} of {}, condition {:.3g}",
                       res.segments, res.residuals, res.identifiability.rank,
                       res.identifiability.parameters, res.identifiability.condition_number));

  // Least squares.
  const std::array<double, kNumDynamic> nominal_array = res.nominal.ToArray();
  ceres::Problem problem;
  auto* cost = new RolloutCost(replay, free, o.threads, &res.rollouts);
  problem.AddResidualBlock(cost, nullptr, x.data());
  std::vector<int> constant;
  for (int k = 0; k < kNumDynamic; ++k) {
    if (!free[k]) constant.push_back(k);
  }
  if (static_cast<int>(constant.size()) == kNumDynamic) {
    problem.SetParameterBlockConstant(x.data());
  } else if (!constant.empty()) {
    problem.SetManifold(x.data(), new ceres::SubsetManifold(kNumDynamic, constant));
  }
  problem.SetParameterLowerBound(x.data(), 1, 0.0);  // friction loss >= 0
  // The log coordinates within a factor kLogBound of the model's values: far
  // outside DynamicRanges (a fit that gets there is not usable anyway), but
  // it keeps a run-away fit from exp() overflowing into the simulation.
  for (int k = 0; k < kNumDynamic; ++k) {
    if (!kLog[k] || !free[k] || !(nominal_array[k] > 0)) continue;
    problem.SetParameterLowerBound(x.data(), k, std::log(nominal_array[k] / kLogBound));
    problem.SetParameterUpperBound(x.data(), k, std::log(nominal_array[k] * kLogBound));
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = o.max_iterations;
  so.function_tolerance = 1e-8;
  so.parameter_tolerance = 1e-8;
  so.initial_trust_region_radius = 1e6;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  res.iterations = static_cast<int>(summary.iterations.size());
  res.termination = summary.termination_type;
  if (o.verbose) res.ceres_report = summary.FullReport();
  res.calibrated = FromX(x.data());
  const int n_free = static_cast<int>(res.identifiability.estimated.size());
  res.variance_factor = res.residuals > n_free
                            ? 2 * summary.final_cost / (res.residuals - n_free)
                            : 1.0;
  // Residuals and Jacobian (of the estimated columns) at the solution: the
  // rank of what was estimated, where it ended up.
  bool jacobian_ok = false;
  {
    std::vector<double> r(replay.num_residuals), J(replay.num_residuals * kNumDynamic);
    const double* params[1] = {x.data()};
    double* jac[1] = {J.data()};
    jacobian_ok = n_free > 0 && cost->Evaluate(params, r.data(), jac);
    if (!jacobian_ok) cost->Evaluate(params, r.data(), nullptr);
    res.rms_after = group_rms(r);
    res.correlation_time = CorrelationTime(replay, r);
    if (jacobian_ok) {
      const Eigen::MatrixXd Jm =
          Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
              J.data(), replay.num_residuals, kNumDynamic);
      std::vector<int> rest;
      for (int k = 0; k < kNumDynamic; ++k) {
        if (!free[k]) rest.push_back(k);
      }
      res.identifiability_solution = AnalyzeIdentifiability(Jm, res.identifiability.estimated,
                                                            rest, o.rank_tolerance);
    }
  }

  // Covariance on the whitened residuals, scaled by the variance factor;
  // sigmas of the physical parameters through the log map.
  Eigen::Matrix<double, kNumDynamic, kNumDynamic, Eigen::RowMajor> C;
  C.setConstant(std::numeric_limits<double>::quiet_NaN());
  bool covariance_ok = n_free == 0;
  if (n_free > 0) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> pairs = {{x.data(), x.data()}};
    covariance_ok = cov.Compute(pairs, &problem) &&
                    cov.GetCovarianceBlock(x.data(), x.data(), C.data());
  }
  const std::array<double, kNumDynamic> value = res.calibrated.ToArray();
  const std::array<double, kNumDynamic> nominal = res.nominal.ToArray();
  for (int k = 0; k < kNumDynamic; ++k) {
    DynamicsEstimate e;
    e.name = DynamicNames()[k];
    e.value = value[k];
    e.nominal = nominal[k];
    e.identifiable = free[k];
    e.user_frozen = user_frozen[k];
    // Residuals along a segment are serially correlated (the replay error of
    // one sample carries into the next): inflate by the integrated
    // autocorrelation time, as if only n / tau residuals were independent.
    const double var = C(k, k) * res.variance_factor * res.correlation_time;
    e.sigma = free[k] && var >= 0 ? std::sqrt(var) * (kLog[k] ? value[k] : 1.0)
                                  : std::numeric_limits<double>::quiet_NaN();
    res.parameters.push_back(e);
  }

  // Is the answer usable (calibration/fit_status.h)?
  std::vector<std::string> names(DynamicNames().begin(), DynamicNames().end());
  AssessConvergence(res.termination, res.iterations, &res.fit);
  if (n_free > 0 && !jacobian_ok) {
    FitReason reason;
    reason.kind = FitStatus::kRankDeficient;
    reason.message = "the Jacobian at the solution cannot be evaluated (a rollout fails)";
    res.fit.Add(reason);
  } else {
    AssessRank(res.identifiability_solution, names, &res.fit);
  }
  if (!covariance_ok) {
    // No estimate has a sigma.
    FitReason reason;
    reason.kind = FitStatus::kRankDeficient;
    for (int k : res.identifiability.estimated) reason.parameters.push_back(names[k]);
    reason.message =
        "the covariance of the estimates cannot be computed (ceres::Covariance: the information "
        "matrix is rank deficient)";
    res.fit.Add(reason);
  }
  const std::array<ParameterRange, kNumDynamic> ranges =
      DynamicRanges(model, replay.arm, res.nominal, res.calibrated.leg_gear);
  for (int k : res.identifiability.estimated) {
    AssessRange(names[k], value[k], ranges[k], &res.fit, res.parameters[k].sigma);
  }

  res.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  progress(fmt::format("dynamics: {} iterations, {} rollouts, {:.2f} s; leg rms {:.3g} -> {:.3g} "
                       "m, motor rms {:.3g} -> {:.3g} rad",
                       res.iterations, res.rollouts, res.seconds, res.rms_before[0],
                       res.rms_after[0], res.rms_before[2], res.rms_after[2]));
  return res;
}

nlohmann::json DynamicsReportJson(const DynamicsResult& r, const std::string& data_path) {
  using nlohmann::json;
  const auto num = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  json j;
  j["command"] = "rtwin calibrate dynamics";
  j["data"] = data_path;
  // Per field (docs/formats.md, "Units"); a parameter's value, sigma and
  // nominal share its unit.
  json units = {{"rms_*.legs", "m"},
                {"rms_*.gross_rotation", "rad"},
                {"rms_*.motors", "rad"},
                {"rms_*.wrist", "rad"},
                {"condition_number", "1"},
                {"variance_factor", "1"},
                {"correlation_time", "samples"},
                {"segments", "count"},
                {"residuals", "count"},
                {"solver.iterations", "count"},
                {"solver.rollouts", "count"},
                {"solver.seconds", "s"}};
  for (int k = 0; k < kNumDynamic; ++k) {
    units[fmt::format("parameters.{}.*", DynamicNames()[k])] = DynamicUnits()[k];
  }
  j["units"] = units;
  AddFitStatusJson(r.fit, &j);
  json params = json::object();
  for (const DynamicsEstimate& e : r.parameters) {
    params[e.name] = {{"value", e.value},
                      {"sigma", num(e.sigma)},
                      {"nominal", e.nominal},
                      {"identifiable", e.identifiable},
                      {"status", ParameterStatusName(r.fit, e.name, e.identifiable,
                                                     e.user_frozen)}};
  }
  j["parameters"] = params;
  const auto groups = [&](const std::array<double, 4>& v) {
    return json{{"legs", v[0]}, {"gross_rotation", v[1]}, {"motors", v[2]}, {"wrist", v[3]}};
  };
  j["rms_before"] = groups(r.rms_before);
  j["rms_after"] = groups(r.rms_after);
  std::vector<std::string> names(DynamicNames().begin(), DynamicNames().end());
  j["identifiability"] = IdentifiabilityToJson(r.identifiability, names);
  j["identifiability_at_solution"] = IdentifiabilityToJson(r.identifiability_solution, names);
  j["condition_number"] = num(r.identifiability.condition_number);
  j["variance_factor"] = r.variance_factor;
  j["correlation_time"] = r.correlation_time;
  j["segments"] = r.segments;
  j["residuals"] = r.residuals;
  j["solver"] = {{"iterations", r.iterations},
                 {"rollouts", r.rollouts},
                 {"seconds", r.seconds},
                 {"termination", ceres::TerminationTypeToString(r.termination)},
                 {"converged", r.termination == ceres::CONVERGENCE}};
  return j;
}

DynamicParameters PerturbDynamics(const DynamicParameters& nominal, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> mag(0.05, 0.20), sign(-1, 1), friction(1.0, 5.0);
  std::array<double, kNumDynamic> v = nominal.ToArray();
  for (int k = 0; k < kNumDynamic; ++k) {
    const double f = 1 + (sign(rng) < 0 ? -1 : 1) * mag(rng);
    // Leg friction: a few N when the model has none, else perturbed like
    // the rest (the self-locking lead screws carry tens of N).
    v[k] = k == 1 && v[k] == 0 ? friction(rng) : v[k] * f;
  }
  return DynamicParameters::FromArray(v);
}

Recording SynthesizeDynamicsRecording(const mjModel* model, const std::string& prefix,
                                      const DynamicParameters& truth, std::uint64_t seed,
                                      double duration) {
  std::unique_ptr<mjModel, ModelDeleter> m(mj_copyModel(nullptr, model));
  const twin::ArmBinding arm = twin::BindArm(m.get(), prefix);
  ApplyDynamics(m.get(), arm, truth);
  const SlaveGeometry g = twin::GeometryFromModel(m.get(), arm);
  twin::DataPtr d = twin::MakeData(m.get());
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  // Excitation: each joint moves as a (1 - cos) at its own frequency from the
  // start configuration (at rest).
  struct Wave {
    double amplitude, omega;
  };
  std::array<Wave, 7> w;
  const double amp[7] = {0.012, 0.012, 0.012, 0.8, 0.5, 0.8, 0.004};
  for (int k = 0; k < 7; ++k) w[k] = {amp[k] * (0.6 + 0.4 * u(rng)), 2 * kPi * (0.6 + 1.6 * u(rng))};
  twin::ActuatedJoints start;
  for (int i = 0; i < 3; ++i) start.l[i] = (g.p_BoA_B[i] - g.p_BoU_B[i]).norm();
  start.m5 = 0.3;
  start.grip = 0.002;
  const auto target = [&](double t) {
    twin::ServoTarget s;
    const auto at = [&](int k) { return w[k].amplitude * (1 - std::cos(w[k].omega * t)); };
    const auto rate = [&](int k) { return w[k].amplitude * w[k].omega * std::sin(w[k].omega * t); };
    s.position = start;
    for (int i = 0; i < 3; ++i) {
      s.position.l[i] += at(i);
      s.velocity.l[i] = rate(i);
    }
    s.position.t6 += at(3);
    s.velocity.t6 = rate(3);
    s.position.m5 += at(4);
    s.velocity.m5 = rate(4);
    s.position.m6 += at(5);
    s.velocity.m6 = rate(5);
    s.position.grip += at(6);
    s.velocity.grip = rate(6);
    return s;
  };
  mju_copy(d->qpos, m->qpos0, m->nq);
  twin::FunctionController controller(
      [&](double t, std::span<twin::ServoTarget> targets) { targets[0] = target(t); });
  twin::SteppingLoop loop(m.get(), d.get(), {arm}, &controller);
  if (!loop.StartAtRest({g}, {start}).ok()) {
    throw std::logic_error("dynamics synthesis: start configuration unreachable");
  }
  Recording rec;
  rec.source = "synthetic-dynamics";
  rec.has_orientation = false;
  const double dt = m->opt.timestep;
  const int steps = static_cast<int>(std::lround(duration / dt));
  const double leg_step = 0.002 / 2048, motor_step = 2 * kPi / 40960, joint_step = 2 * kPi / 40960;
  for (int k = 0; k <= steps; ++k) {
    const double t = k * dt;
    loop.Control();  // the servo's commands for this step, recorded below
    RecordingSample s;
    s.t = t;
    for (int i = 0; i < 3; ++i) s.leg[i] = Quantize(d->qpos[arm.q_leg[i]], leg_step);
    s.gross_rotation = Quantize(d->qpos[arm.q_t6], joint_step);
    for (int i = 0; i < 3; ++i) s.motor[i] = Quantize(d->qpos[arm.q_motor[i]], motor_step);
    s.wrist = std::array<double, 2>{Quantize(d->qpos[arm.q_yaw], joint_step),
                                    Quantize(d->qpos[arm.q_roll], joint_step)};
    std::array<double, 7> cmd;
    for (int i = 0; i < 3; ++i) cmd[i] = d->ctrl[arm.act_leg[i]];
    cmd[3] = d->ctrl[arm.act_t6];
    for (int i = 0; i < 3; ++i) cmd[4 + i] = d->ctrl[arm.act_motor[i]];
    s.command = cmd;
    rec.samples.push_back(s);
    loop.Advance();
  }
  std::vector<int> lines;
  RecordingCsv(rec, &lines);
  for (std::size_t k = 0; k < rec.samples.size(); ++k) rec.samples[k].line = lines[k];
  return rec;
}

}  // namespace rtw::calibration
