#include "rtwin/experiments/palpation_trial.h"

#include <chrono>
#include <cmath>
#include <numbers>

#include "rtwin/src/base/cpu_clock.h"
#include "rtwin/twin/model.h"

namespace rtw::experiments {
namespace {

std::uint64_t Mix(std::uint64_t seed, std::uint64_t salt) { return teleop::MixSeed(seed, salt); }

}  // namespace

nlohmann::json MetricsJson(const TrialMetrics& m) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json j;
  // "complete" is the same as "stable" (kept for the report format).
  j["stable"] = m.stable();
  j["complete"] = m.stable();
  if (!m.stable()) j["stop_reason"] = StopReasonText(m.run);
  j["simulated_s"] = m.simulated;
  constexpr double kMm = teleop::kMm;
  j["free_space_tracking_mm"] = {{"rms", num(kMm * m.free_rms_m)}, {"max", num(kMm * m.free_max_m)}};
  j["force_tracking"] = {{"rms_error_N", num(m.force_rms_error)},
                         {"felt_over_environment", num(m.force_ratio)},
                         {"mean_push_N", num(m.mean_push)}};
  auto n_per_mm = [&](const double (&k)[2]) {
    return nlohmann::json{{"minus", num(k[0] / kMm)}, {"plus", num(k[1] / kMm)}};
  };
  j["stiffness_N_per_mm"] = {
      {"felt", n_per_mm(m.felt_stiffness)},
      {"true", n_per_mm(m.true_stiffness)},
      {"felt_per_cycle", n_per_mm(m.felt_cycle_stiffness)},
      {"true_per_cycle", n_per_mm(m.true_cycle_stiffness)},
      {"samples", {{"minus", m.samples_per_half[0]}, {"plus", m.samples_per_half[1]}}}};
  j["oscillation_energy_mm2_per_s"] = num(kMm * kMm * m.oscillation_energy);
  j["rod_side"] = m.rod_side;
  j["answer"] = m.answer;
  j["correct"] = m.correct;
  nlohmann::json obs = nlohmann::json::object();
  for (ObserverKind k : kObservers) {
    const ObserverVerdict& v = m.observers[static_cast<int>(k)];
    obs[ObserverName(k)] = {{"answer", v.answer}, {"correct", v.correct},
                            {"expected_percent_correct", num(100.0 * v.expected_correct)}};
  }
  j["observers"] = obs;
  j["felt_depth_mm"] = {{"minus", num(kMm * m.felt_depth[0])}, {"plus", num(kMm * m.felt_depth[1])}};
  j["ideal_distance_N"] = num(m.ideal_distance);
  j["unreachable_periods"] = m.unreachable_periods;
  return j;
}

nlohmann::json MetricsUnitsJson() {
  return {{"rod_side", "side: -1 or +1"},
          {"answer", "side: -1, +1, 0 not answered"},
          {"observers.*.answer", "side: -1, +1, 0 not answered"},
          {"observers.*.expected_percent_correct", "percent"},
          {"force_tracking.felt_over_environment", "1"},
          {"unreachable_periods", "count"}};
}

PalpationTrialController::PalpationTrialController(const twin::PalpationScene& scene, const teleop::Model& model,
                                                   const TrialOptions& opt, const mjData* start_data,
                                                   bool record)
    : scene_(scene),
      opt_(opt),
      gel_(scene.gel),
      slave_(scene),
      record_(record) {
  const Eigen::Vector3d tip0 = twin::ProbeTipPosition(scene.probe, start_data);
  // The master's neutral (the origin of its springs K, eq. 4.47) maps to the
  // centre of the gel's surface, so the device springs are relaxed where the
  // scan presses and load the two halves alike.
  teleop_ = std::make_unique<teleop::Teleoperator>(
      model, opt, opt.seed, gel_.p_WoGel_W, tip0,
      teleop::MakeScanPlan(tip0, gel_.p_WoGel_W, gel_.long_axis_W, opt.scan_half_length, ScanDirection(opt)));
  if (record_) samples_.reserve(static_cast<std::size_t>(opt.op.duration * 1000.0) + 2);
  scan_.reserve(static_cast<std::size_t>((opt.op.t_lift - opt.op.t_scan) * 1000.0) + 2);
}

PalpationTrialController::PalpationTrialController(const twin::PalpationScene& scene, const TrialOptions& opt,
                                                   std::unique_ptr<teleop::MasterSide> master, bool record)
    : scene_(scene), opt_(opt), gel_(scene.gel), slave_(scene), teleop_(std::move(master)), record_(record) {
  if (record_) samples_.reserve(static_cast<std::size_t>(opt.op.duration * 1000.0) + 2);
  scan_.reserve(static_cast<std::size_t>((opt.op.t_lift - opt.op.t_scan) * 1000.0) + 2);
}

