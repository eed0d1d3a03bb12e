#include "rtwin/experiments/teleop_multirate.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/haptics/paradigms.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/teleop/model.h"

namespace rtw::experiments {

using json = nlohmann::json;

FlexPadEnvironment::FlexPadEnvironment(const FlexPadOptions& pad, double haptic_rate_hz)
    : radius_(pad.probe_radius_m) {
  if (!(std::isfinite(haptic_rate_hz) && haptic_rate_hz > 0)) throw std::invalid_argument("haptic_rate_hz: must be > 0");
  full_.emplace(pad, 1.0 / haptic_rate_hz);
}

FlexPadEnvironment::FlexPadEnvironment(const FlexPadOptions& pad, double haptic_rate_hz, double model_rate_hz,
                                       haptics::MultirateParadigm paradigm, const FlexReducedOptions& reduced)
    : radius_(pad.probe_radius_m) {
  multirate_.emplace(pad, haptic_rate_hz, model_rate_hz, paradigm, reduced);
}

Eigen::Vector3d FlexPadEnvironment::Step(double /*t*/, const Eigen::Vector3d& p_ToTip_T) {
  const Eigen::Vector3d centre = p_ToTip_T + radius_ * Eigen::Vector3d::UnitZ();
  if (full_) {
    ++steps_;
    return full_->Step(centre);
  }
  return multirate_->Step(centre);
}

int FlexPadEnvironment::pad_steps() const { return full_ ? steps_ : multirate_->updates(); }

namespace {

// The longest lag searched (s): below half the operator's 2 Hz palpation
// period, where the correlation of a periodic signal would lock onto the
// next cycle, and above the hold's lag at the slowest model rate.
constexpr double kMaxLagS = 0.2;

// SNR (dB) and lag (ms) of y against ref, the definitions of haptics
// paradigms (over the samples both have), the lag searched over 0-200 ms.
std::pair<double, double> SnrLag(const std::vector<double>& ref, const std::vector<double>& y, double dt) {
  const int n = static_cast<int>(std::min(ref.size(), y.size()));
  const std::vector<double> r(ref.begin(), ref.begin() + n), v(y.begin(), y.begin() + n);
  const int max_lag = std::min(n / 4, static_cast<int>(std::llround(kMaxLagS / dt)));
  return {haptics::SnrDb(r, v), 1e3 * dt * haptics::LagSamples(r, v, max_lag)};
}

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// The window's part of f over a run's samples.
template <typename F>
std::vector<double> Window(const VirtualTissueTrialResult& r, double t0, double t1, F f) {
  std::vector<double> out;
  for (const auto& s : r.samples) {
    if (s.t >= t0 - 1e-9 && s.t < t1 - 1e-9) out.push_back(f(s));
  }
  return out;
}

}  // namespace

std::pair<double, double> OpenLoopAgreement(const VirtualTissueTrialResult& reference, double t0, double t1,
                                            double dt, ForceEnvironment* model) {
  std::vector<double> env;
  for (const auto& s : reference.samples) {
    const double fz = model->Step(s.t, s.tip - reference.p_WoSurface_W).z();
    if (s.t >= t0 - 1e-9 && s.t < t1 - 1e-9) env.push_back(fz);
  }
  return SnrLag(Window(reference, t0, t1, [](const TrialSample& s) { return s.env_force.z(); }), env, dt);
}

TeleopAgreement CompareWithReference(const VirtualTissueTrialResult& reference,
                                     const VirtualTissueTrialResult& run, double t0, double t1, double dt,
                                     ForceEnvironment* open_loop) {
  auto push = [](const TrialSample& s) { return -s.hand_force.z(); };
  auto drag = [](const TrialSample& s) { return -s.hand_force.x(); };
  auto env_z = [](const TrialSample& s) { return s.env_force.z(); };
  TeleopAgreement a;
  const auto ref_push = Window(reference, t0, t1, push), ref_env = Window(reference, t0, t1, env_z);
  const auto run_push = Window(run, t0, t1, push);
  std::tie(a.felt_snr_db, a.felt_lag_ms) = SnrLag(ref_push, run_push, dt);
  std::tie(a.felt_tangential_snr_db, a.felt_tangential_lag_ms) =
      SnrLag(Window(reference, t0, t1, drag), Window(run, t0, t1, drag), dt);
  std::tie(a.env_snr_db, a.env_lag_ms) = SnrLag(ref_env, Window(run, t0, t1, env_z), dt);
  if (open_loop != nullptr) {
    std::tie(a.open_loop_env_snr_db, a.open_loop_env_lag_ms) = OpenLoopAgreement(reference, t0, t1, dt, open_loop);
  }
  a.samples = static_cast<int>(std::min(ref_push.size(), run_push.size()));
  double tip_sq = 0;
  int tip_n = 0;
  for (std::size_t i = 0; i < std::min(run.samples.size(), reference.samples.size()); ++i) {
    const double t = reference.samples[i].t;
    if (t < t0 - 1e-9 || t >= t1 - 1e-9) continue;
    tip_sq += (run.samples[i].tip - reference.samples[i].tip).squaredNorm();
    ++tip_n;
  }
  a.tip_rms_mm = tip_n ? 1e3 * std::sqrt(tip_sq / tip_n) : NAN;
  return a;
}

void CheckTeleopMultirateOptions(const TeleopMultirateOptions& o) {
  if (o.paradigms.empty()) throw OptionError("paradigm", "no paradigm given");
  CheckFlexReducedJobOptions(o.reduced);
  if (!std::isfinite(o.model_rate_hz) || o.model_rate_hz < 1.0 || o.model_rate_hz > 1000.0) {
    throw OptionError("model_rate",
                      fmt::format("must be in [1, 1000] Hz, the haptic rate at most (got {})", o.model_rate_hz));
  }
  CheckPalpationCommon(o.common);
  CheckFlexPadJobOptions(o.pad);
  try {
    ValidateFlexPadOptions(o.pad);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("pad: {}", e.what()));
  }
  if (!std::isfinite(o.stroke_half_length_m) || o.stroke_half_length_m < 0.0 ||
      o.stroke_half_length_m + o.pad.probe_radius_m >= 0.5 * o.pad.side_m) {
    throw OptionError("stroke",
                      fmt::format("must be >= 0 m and keep the probe inside the pad (stroke + probe radius {} m < "
                                  "side / 2 = {} m; got {})",
                                  o.pad.probe_radius_m, 0.5 * o.pad.side_m, o.stroke_half_length_m));
  }
  if (!std::isfinite(o.surface_below_home_m) || o.surface_below_home_m < 0.0 || o.surface_below_home_m > 0.05) {
    throw OptionError("surface_below_home_m", "must be in [0, 0.05] m");
  }
  if (o.arm_xml.empty()) throw OptionError("arm_xml", "no probe arm model given");
}

