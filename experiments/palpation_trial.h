// One palpation trial of thesis 4.6 in the twin (rtw::teleop; docs/teleop.md,
// "Teleoperation in the twin"): the operator, master, channel and bilateral
// controller of teleop/bilateral.h drive the RTW slave with the probe tool
// through twin::CartesianSlave, the slave's force comes from the MuJoCo
// force sensor through the sensor signal model, everything at 1 kHz on
// twin::SteppingLoop. Metrics per run and the model observer's answer.
#ifndef RTW_EXPERIMENTS_PALPATION_TRIAL_H_
#define RTW_EXPERIMENTS_PALPATION_TRIAL_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>
#include <nlohmann/json.hpp>

#include "rtwin/experiments/palpation_observers.h"
#include "rtwin/teleop/bilateral.h"
#include "rtwin/teleop/model.h"
#include "rtwin/teleop/teleoperator.h"
#include "rtwin/twin/palpation.h"
#include "rtwin/twin/stepping_loop.h"

namespace rtw::experiments {

// The master side (controller, gains, bilateral, op, sensor, scale) and the
// palpation experiment's own options.
struct TrialOptions : teleop::TeleoperatorOptions {
  teleop::ObserverOptions observer;
  std::uint64_t seed = 1;
  // Scan direction along the gel's long axis: +1, -1, or 0 (seeded random,
  // so that the start transient favours neither half).
  int scan_direction = 0;
  double scan_half_length = 0.045;  // m, from the gel centre
  // The stiffness of a half is estimated where the probe is between these
  // distances from the centre along the long axis (m): away from the centre
  // line and from the gel bonded to the end walls (60 mm from the centre).
  double analysis_min = 0.005, analysis_max = 0.040;
  // The observers other than the half-mean one (palpation_observers.h):
  // the depth Weber fraction, the ideal observer's force noise (N per 10 ms
  // sample) and the local-peak observer's bin width along the axis (m).
  double position_weber = ObserverSet{}.position_weber;
  double ideal_force_sd = ObserverSet{}.ideal_force_sd;
  double peak_bin = 0.005;
  // The run is stopped as unstable when the probe is this far from its
  // command (m) or a force exceeds max_force (N).
  double max_tracking_error = 0.03, max_force = 40.0;
};

// One control period, SI (m, N) in the world frame.
struct TrialSample {
  double t = 0;
  teleop::OperatorPhase phase = teleop::OperatorPhase::kFree;
  Eigen::Vector3d master = Eigen::Vector3d::Zero();   // x_m mapped to the slave world (m)
  Eigen::Vector3d command = Eigen::Vector3d::Zero();  // probe-tip command (m)
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();      // measured probe tip (m)
  Eigen::Vector3d hand_force = Eigen::Vector3d::Zero();   // F_h, N (master frame = world axes)
  Eigen::Vector3d env_force = Eigen::Vector3d::Zero();    // F_e from the MuJoCo sensor, N
  Eigen::Vector3d sensed_force = Eigen::Vector3d::Zero(); // the sensor model's reading, N
  bool contact = false;
};

struct TrialMetrics {
  // How the run ended (twin::SteppingLoop::Run): at its end, or early by
  // the stop rule (divergence: kControllerStop) or a MuJoCo fault (kFault).
  twin::RunStatus run;
  bool stable() const { return run.reached_end(); }
  double simulated = 0;       // s actually simulated
  double free_rms_m = 0, free_max_m = 0;  // free-space tracking, m
  double force_rms_error = 0;  // N, push felt - normal environment force, in contact
  double force_ratio = 0;      // mean push felt / mean normal environment force
  double mean_push = 0;        // N, felt during the scan
  // Felt (hand) and true (probe) stiffness per half, N/m: index 0 the half
  // at -long_axis, 1 the half at +long_axis, over the in-contact scan samples
  // with the probe between analysis_min and analysis_max from the centre.
  // Secant (what the observer compares): felt = mean push -F_h,z / mean
  // depth of the master below its neutral (which maps to the gel surface);
  // true = mean F_e,z / mean depth of the probe tip below the surface.
  double felt_stiffness[2] = {0, 0}, true_stiffness[2] = {0, 0};
  // Per palpation cycle: the slope of the force on the depth with both
  // moving averages over one cycle removed, averaged over the half's cycles.
  double felt_cycle_stiffness[2] = {0, 0}, true_cycle_stiffness[2] = {0, 0};
  int samples_per_half[2] = {0, 0};
  double oscillation_energy = 0;  // m^2/s: integral of the >15 Hz tip velocity squared
  int rod_side = 0;               // the truth, -1 or +1
  int answer = 0;                 // the half-mean observer: -1, +1, 0 when not answered
  bool correct = false;
  // Every observer's verdict (ObserverKind order; [0] is answer/correct above)
  // and the cues they read: the binned secant profile (N/m, per half, bins
  // of peak_bin from analysis_min out), the mean felt depth per half (m),
  // the ideal observer's D (N) and its trace.
  ObserverVerdict observers[kObserverCount];
  std::vector<double> bin_stiffness[2];
  double felt_depth[2] = {0, 0};
  double ideal_distance = 0;
  IdealTrace ideal_trace;
  int unreachable_periods = 0;    // CartesianSlave held the last reachable target
};
// The metrics of a report: the names carry the units where they are not SI
// (free_space_tracking_mm, stiffness_N_per_mm, oscillation_energy_mm2_per_s).
nlohmann::json MetricsJson(const TrialMetrics& m);
// The "units" map of MetricsJson's fields whose names give none
// (docs/formats.md, "Units"); a report adds its own fields' entries.
nlohmann::json MetricsUnitsJson();

// The stop reason of a trial's report: empty when it reached its end, the
// stop rule's message, or "MuJoCo: " and the fault.
std::string StopReasonText(const twin::RunStatus& run);

struct PalpationTrialResult {
  TrialMetrics metrics;
  std::vector<TrialSample> samples;  // empty unless recorded
  // The trial's own time (the observer's, below, left out) and the time
  // spent in the observer (a video's rendering and encoding).
  double wall_seconds = 0, cpu_seconds = 0;
  double observer_wall_seconds = 0, observer_cpu_seconds = 0;
};

// The trial's Controller (the stepping-loop seam): per period it reads the
// probe force and tip, runs the master side (teleop/teleoperator.h: sensor
// model, operator, channel and bilateral controller), and commands the slave
// through CartesianSlave.
class PalpationTrialController : public twin::Controller {
 public:
  PalpationTrialController(const twin::PalpationScene& scene, const teleop::Model& model, const TrialOptions& opt,
                           const mjData* start_data, bool record);
  // The same trial with another master side (a master over the network:
  // experiments/teleop_serve.h); `opt` gives the timeline, the analysis and
  // the stop rule, `direction` the scan's (+1, -1: the gel half scanned first).
  PalpationTrialController(const twin::PalpationScene& scene, const TrialOptions& opt,
                           std::unique_ptr<teleop::MasterSide> master, bool record);
  // The scan direction a trial of `opt` uses (opt.scan_direction, or seeded).
  static int ScanDirection(const TrialOptions& opt);
  void Update(const mjModel* model, const mjData* data, double t, std::span<twin::ServoTarget> targets) override;
  // Set when the run must stop (divergence); SteppingLoop::Run stops on it.
  std::string StopRequest() const override { return failure_; }
  const std::vector<TrialSample>& samples() const { return samples_; }
  // The sample of the last Update (kept also when not recording).
  const TrialSample& last_sample() const { return last_sample_; }
  TrialMetrics Metrics() const;  // from the accumulated data
  const twin::GelGeometry& gel() const { return gel_; }
  // The master side (a teleop::Teleoperator for the first constructor).
  const teleop::MasterSide& master() const { return *teleop_; }