int PalpationTrialController::ScanDirection(const TrialOptions& opt) {
  if (opt.scan_direction != 0) return opt.scan_direction;
  return (Mix(opt.seed, 3) & 1) ? +1 : -1;
}

void PalpationTrialController::Update(const mjModel* model, const mjData* data, double t,
                                      std::span<twin::ServoTarget> targets) {
  const Eigen::Vector3d tip = twin::ProbeTipPosition(scene_.probe, data);
  const Eigen::Vector3d fe = twin::ProbeForce(model, scene_.probe, data);
  const teleop::TeleoperatorPeriod& p = teleop_->Step(t, tip, fe);
  const teleop::OperatorPhase phase = p.phase;
  const Eigen::Vector3d& fs = p.sensed_force;
  const Eigen::Vector3d& master_W = p.master_W;
  const Eigen::Vector3d& command_W = p.command_W;
  const Eigen::Vector3d& hand = p.hand_force;
  if (slave_.Command(model, data, command_W, targets) != Status::kOk) ++unreachable_;

  const double dt = have_tip_ ? t - last_t_ : 0.0;
  // Contact from the force through a 30 Hz low-pass: the flex contact can
  // drop out for single steps while the probe is in the gel.
  const double a_c = dt > 0.0 ? std::exp(-2.0 * std::numbers::pi * 30.0 * dt) : 0.0;
  force_lp_ = a_c * force_lp_ + (1.0 - a_c) * fe.norm();
  const bool contact = force_lp_ > 0.05;
  // Free-space tracking: the probe against the master's command.
  if (phase == teleop::OperatorPhase::kFree && !contact) {
    const double e = (tip - master_W).norm();
    free_sq_ += e * e;
    free_max_ = std::max(free_max_, e);
    ++free_n_;
  }
  if (phase == teleop::OperatorPhase::kScan && contact) {
    const double push = -hand.z();
    force_sq_ += (push - fe.z()) * (push - fe.z());
    push_sum_ += push;
    env_sum_ += fe.z();
    ++force_n_;
  }
  if (phase == teleop::OperatorPhase::kScan) {
    scan_.push_back({(tip - gel_.p_WoGel_W).dot(gel_.long_axis_W), -teleop_->master_position().z(),
                     -hand.z(), -(tip - gel_.p_WoGel_W).dot(gel_.normal_W), fe.z(), contact});
  }
  // Oscillation: the tip velocity above ~15 Hz (velocity minus its low-pass).
  if (have_tip_ && dt > 0.0) {
    const Eigen::Vector3d v = (tip - last_tip_) / dt;
    const double a = std::exp(-2.0 * std::numbers::pi * 15.0 * dt);
    v_lp_ = a * v_lp_ + (1.0 - a) * v;
    osc_ += (v - v_lp_).squaredNorm() * dt;
  }
  last_tip_ = tip;
  last_t_ = t;
  have_tip_ = true;

  if (failure_.empty()) failure_ = teleop::TeleoperatorFailure(*teleop_, t, tip, fe, opt_.max_tracking_error, opt_.max_force);
  last_sample_ = {t, phase, master_W, command_W, tip, hand, fe, fs, contact};
  if (record_) samples_.push_back(last_sample_);
}