VirtualTissueTrialOptions MakeTeleopTrialOptions(const TeleopMultirateOptions& o) {
  CheckTeleopMultirateOptions(o);
  const teleop::ControllerKind kind = o.controller;
  const teleop::Gains gains = o.gains ? *o.gains : DesignedPalpationGains(kind);
  // The operator, master side and timeline of `teleop run` (its option
  // checks and scaling), on the pad.
  VirtualTissueTrialOptions v;
  static_cast<teleop::TeleoperatorOptions&>(v) =
      MakePalpationTrialOptions(o.common, kind, gains, o.common.seed);
  v.seed = o.common.seed;
  v.stroke_half_length = o.stroke_half_length_m;
  v.surface_below_home = o.surface_below_home_m;
  return v;
}

TeleopMultirateRun RunTeleopMultirate(const TeleopMultirateOptions& o, const TeleopProgress& progress) {
  const VirtualTissueTrialOptions v = MakeTeleopTrialOptions(o);
  const teleop::ControllerKind kind = v.controller;
  const teleop::Gains& gains = v.gains;
  const ProbeArmScene scene = LoadProbeArmScene(o.arm_xml);
  const double dt = scene.model->opt.timestep;
  const double haptic_rate = 1.0 / dt;
  CheckFlexPadWork(o.pad, o.common.duration, haptic_rate);  // before any step

  TeleopMultirateRun run;
  run.paradigms = o.paradigms;
  run.names.push_back("reference");
  for (haptics::MultirateParadigm p : o.paradigms) run.names.push_back(haptics::ToString(p));
  const int steps = static_cast<int>(std::round(v.op.duration / dt));
  // Progress: the environment is stepped once per period.
  struct Progressing : ForceEnvironment {
    ForceEnvironment* inner;
    std::function<void(int)> report;
    int n = 0;
    Eigen::Vector3d Step(double t, const Eigen::Vector3d& p) override {
      if (report && ++n % 100 == 0) report(n);
      return inner->Step(t, p);
    }
  };
  auto run_on = [&](const std::string& name, ForceEnvironment* env) {
    Progressing pe;
    pe.inner = env;
    if (progress) pe.report = [&](int n) { progress(name, n, steps); };
    VirtualTissueTrialResult r = RunVirtualTissueTrial(scene, teleop::PhantomModel(), &pe, v);
    if (progress) progress(name, steps, steps);
    return r;
  };
  run.runs.reserve(run.names.size());  // `reference` below stays valid
  std::vector<int> pad_steps;
  {
    FlexPadEnvironment ref(o.pad, haptic_rate);
    run.runs.push_back(run_on("reference", &ref));
    pad_steps.push_back(ref.pad_steps());
  }
  const VirtualTissueTrialResult& reference = run.runs.front();
  // The comparison window: approach and scan (the operator presses and
  // strokes); the free-space moves before it are the same in every run.
  const double t0 = v.op.t_free, t1 = v.op.t_lift;
  auto push = [](const TrialSample& s) { return -s.hand_force.z(); };
  auto env_z = [](const TrialSample& s) { return s.env_force.z(); };
  json table = json::object();
  for (haptics::MultirateParadigm p : o.paradigms) {
    const std::string name = haptics::ToString(p);
    FlexPadEnvironment env(o.pad, haptic_rate, o.model_rate_hz, p, o.reduced);
    run.runs.push_back(run_on(name, &env));
    pad_steps.push_back(env.pad_steps());
    const VirtualTissueTrialResult& r = run.runs.back();
    FlexPadEnvironment open(o.pad, haptic_rate, o.model_rate_hz, p, o.reduced);
    const TeleopAgreement a = CompareWithReference(reference, r, t0, t1, dt, &open);
    run.agreements.push_back(a);
    const double tip_rms_mm = a.tip_rms_mm;
    table[name] = {{"felt_snr_db", Num(a.felt_snr_db)},
                   {"felt_lag_ms", Num(a.felt_lag_ms)},
                   {"felt_tangential_snr_db", Num(a.felt_tangential_snr_db)},
                   {"felt_tangential_lag_ms", Num(a.felt_tangential_lag_ms)},
                   {"env_snr_db", Num(a.env_snr_db)},
                   {"env_lag_ms", Num(a.env_lag_ms)},
                   {"open_loop_env_snr_db", Num(a.open_loop_env_snr_db)},
                   {"open_loop_env_lag_ms", Num(a.open_loop_env_lag_ms)},
                   {"window_samples", a.samples},
                   {"tip_rms_from_reference_mm", Num(tip_rms_mm)},
                   {"stable", r.stable()},
                   {"complete", r.stable()},
                   {"stop_reason", StopReasonText(r.run)},
                   {"unreachable_periods", r.unreachable_periods},
                   {"pad_steps", pad_steps.back()},
                   {"cpu_s", r.cpu_seconds},
                   {"environment_cpu_s", r.environment_cpu_seconds},
                   {"cpu_over_reference", r.cpu_seconds / std::max(1e-9, reference.cpu_seconds)},
                   {"environment_cpu_over_reference",
                    r.environment_cpu_seconds / std::max(1e-9, reference.environment_cpu_seconds)}};
  }
  auto mean_in_scan = [&](const VirtualTissueTrialResult& r, auto f) {
    double s = 0;
    int n = 0;
    for (const auto& x : r.samples) {
      if (x.phase == teleop::OperatorPhase::kScan) {
        s += f(x);
        ++n;
      }
    }
    return n ? s / n : NAN;
  };
  int contact = 0;
  for (const auto& s : reference.samples) contact += s.contact;
  const FlexPad probe(o.pad, dt);
  run.report = {
      {"command", "haptics multirate --teleop"},
      {"tissue", "flex"},
      {"controller", teleop::ControllerName(kind)},
      {"gains", PalpationGainsJson(kind, gains)},
      {"gains_source", o.gains ? "given" : "rtwin teleop design (optimum), as teleop run"},
      {"seed", o.common.seed},
      {"channel", {{"delay_ms", o.common.delay_ms}, {"jitter_ms", o.common.jitter_ms}, {"loss", o.common.loss}}},
      {"operator", {{"target_force_N", o.common.target_force}, {"k_hop_N_per_mm", o.common.k_hop},
                    {"duration_s", v.op.duration}, {"t_free_s", v.op.t_free}, {"t_scan_s", v.op.t_scan},
                    {"t_lift_s", v.op.t_lift}, {"stroke_half_length_m", o.stroke_half_length_m}}},
      {"slave", fmt::format("the RTW twin arm with the probe tool ({}) on twin::SteppingLoop at {} Hz, commanded "
                            "through twin::CartesianSlave; F_e of the pad model applied at the probe tip",
                            scene.path, haptic_rate)},
      {"pad", {{"cells", o.pad.cells}, {"vertices_per_cell", o.pad.vertices_per_cell}, {"vertices", probe.vertices()},
               {"dofs", probe.dofs()}, {"side_m", o.pad.side_m}, {"thickness_m", o.pad.thickness_m},
               {"young_pa", o.pad.young_pa}, {"poisson", o.pad.poisson}, {"probe_radius_m", o.pad.probe_radius_m},
               {"surface_centre_W_m", {reference.p_WoSurface_W.x(), reference.p_WoSurface_W.y(),
                                       reference.p_WoSurface_W.z()}},
               {"units", {{"cells", "count"}, {"vertices_per_cell", "count"}, {"vertices", "count"},
                          {"dofs", "count"}, {"poisson", "1"}}}}},
      {"haptic_rate_hz", haptic_rate},
      {"model_rate_hz", o.model_rate_hz},
      {"reference",
       {{"what", fmt::format("the same closed loop (operator, seed, controller) on the pad stepped by MuJoCo at {} Hz",
                             haptic_rate)},
        {"stable", reference.stable()},
        {"complete", reference.stable()},
        {"stop_reason", StopReasonText(reference.run)},
        {"unreachable_periods", reference.unreachable_periods},
        {"contact_periods", contact},
        {"mean_push_in_scan_N", Num(mean_in_scan(reference, push))},
        {"mean_env_force_in_scan_N", Num(mean_in_scan(reference, env_z))},
        {"pad_steps", pad_steps.front()},
        {"cpu_s", reference.cpu_seconds},
        {"environment_cpu_s", reference.environment_cpu_seconds},
        {"wall_s", reference.wall_seconds}}},
      {"window_s", {t0, t1}},
      {"definitions",
       {{"felt", "the force on the operator's hand, -F_h (N): felt (normal) = the push -F_h,z, tangential = -F_h,x"},
        {"env", "F_e,z: the pad model's normal force on the probe (N)"},
        {"open_loop_env", "F_e,z of the same multirate model stepped along the reference run's tip path"},
        {"snr_db", "10 log10(sum ref^2 / sum (y - ref)^2) over the window (approach and scan), lag not removed"},
        {"lag_ms", "delay of y behind ref maximising their Pearson correlation (0-200 ms, parabolic refinement)"},
        {"tip_rms_from_reference_mm", "rms distance of the probe tip from the reference run's over the window"},
        {"window", "samples from the approach to the lift (t_free <= t < t_lift), the common part of both runs"},
        {"cpu", "this thread's CPU time of the whole run (arm, master side, pad model); environment_cpu_s: "
                "inside the pad model only"}}},
      {"paradigms", table},
      {"units", {{"gains.kf", "1"}, {"gains.alpha", "1"}, {"channel.loss", "1"},
                 {"paradigms.*cpu_over_reference", "1"}}}};
  return run;
}

