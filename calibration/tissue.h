// Tissue calibration: fit the MuJoCo flex elasticity (Young's modulus,
// Poisson ratio, damping) so that a simulated mechanical test reproduces a
// measured force-displacement curve (docs/calibration.md).
//
// Two rigs, built in code as small MJCF models (integrator "discrete", the
// one that integrates flex elasticity implicitly in MuJoCo 4):
//   compression  unconfined compression between frictionless plates: a
//                flexcomp grid block of the specimen's height and
//                cross-section area (a square prism standing for the
//                cylinder; with slipping plates the stress is uniaxial, so
//                only height and area matter), trilinear dofs; the plates
//                are joint equalities on the nodes (bottom z = 0, top
//                z = -delta).
//   indentation  a flat square punch pressed into a pad bonded to a rigid
//                base: trilinear dofs on a cell grid, the punch a set of
//                equalities on the top nodes under it (frictionless).
// The displacement is ramped slowly (quasi-static: inertia and the rig's
// damping change the force by < 0.1%) and the force is the sum of the punch
// or plate constraint forces; the displacement is measured on the nodes, so
// the constraints' softness does not bias it.
#ifndef RTW_CALIBRATION_TISSUE_H_
#define RTW_CALIBRATION_TISSUE_H_

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <ceres/types.h>
#include <nlohmann/json.hpp>

#include "rtwin/calibration/fit_status.h"

