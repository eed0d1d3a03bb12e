// The multirate flex pad in the bilateral teleoperation loop (thesis 6.5 on
// the twin; docs/haptics.md, "Teleoperation on the multirate pad"): the
// operator, master device and controller of `rtwin teleop run` drive the RTW
// twin's probe arm (experiments/virtual_tissue_trial.h) on the twin's flex pad,
// whose force comes either from the pad stepped by MuJoCo at the haptic rate
// (the reference) or from FlexMultirateModel (the pad at the model rate, the
// paradigm at the haptic rate). `rtwin haptics multirate --teleop CTRL`.
//
// The same operator (seed, intent, timeline, gains) runs the same closed loop
// twice or more: once on the reference and once per paradigm; the felt force
// of each paradigm is compared with the reference's (SNR, lag: the
// definitions of haptics paradigms).
#ifndef RTW_EXPERIMENTS_TELEOP_MULTIRATE_H_
#define RTW_EXPERIMENTS_TELEOP_MULTIRATE_H_

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "rtwin/experiments/flex_tissue.h"
#include "rtwin/experiments/haptics_jobs.h"
#include "rtwin/haptics/multirate.h"
#include "rtwin/experiments/palpation_run.h"
#include "rtwin/experiments/virtual_tissue_trial.h"

namespace rtw::experiments {

// The flex pad as a teleoperation environment. The tissue frame T is the
// pad's (origin at the centre of its top surface); the probe tip is the
// lowest point of the pad model's sphere, whose centre is tip + radius z.
class FlexPadEnvironment : public ForceEnvironment {
 public:
  // The full pad stepped by MuJoCo once per call (1/haptic_rate_hz steps).
  FlexPadEnvironment(const FlexPadOptions& pad, double haptic_rate_hz);
  // FlexMultirateModel: the pad at model_rate_hz, `paradigm` in between.
  FlexPadEnvironment(const FlexPadOptions& pad, double haptic_rate_hz, double model_rate_hz,
                     haptics::MultirateParadigm paradigm, const FlexReducedOptions& reduced = {});
  Eigen::Vector3d Step(double t, const Eigen::Vector3d& p_ToTip_T) override;
  // Full pad steps taken (the reference: one per call; multirate: updates).
  int pad_steps() const;

 private:
  double radius_;
  std::optional<FlexPad> full_;
  std::optional<FlexMultirateModel> multirate_;
  int steps_ = 0;
};

struct TeleopMultirateOptions {
  TeleopMultirateOptions() { common.duration = 4.0; }
  teleop::ControllerKind controller = teleop::ControllerKind::kPff;
  PalpationCommonOptions common;  // channel, seed, operator, trial length (default 4 s here)
  double model_rate_hz = 20.0;    // [1, 1000], the haptic rate at most
  // Run in this order after the reference, not empty.
  std::vector<haptics::MultirateParadigm> paradigms = {
      haptics::MultirateParadigm::kZoh, haptics::MultirateParadigm::kLpf, haptics::MultirateParadigm::kLocal,
      haptics::MultirateParadigm::kReduced};
  FlexPadOptions pad;
  FlexReducedOptions reduced;            // the reduced paradigm's linearisation and order
  double stroke_half_length_m = 0.004;   // the operator strokes +- this along x over the pad centre
  double surface_below_home_m = 0.015;   // the pad's surface below the probe tip at home
  std::string arm_xml;                   // the probe arm, mjcf/rtw/rtw_arm_probe.xml
  std::optional<teleop::Gains> gains;    // unset: DesignedPalpationGains (teleop run's default)
};
// Throws rtw::OptionError naming the field of the first bad option, the name
// the front ends give it ("model_rate: ...", "stroke: ...", the teleop run
// options' "delay_ms: ..."; the CLI names its flag), or std::invalid_argument
// "pad: ..." for the pad's own checks.
void CheckTeleopMultirateOptions(const TeleopMultirateOptions& o);

// The trial options of o (checked): teleop run's master side for the
// controller (MakePalpationTrialOptions: gains, operator timeline scaled to
// the trial length, channel, seed) with o's stroke and pad placement. The
// gains are o.gains when set, else teleop run's defaults (the design optimum).
VirtualTissueTrialOptions MakeTeleopTrialOptions(const TeleopMultirateOptions& o);

// Felt-force and environment-force agreement of one run with the reference
// over the window [t0, t1) (the samples both runs have); SNR and lag as in
// `haptics paradigms`, the lag searched over 0-200 ms.
struct TeleopAgreement {
  double felt_snr_db = 0, felt_lag_ms = 0;                        // push -F_h,z
  double felt_tangential_snr_db = 0, felt_tangential_lag_ms = 0;  // -F_h,x (the stroke axis)
  double env_snr_db = 0, env_lag_ms = 0;                          // F_e,z
  // F_e,z of `open_loop` stepped along the reference run's tip path (NaN
  // without one): the model's own error, without the loop's response to it.
  double open_loop_env_snr_db = NAN, open_loop_env_lag_ms = NAN;
  double tip_rms_mm = 0;  // rms distance of the probe tip from the reference's
  int samples = 0;        // in the window
};
// The open-loop part alone: `model` stepped along the reference run's tip
// path; {SNR dB, lag ms} of its F_e,z against the reference's over [t0, t1).
std::pair<double, double> OpenLoopAgreement(const VirtualTissueTrialResult& reference, double t0, double t1,
                                            double dt, ForceEnvironment* model);
TeleopAgreement CompareWithReference(const VirtualTissueTrialResult& reference,
                                     const VirtualTissueTrialResult& run, double t0, double t1, double dt,
                                     ForceEnvironment* open_loop = nullptr);

struct TeleopMultirateRun {
  nlohmann::json report;
  std::vector<haptics::MultirateParadigm> paradigms;  // as run, after the reference
  std::vector<std::string> names;  // "reference" first, then the paradigms
  std::vector<VirtualTissueTrialResult> runs;  // in the order of names
  std::vector<TeleopAgreement> agreements;     // one per paradigm
  // report.json and trial.csv (every run's periods, a `run` column first).
  void WriteReport(const std::string& path) const;
  void WriteTrialCsv(const std::string& path) const;
};
// progress(what, done, total) per run ("reference", "zoh", ...), steps done.
using TeleopProgress = std::function<void(const std::string& what, int done, int total)>;
TeleopMultirateRun RunTeleopMultirate(const TeleopMultirateOptions& o, const TeleopProgress& progress = {});

}  // namespace rtw::experiments

#endif  // RTW_EXPERIMENTS_TELEOP_MULTIRATE_H_