TrialMetrics PalpationTrialController::Metrics() const {
  TrialMetrics m;
  m.free_rms_m = free_n_ ? std::sqrt(free_sq_ / free_n_) : NAN;
  m.free_max_m = free_n_ ? free_max_ : NAN;
  m.force_rms_error = force_n_ ? std::sqrt(force_sq_ / force_n_) : NAN;
  m.force_ratio = force_n_ && env_sum_ != 0.0 ? push_sum_ / env_sum_ : NAN;
  m.mean_push = force_n_ ? push_sum_ / force_n_ : NAN;
  // Residuals about a centred moving average over one palpation period.
  const int n = static_cast<int>(scan_.size());
  const int half_window = std::max(1, static_cast<int>(0.5 / (opt_.op.palpation_hz * 1e-3)));
  std::vector<double> c[4];
  for (auto& v : c) v.assign(n + 1, 0.0);
  for (int i = 0; i < n; ++i) {
    c[0][i + 1] = c[0][i] + scan_[i].felt_depth;
    c[1][i + 1] = c[1][i] + scan_[i].push;
    c[2][i + 1] = c[2][i] + scan_[i].tip_depth;
    c[3][i + 1] = c[3][i] + scan_[i].env;
  }
  // Local stiffness over each palpation cycle (a window of one period of
  // in-contact samples on one half); a half's stiffness is the mean over its
  // cycles.
  std::vector<double> fx, ff, tx, tf;
  int window_half = -1;
  const std::size_t window = static_cast<std::size_t>(2 * half_window);
  double sum_f[2] = {0, 0}, sum_t[2] = {0, 0};
  int cycles[2] = {0, 0};
  auto flush = [&] {
    if (window_half >= 0 && fx.size() >= window * 3 / 4) {
      sum_f[window_half] += teleop::Slope(fx, ff);
      sum_t[window_half] += teleop::Slope(tx, tf);
      ++cycles[window_half];
    }
    fx.clear();
    ff.clear();
    tx.clear();
    tf.clear();
  };
  for (int i = half_window; i + half_window < n; ++i) {
    const ScanSample& s = scan_[i];
    const int h = s.u > 0 ? 1 : 0;
    const bool use = s.contact && std::abs(s.u) >= opt_.analysis_min && std::abs(s.u) <= opt_.analysis_max;
    if (!use || h != window_half || fx.size() >= window) {
      flush();
      window_half = use ? h : -1;
      if (window_half < 0) continue;
    }
    const double w = 2.0 * half_window + 1.0;
    auto mean = [&](int k) { return (c[k][i + half_window + 1] - c[k][i - half_window]) / w; };
    fx.push_back(s.felt_depth - mean(0));
    ff.push_back(s.push - mean(1));
    tx.push_back(s.tip_depth - mean(2));
    tf.push_back(s.env - mean(3));
    ++m.samples_per_half[h];
  }
  flush();
  for (int h = 0; h < 2; ++h) {
    m.felt_cycle_stiffness[h] = cycles[h] ? sum_f[h] / cycles[h] : NAN;
    m.true_cycle_stiffness[h] = cycles[h] ? sum_t[h] / cycles[h] : NAN;
  }
  // Secant stiffness per half: mean force over mean depth below the surface
  // (the master's depth below its neutral, which maps to the surface).
  double push[2] = {0, 0}, mdepth[2] = {0, 0}, env[2] = {0, 0}, tdepth[2] = {0, 0};
  for (const ScanSample& s : scan_) {
    if (!s.contact || std::abs(s.u) < opt_.analysis_min || std::abs(s.u) > opt_.analysis_max) continue;
    const int h = s.u > 0 ? 1 : 0;
    push[h] += s.push;
    mdepth[h] += s.felt_depth;
    env[h] += s.env;
    tdepth[h] += s.tip_depth;
  }
  // The observers' cues: the binned secant profile, the mean depth per
  // half, and the ideal observer's trace (every 10th in-window sample).
  const int bins = std::max(1, static_cast<int>(std::ceil((opt_.analysis_max - opt_.analysis_min) / opt_.peak_bin - 1e-9)));
  std::vector<double> bin_push[2], bin_depth[2];
  std::vector<int> bin_n[2];
  for (int h = 0; h < 2; ++h) {
    bin_push[h].assign(bins, 0.0);
    bin_depth[h].assign(bins, 0.0);
    bin_n[h].assign(bins, 0);
  }
  int count[2] = {0, 0}, kept = 0;
  for (int i = 0; i < n; ++i) {
    const ScanSample& s = scan_[i];
    if (!s.contact || std::abs(s.u) < opt_.analysis_min || std::abs(s.u) > opt_.analysis_max) continue;
    const int h = s.u > 0 ? 1 : 0;
    ++count[h];
    const int b = std::min(bins - 1, static_cast<int>((std::abs(s.u) - opt_.analysis_min) / opt_.peak_bin));
    bin_push[h][b] += s.push;
    bin_depth[h][b] += s.felt_depth;
    ++bin_n[h][b];
    if (i < half_window || i + half_window >= n || (kept++ % 10) != 0) continue;
    const double mean = (c[0][i + half_window + 1] - c[0][i - half_window]) / (2.0 * half_window + 1.0);
    m.ideal_trace.half.push_back(h == 1 ? +1 : -1);
    m.ideal_trace.y.push_back(s.push);
    m.ideal_trace.xbar.push_back(mean);
    m.ideal_trace.xtilde.push_back(s.felt_depth - mean);
  }
  // A bin holds at least a tenth of a second of contact.
  for (int h = 0; h < 2; ++h) {
    for (int b = 0; b < bins; ++b) {
      if (bin_n[h][b] >= 100 && bin_depth[h][b] > 0.0) m.bin_stiffness[h].push_back(bin_push[h][b] / bin_depth[h][b]);
    }
  }
  for (int h = 0; h < 2; ++h) {
    m.felt_depth[h] = count[h] ? mdepth[h] / count[h] : NAN;
    m.felt_stiffness[h] = mdepth[h] > 0.0 ? push[h] / mdepth[h] : NAN;
    m.true_stiffness[h] = tdepth[h] > 0.0 ? env[h] / tdepth[h] : NAN;
  }
  m.oscillation_energy = osc_;
  m.rod_side = gel_.rod_side;
  m.unreachable_periods = unreachable_;
  return m;
}