namespace rtw::calibration {

// A measured (or synthetic) force-displacement curve, SI units, compression
// or indentation positive.
struct ForceCurve {
  std::string name;                  // file stem or label
  std::vector<double> displacement;  // m
  std::vector<double> force;         // N
  std::optional<double> height;      // specimen height (m), if stated
  std::optional<double> diameter;    // specimen diameter (m), if stated
  std::optional<double> rate;        // test speed (m/s), from the time column
};

// Physical bounds ReadForceCurve enforces on every point (m, N).
inline constexpr double kMaxCurveDisplacement = 1.0;
inline constexpr double kMaxCurveForce = 1e5;

// Reads a curve file: either the phantom-database format (metadata lines
// "Cylinder Diameter: 50mm;", "Cylinder Height: 30mm;", then the header
// "Time (s),Compression (mm),Load (N),...") or a CSV with the columns
// `displacement` (m) and `force` (N), optionally `time` (s), and optional
// metadata comments "# height: <m>", "# diameter: <m>". The test rate is the
// mean speed over the time column. Throws rtw::InputError with
// file:line:column for bad input.
ForceCurve ReadForceCurve(const std::string& path);

// The thigh-skin law of the thesis (sec. 6.1, after its reference [30]):
// f(x) = x / (5.4398 - 0.1418 x) with x in mm and f in N, sampled at `n`
// depths in (0, max_depth] (m).
ForceCurve ThighSkinLaw(double max_depth, int n);

enum class TissueTest { kCompression, kIndentation };

struct TissueRig {
  TissueTest test = TissueTest::kCompression;
  // Compression specimen (m).
  double height = 0.030;
  double diameter = 0.050;
  // Indentation: pad (square side, thickness), flat square punch side (m),
  // background cells of the interpolated flex.
  double pad_size = 0.060;
  double pad_thickness = 0.020;
  double punch_size = 0.020;
  int cells_xy = 6, cells_z = 2;
  double density = 1070;  // kg/m^3 (silicone rubber)
  // The rig's ramp: 0 -> max displacement over ramp_time (s), constant speed
  // after a smooth start. It runs faster than a real test; the damping is
  // scaled by test_rate / rig speed so that viscous stresses are those of the
  // real test (test_rate 0: quasi-static, no viscous stress).
  double ramp_time = 1.0;  // compression; 0.3 s is enough for indentation
  double timestep = 0.001;
  double test_rate = 0;  // displacement rate of the real test (m/s)
};

struct TissueMaterial {
  double young = 50e3;   // Pa
  double poisson = 0.45;
  double damping = 0.002;  // s (Rayleigh, stiffness-proportional)
};

// One simulated test: force at the measured node displacements along the
// ramp (increasing).
struct RigCurve {
  std::vector<double> displacement;  // m
  std::vector<double> force;         // N
  int steps = 0;
  double seconds = 0;  // wall time
};

// The rig's size: its flex vertices (compression 5 x 5 x 5; indentation
// (2 cells_xy + 1)^2 (2 cells_z + 1)), the smallest vertex spacing (m) and
// the steps of one simulation (ramp_time / timestep, at least 50).
int RigVertices(const TissueRig& rig);
double RigVertexSpacing(const TissueRig& rig);
int RigSteps(const TissueRig& rig);

// MuJoCo's solver makes the driven nodes follow their target while
// timestep * sqrt(E / density) / vertex spacing stays below 200 (measured,
// docs/benchmarks.md: above it some rigs' force saturates, whatever E, the
// lowest at 239); the fit chooses the
// rig's timestep so that this number is at most kRigCourant for E the larger
// of the prior and the data's apparent modulus, and never above 1 ms.
inline constexpr double kRigCourant = 100;
// One simulation of the fit is at most this many vertex-steps (RigVertices x
// RigSteps; the default rigs need 1.25e5 and 2.5e5, one simulation of the
// limit takes seconds and a fit tens of them): larger rigs are refused
// before any simulation, with the options that size them.
inline constexpr double kMaxRigVertexSteps = 1e6;
// The rig presses at most this fraction of the specimen's height or the
// pad's thickness (the fit range and the whole measured curve, each with the
// fit's 15% overshoot).
inline constexpr double kMaxRigStrain = 0.9;

// Runs the rig to `max_displacement`. Throws twin::SimulationError on any
// MuJoCo warning, std::invalid_argument for a bad rig or material.
RigCurve SimulateRig(const TissueRig& rig, const TissueMaterial& material,
                     double max_displacement);

// Force of a simulated curve at displacement x (linear interpolation;
// extrapolates linearly below the first sample, through the origin).
double InterpolateForce(const RigCurve& curve, double x);

struct TissueFitOptions {
  // Fit range: engineering strain for compression, depth (m) for
  // indentation.
  double max_strain = 0.10;
  double max_depth = 0.002;
  TissueMaterial prior;  // starting point; fixed values of what is frozen
  // Parameters whose effect on the fitted curve, over their prior range
  // (young: factor e, poisson: 0.05, damping: its prior), is below this
  // fraction of the largest are frozen as unidentifiable.
  double sensitivity_threshold = 0.01;
  // Relative singular value of the normalised sensitivities below which two
  // parameters are confounded (only their combination is identified, e.g.
  // E / (1 - nu^2) from an indentation slope).
  double rank_tolerance = 0.1;
  bool verbose = false;
  std::function<void(const std::string&)> progress;
};

struct TissueParameter {
  std::string name;  // young_modulus, poisson, damping
  double value = 0, prior = 0;
  std::optional<double> sigma;  // none when not estimated
  bool identifiable = false;
  double sensitivity = 0;  // relative effect over the prior range
};

struct TissueFitResult {
  TissueRig rig;
  TissueMaterial material;
  std::vector<TissueParameter> parameters;
  std::string sigma_source;  // "between_curves" or "residual_variance"
  double sigma_fit = 0;      // Young's modulus sigma from the residuals (Pa)
  std::vector<double> young_per_curve;  // Pa
  double rms_residual = 0;  // N, over the fit range
  double rms_relative = 0;  // rms residual / rms measured force, fit range
  int points = 0;
  double fit_range = 0;     // max displacement fitted (m)
  // Beyond the fit range: rms of (measured - simulated) / measured and the
  // force ratio measured / simulated at the end of the curves.
  double large_strain_rms_relative = 0;
  double large_strain_ratio_at_max = 0;
  double large_strain_range[2] = {0, 0};  // m
  // Apparent modulus from the measured small-range slope (compression:
  // slope * height / area; indentation: slope / punch size), for
  // comparison with the simulated fit.
  double apparent_modulus = 0;
  RigCurve simulated;        // over the whole measured range, fitted material
  // How Ceres ended the joint fit, and whether the answer is usable: that
  // termination, the covariance of the estimates, the estimates against
  // TissueRanges.
  ceres::TerminationType termination = ceres::FAILURE;
  FitAssessment fit;
  int iterations = 0;
  int simulations = 0;
  double seconds = 0;
  std::string ceres_report;
};

// The physical ranges of young_modulus, poisson and damping
// (docs/calibration.md, "Fit status"): E in [100 Pa, 100 MPa], from softer
// than brain to stiffer than cartilage (the phantoms here are 16-161 kPa,
// the thigh-skin law of thesis sec. 6.1 about 2 kPa); Poisson's ratio in
// [0, 0.499] (a tissue does not widen under tension; 0.499 is the solver's
// bound); damping in [0, 1] s (0 is the solver's bound, 1 s the range of
// the prior).
std::array<ParameterRange, 3> TissueRanges();

// Fits one material to all curves (repeated tests of one material). Throws
// std::invalid_argument for empty curves or curves without points in the fit
// range, and for compression curves whose specimen sizes disagree; before
// any simulation, rtw::OptionError naming the option when the rig cannot
// resolve the test or would be too large: a punch narrower than a cell
// ("punch_size"), a fit range or curve deeper than kMaxRigStrain of the
// specimen ("max_strain", "max_depth", "pad_thickness", "height"), a
// simulation above kMaxRigVertexSteps ("cells", "diameter", "ramp_time", ...).
TissueFitResult FitTissue(const std::vector<ForceCurve>& curves, const TissueRig& rig,
                          const TissueFitOptions& options);

// report.json of rtwin calibrate tissue.
nlohmann::json TissueReportJson(const TissueFitResult& result,
                                const std::vector<ForceCurve>& curves);

// Data for scripts/plot_calibration.py: measured curves, the simulated one,
// the fit range.
nlohmann::json TissuePlotJson(const TissueFitResult& result, const std::vector<ForceCurve>& curves,
                              const std::string& title);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_TISSUE_H_