void TeleopMultirateRun::WriteReport(const std::string& path) const {
  std::ofstream f(path);
  f << report.dump(1) << "\n";
  if (!f.good()) throw std::runtime_error("cannot write " + path);
}

void TeleopMultirateRun::WriteTrialCsv(const std::string& path) const {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  f << "# rtwin haptics multirate --teleop: controller " << report["controller"].get<std::string>()
    << ", model rate " << report["model_rate_hz"].get<double>() << " Hz; run = reference (pad at the haptic rate) or "
                                                                   "the paradigm\n"
    << "# units: t s; positions m (world frame W, z up; the pad's surface centre is report.json "
       "pad.surface_centre_W_m): master = master position mapped to the slave, command = probe-tip command, "
       "tip = measured probe tip; forces N (world axes): hand = F_h on the master (the hand's push is -hand_z), "
       "env = F_e of the pad model on the probe, sensed = the sensor model's reading; contact 0/1 (F_e != 0)\n";
  f << "run,t,phase,master_x,master_y,master_z,command_x,command_y,command_z,tip_x,tip_y,tip_z,hand_fx,hand_fy,"
       "hand_fz,env_fx,env_fy,env_fz,sensed_fx,sensed_fy,sensed_fz,contact\n";
  for (std::size_t k = 0; k < runs.size(); ++k) {
    for (const auto& s : runs[k].samples) {
      f << fmt::format("{},{:.4f},{},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.6g},{:.6g},"
                       "{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{}\n",
                       names[k], s.t, teleop::PhaseName(s.phase), s.master.x(), s.master.y(), s.master.z(),
                       s.command.x(), s.command.y(), s.command.z(), s.tip.x(), s.tip.y(), s.tip.z(),
                       s.hand_force.x(), s.hand_force.y(), s.hand_force.z(), s.env_force.x(), s.env_force.y(),
                       s.env_force.z(), s.sensed_force.x(), s.sensed_force.y(), s.sensed_force.z(),
                       s.contact ? 1 : 0);
    }
  }
  if (!f.good()) throw std::runtime_error("cannot write " + path);
}

}  // namespace rtw::experiments
