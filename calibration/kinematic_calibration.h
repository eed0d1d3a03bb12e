// Kinematic calibration of one RTW arm from a recording with tracked marker
// poses (docs/calibration.md): Ceres least squares with automatic
// differentiation through the templated FK (src/kinematics.h), robust loss
// against outliers, identifiability analysis that freezes and names what the
// data cannot separate, covariance of every estimated parameter, and a
// held-out validation split.
//
// Stages:
//   1. registration X_XB from a point-set fit of the nominal model to the
//      tracked positions, then registration and tool marker refined with the
//      nominal kinematics ("before");
//   2. identifiability of all parameters at that point (column-normalised
//      Jacobian, greedy well-conditioned subset in a documented order);
//   3. all identifiable parameters with a robust loss; outliers flagged by
//      their whitened residual; a final plain least-squares fit on the
//      inliers; ceres::Covariance on the whitened residuals, scaled by the a
//      posteriori variance factor.
#ifndef RTW_CALIBRATION_KINEMATIC_CALIBRATION_H_
#define RTW_CALIBRATION_KINEMATIC_CALIBRATION_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <ceres/types.h>
#include <nlohmann/json.hpp>

#include "rtwin/calibration/fit_status.h"
#include "rtwin/calibration/identifiability.h"
#include "rtwin/calibration/kinematic_model.h"
#include "rtwin/calibration/recording.h"

namespace rtw::calibration {

enum class LossType { kNone, kHuber, kCauchy };

struct KinematicCalibrationOptions {
  KinematicParameters nominal;  // NominalParameters(...) of the twin
  // Fraction of the tracked samples held out for validation (seeded split).
  double heldout_fraction = 0.2;
  std::uint64_t seed = 1;
  LossType loss = LossType::kCauchy;
  double loss_scale = 4.0;  // in whitened residual units (per sample)
  // A sample is an outlier when its squared whitened residual norm exceeds
  // the chi-square quantile of this tail probability (3 or 6 degrees of
  // freedom), scaled by the robust variance factor of the fit.
  double outlier_probability = 1e-4;
  // Relative singular value below which a parameter set counts as singular.
  double rank_tolerance = 1e-6;
  // Names or group prefixes held at their nominal value ("coupling",
  // "offset.motor", "A2", "tool.r", ...).
  std::vector<std::string> freeze;
  // Tracker noise used when the recording does not state it.
  double sigma_position = 2.5e-4;                 // m
  double sigma_orientation = 0.25 * 3.14159265358979 / 180;  // rad
  int max_iterations = 100;
  int num_threads = 1;
  // Ceres' full report into the result (ceres_report).
  bool verbose = false;
  // One `progress` line per Ceres iteration of every stage (cost, gradient
  // and step norms, trust region radius), for watching a slow fit; nothing
  // goes to stdout.
  bool solver_progress = false;
  // Skip the covariance (benchmarks that time the solve alone).
  bool covariance = true;
  std::function<void(const std::string&)> progress;
};

// Position and orientation errors of the predicted marker pose.
struct ErrorStats {
  int samples = 0;
  double rms_position = 0, max_position = 0;        // m
  double rms_orientation = 0, max_orientation = 0;  // rad (0 without orientation)
};

// One reported parameter; registration.rotation has a 4-vector value
// (w, x, y, z) and 3 sigmas (tangent, about the tracker axes).
struct ParameterEstimate {
  std::string name;
  std::vector<double> value, nominal, sigma;
  bool identifiable = false;  // estimated from the data
  bool user_frozen = false;   // held by the freeze option
};

struct KinematicCalibrationResult {
  KinematicParameters initial;     // after stage 1 (nominal kinematics)
  KinematicParameters calibrated;  // after stage 3
  std::vector<ParameterEstimate> parameters;
  // Tangent-space covariance (kNumTangent^2, zero rows for frozen ones).
  Eigen::MatrixXd covariance;
  IdentifiabilityReport identifiability;           // at stage 2
  IdentifiabilityReport identifiability_solution;  // at the solution
  ErrorStats fit_before, fit_after, heldout_before, heldout_after;
  int samples_total = 0, samples_tracked = 0, samples_fit = 0, samples_heldout = 0;
  std::vector<int> unusable_lines;  // FK failed with the nominal model
  std::vector<int> outlier_lines;   // fit and held-out samples flagged
  double sigma_position = 0, sigma_orientation = 0;
  bool noise_from_recording = false;
  bool has_orientation = true;
  double variance_factor = 1;  // chi^2 / (m - n) of the final fit
  int iterations = 0;          // Ceres iterations, all stages
  double solve_seconds = 0;
  // How Ceres ended the final stage (NO_CONVERGENCE: more iterations are
  // needed).
  ceres::TerminationType termination = ceres::FAILURE;
  // Whether the answer is usable (KinematicRanges): the final stage's
  // convergence, the rank of the estimated set at the solution and the
  // covariance, the estimates against their ranges.
  FitAssessment fit;
  std::string ceres_report;  // with options.verbose
};

// Calibrates. Throws std::invalid_argument when the recording has too few
// tracked samples (< 10 for fitting) or no sample is reachable with the
// nominal model.
KinematicCalibrationResult CalibrateKinematics(const Recording& recording,
                                               const KinematicCalibrationOptions& options);

// report.json (docs/calibration.md).
nlohmann::json KinematicReportJson(const KinematicCalibrationResult& result,
                                   const std::string& data_path);

// The identifiability preference order (most preferred to keep first) over
// TangentParameters(): registration, tool marker, d1..d4, fulcrum, leg
// anchors (U1.y last), leg and gross-rotation offsets, the motor-1/2 columns
// of the coupling, offset.motor1, the motor-3 column of the coupling, then the
// conventional gauge fixes U1.y, offset.motor2, offset.motor3.
std::vector<int> KinematicKeepOrder();

// Tangent indices a freeze key selects ("A" -> A1.x..A3.z, "tool.r" ->
// tool.rx..rz); throws rtw::OptionError (field "freeze") for a key matching
// nothing.
std::vector<int> MatchParameters(const std::string& key);

// The physical range of the estimated kinematic parameter `name` (a tangent
// name: "d1", "fulcrum.x", "coupling.yaw.motor1", ...) around its value in
// `nominal` (docs/calibration.md, "Fit status"): lengths, anchors and leg
// offsets within 20 mm, the fulcrum within 50 mm, angle offsets within half
// a turn of zero, coupling entries within half the row's largest nominal
// ratio. None for the registration and the tool marker (placed anew in every
// session).
std::optional<ParameterRange> KinematicRange(const std::string& name,
                                             const KinematicParameters& nominal);

// Position and orientation errors of `p` on the given samples.
ErrorStats Errors(const KinematicParameters& p, const std::vector<RecordingSample>& samples,
                  bool orientation);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_KINEMATIC_CALIBRATION_H_