 private:
  const twin::PalpationScene& scene_;
  TrialOptions opt_;
  twin::GelGeometry gel_;
  twin::CartesianSlave slave_;
  std::unique_ptr<teleop::MasterSide> teleop_;
  bool record_;
  std::vector<TrialSample> samples_;
  TrialSample last_sample_;
  std::string failure_;
  int unreachable_ = 0;
  // Accumulators.
  double free_sq_ = 0, free_max_ = 0;
  int free_n_ = 0;
  double force_sq_ = 0, push_sum_ = 0, env_sum_ = 0;
  int force_n_ = 0;
  // Scan-phase samples (contiguous periods) for the stiffness estimates.
  struct ScanSample {
    double u, felt_depth, push, tip_depth, env;  // m along the axis; m; N; m; N
    bool contact;
  };
  std::vector<ScanSample> scan_;
  Eigen::Vector3d last_tip_ = Eigen::Vector3d::Zero(), v_lp_ = Eigen::Vector3d::Zero();
  bool have_tip_ = false;
  double osc_ = 0, last_t_ = 0, force_lp_ = 0;
};

// Watches a running trial without touching it: called after every step
// with the trial's data (read only: render from a copy, mj_copyData) and
// its controller, whose last_sample() is the period that step simulated
// (the data's positions are the ones that period's control read). A video
// samples its frames here (rtwin teleop run --video). An exception thrown
// here ends the run and leaves RunPalpationTrial.
using TrialObserver = std::function<void(const mjData* data, const PalpationTrialController& controller)>;

// Every observer's answer and expected P(correct) from the metrics' cues
// (palpation_observers.h), each from its own seed stream of opt.seed.
void AnswerObservers(const TrialOptions& opt, TrialMetrics* m);

// Runs one trial of opt.op.duration on `scene` (its own mjData). Never
// throws for an unstable run: a MuJoCo warning or divergence stops it, with
// metrics.run saying why (metrics.stable() false). `record` keeps the samples.
// An `observer` sees every step; the trial's results do not depend on it.
PalpationTrialResult RunPalpationTrial(const twin::PalpationScene& scene, const teleop::Model& model, const TrialOptions& opt,
                              bool record, const TrialObserver& observer = nullptr);

}  // namespace rtw::experiments

#endif  // RTW_EXPERIMENTS_PALPATION_TRIAL_H_