std::string StopReasonText(const twin::RunStatus& run) {
  switch (run.reason) {
    case twin::StopReason::kReachedEnd: return {};
    case twin::StopReason::kControllerStop: return run.message;
    case twin::StopReason::kFault: return "MuJoCo: " + run.message;
  }
  return run.message;
}

void AnswerObservers(const TrialOptions& opt, TrialMetrics* m) {
  const int rod = m->rod_side;
  const double s_k = WeberSigma(opt.observer.weber), s_x = WeberSigma(opt.position_weber);
  auto set = [&](ObserverKind k, int answer, double expected) {
    ObserverVerdict& v = m->observers[static_cast<int>(k)];
    v.answer = answer;
    v.correct = answer != 0 && answer == rod;
    v.expected_correct = expected;
  };
  const double k0 = m->felt_stiffness[0], k1 = m->felt_stiffness[1];
  if (std::isfinite(k0) && std::isfinite(k1)) {
    // Salt 5 as teleop::ObserverAnswer: the half-mean answers of earlier reports.
    set(ObserverKind::kHalfMean, AnswerPair(k0, k1, s_k, true, Mix(opt.seed, 5)),
        ExpectedCorrectPair(k0, k1, s_k, true, rod));
  }
  set(ObserverKind::kLocalPeak, AnswerPeak(m->bin_stiffness[0], m->bin_stiffness[1], s_k, Mix(opt.seed, 6)),
      ExpectedCorrectPeak(m->bin_stiffness[0], m->bin_stiffness[1], s_k, rod));
  const double d0 = m->felt_depth[0], d1 = m->felt_depth[1];
  if (std::isfinite(d0) && std::isfinite(d1)) {
    set(ObserverKind::kCompliance, AnswerPair(d0, d1, s_x, false, Mix(opt.seed, 7)),
        ExpectedCorrectPair(d0, d1, s_x, false, rod));
  }
  const IdealModel im = FitIdeal(m->ideal_trace, rod);
  m->ideal_distance = im.mu_diff_norm;
  set(ObserverKind::kIdeal, AnswerIdeal(m->ideal_trace, im, opt.ideal_force_sd, rod, Mix(opt.seed, 8)),
      ExpectedCorrectIdeal(im, opt.ideal_force_sd));
  m->answer = m->observers[0].answer;
  m->correct = m->observers[0].correct;
}

PalpationTrialResult RunPalpationTrial(const twin::PalpationScene& scene, const teleop::Model& model, const TrialOptions& opt,
                              bool record, const TrialObserver& observer) {
  const auto w0 = std::chrono::steady_clock::now();
  const double c0 = ThreadCpuSeconds();
  twin::InstallWarningHandler();
  const mjModel* model_ptr = scene.model.get();
  twin::DataPtr data = twin::MakeData(model_ptr);
  PalpationTrialResult r;
  std::optional<PalpationTrialController> ctrl;
  twin::ResetPalpation(scene, data.get());
  ctrl.emplace(scene, model, opt, data.get(), record);
  twin::SteppingLoop loop(model_ptr, data.get(), {scene.arm}, &*ctrl);
  loop.StartHere();
  double observer_wall = 0.0, observer_cpu = 0.0;
  twin::StepObserver watch;
  if (observer) {
    watch = [&] {
      const auto ow = std::chrono::steady_clock::now();
      const double oc = ThreadCpuSeconds();
      observer(data.get(), *ctrl);
      observer_wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - ow).count();
      observer_cpu += ThreadCpuSeconds() - oc;
    };
  }
  const twin::RunStatus run = loop.Run(opt.op.duration, watch);
  r.metrics = ctrl->Metrics();
  r.metrics.run = run;
  r.metrics.simulated = loop.time();
  if (r.metrics.stable()) AnswerObservers(opt, &r.metrics);
  if (record) r.samples = ctrl->samples();
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count() - observer_wall;
  r.cpu_seconds = ThreadCpuSeconds() - c0 - observer_cpu;
  r.observer_wall_seconds = observer_wall;
  r.observer_cpu_seconds = observer_cpu;
  return r;
}

}  // namespace rtw::experiments
