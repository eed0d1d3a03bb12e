// The calibration jobs (docs/calibration.md): what `rtwin synth-recording`
// and `rtwin calibrate kinematics | dynamics | tissue` do, as library calls
// with typed options and results, for the CLI layer
// (cli/calibration_commands.cc) and the Python package
// (python/src/calibration_bindings.cc) alike.
//
// Each Run* function takes typed options (enums, SI units), computes every
// output in memory and returns them: the typed result, the report as JSON and
// the files of the set by name. Nothing is written until the caller asks
// (WriteOutputSet, WriteTissueOutputSet), and then the whole set goes into
// place in one step (rtw::OutputFolder): a failed run or write leaves the
// earlier set whole. A bad option throws rtw::OptionError naming its field
// ("heldout: ..."; the CLI names its flag, Python the keyword argument), a bad
// input file rtw::InputError (file:line:column), a recording and a model of
// different robots or arms rtw::InputError naming both (CheckSameRobot),
// before any work; a calibrated MJCF failing its consistency check
// std::runtime_error. A fit that ends but whose answer is not usable (not
// converged, rank deficient at the solution, an estimate out of its range:
// calibration/fit_status.h) is no error: its result and report carry the
// status and reasons, and its set holds the report but no calibrated model
// (the CLI then exits 3). The words of the front ends ("left", "counts",
// "cauchy", ...) are parsed there, by the Parse* helpers below.
//
// Paths are taken as given: the caller resolves the default model (the
// bundled rtw_arm.xml; the CLI from its resource folder, Python from
// rtwin.MJCF_DIR). The tissue plot needs a Python interpreter, so the caller
// draws it (WriteTissueOutputSet's plotter) from curves.json inside the set's
// temporary folder, before the one commit.
#ifndef RTW_CALIBRATION_JOBS_H_
#define RTW_CALIBRATION_JOBS_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "rtwin/calibration/dynamics.h"
#include "rtwin/calibration/kinematic_calibration.h"
#include "rtwin/calibration/mjcf_writer.h"
#include "rtwin/calibration/recording.h"
#include "rtwin/calibration/tissue.h"
#include "rtwin/src/base/provenance.h"
#include "rtwin/src/geometry.h"
#include "rtwin/src/se3.h"

namespace rtw::calibration {

// A callback for progress lines (without a trailing newline); may be empty.
using ProgressFn = std::function<void(const std::string&)>;

// The arm of a two-arm scene (MJCF prefixes "left_" and "right_").
enum class ArmSide { kLeft, kRight };
const char* ArmSideName(ArmSide side);  // "left", "right"

// The published laws a tissue job can fit instead of measured curves.
enum class TissueLaw { kThighSkin };  // thesis 6.5 (ThighSkinLaw)

// Words of the front ends (`option` names what the user typed, for the
// message); else std::invalid_argument "<option>: '<word>' is not one of ...".
ArmSide ParseArmSide(const std::string& word, const char* option);          // left, right
LegUnits ParseLegUnits(const std::string& word, const char* option);        // counts, m
LossType ParseLossType(const std::string& word, const char* option);        // cauchy, huber, none
TissueTest ParseTissueTest(const std::string& word, const char* option);    // compression, indentation
TissueLaw ParseTissueLaw(const std::string& word, const char* option);      // thigh-skin

// The arm a job calibrates: its model file, prefix ("" for rtw_arm.xml,
// "left_" / "right_" in a scene), geometry and wrist coupling as the
// compiled model has them, and which robot and arm the model says it is of
// ("" when it does not say): the custom texts `<prefix>rtw_robot` and
// `<prefix>rtw_arm` that a calibration writes (MjcfCalibration::robot,
// ::arm), the side of a two-arm scene from its prefix. The bundled models
// state neither: a nominal model is of no robot in particular.
struct CalibrationArm {
  std::string model_path, prefix;
  SlaveGeometry geometry;
  Eigen::Matrix3d coupling;
  std::string robot, side;
};

// Loads `model_path` and picks the arm: no `arm` for a one-arm model.
// Throws rtw::OptionError naming "model" when the path is empty, "arm" when
// the model has two arms and no `arm`, or no arm of that side; and
// std::invalid_argument naming the model when it has no RTW arm, or its
// rtw_robot / rtw_arm text is not one line of text / not left or right.
CalibrationArm LoadCalibrationArm(const std::string& model_path, std::optional<ArmSide> arm);

// Refuses a recording (read from `data`) and a model of different robots:
// rtw::InputError "<data>: metadata 'robot' is 'B', but <model> is a model
// of robot 'A' (custom text 'rtw_robot'): ..." when both state a robot and
// they differ, and the same for the arm ('arm' against the model's rtw_arm
// or the side of a two-arm scene). A side that does not state the field
// (recordings and models written before these fields, the bundled nominal
// models) is not checked on it.
void CheckSameRobot(const Recording& recording, const std::string& data,
                    const CalibrationArm& arm);

struct OutputFile {
  std::string name, content;
};

// The files of a finished job, not yet written.
struct JobOutput {
  std::string command;  // the marker's "rtwin calibrate kinematics", ...
  // report.json as a value (synth-recording: truth.json).
  nlohmann::json report;
  std::vector<OutputFile> files;  // every file of the set, in writing order
};

// Writes the files of `output` into the folder `dir` as one set
// (rtw::OutputFolder), its JSON files with `provenance` (src/base/provenance.h;
// nullptr: none); throws std::runtime_error on a write error.
void WriteOutputSet(const JobOutput& output, const std::string& dir, const Provenance* provenance);

// `rtwin synth-recording`: a synthetic recording with known truth.
struct SynthRecordingOptions {
  std::string model;  // MJCF of the twin (required)
  std::optional<ArmSide> arm;  // none: a one-arm model
  std::uint64_t seed = 1;
  // Kinematic recording.
  int samples = 300;                      // poses, 12..1e6
  double sigma_position = 0.25e-3;        // tracker noise per axis, m (0..0.01)
  double sigma_orientation = 0.25 * kPi / 180;  // rad (0..10 deg)
  double outliers = 0.02;                 // fraction of gross outliers (0..0.5)
  std::string perturb;                    // JSON file {name or group: sigma (SI)}, or ""
  LegUnits leg_units = LegUnits::kCounts;  // how the leg columns are written
  bool orientation = true;                // the tracker reports orientation
  // A dynamic recording instead (commands and joints at the model timestep).
  bool dynamics = false;
  double duration = 2.0;  // s, 0.2..60
};

struct SynthRecordingRun : JobOutput {  // files: recording.csv, truth.json
  int samples = 0, outliers = 0;
};

SynthRecordingRun RunSynthRecording(const SynthRecordingOptions& options);

// `rtwin calibrate kinematics`.
struct KinematicsJobOptions {
  std::string data;   // recording CSV (required)
  std::string model;  // MJCF of the twin (required)
  std::optional<ArmSide> arm;  // none: a one-arm model
  // Parameters held at nominal: names or groups (A, B2, coupling, ...).
  std::vector<std::string> freeze;
  double heldout = 0.2;  // fraction held out for validation, 0..0.9
  std::uint64_t seed = 1;  // of the held-out split
  LossType loss = LossType::kCauchy;  // robust loss
  double loss_scale = 4.0;      // whitened units, > 0
  double rank_tolerance = 1e-6;  // relative singular value counted as zero, 1e-15..0.1
  // Tracker noise when the recording does not state it (default 2.5e-4 m,
  // 0.25 deg), > 0.
  std::optional<double> sigma_position;     // m
  std::optional<double> sigma_orientation;  // rad
  int threads = 1;           // Ceres threads, 1..256
  int max_iterations = 100;  // per stage, 1..1e5; a final stage that does not
                             // converge makes the fit kNotConverged
  bool verbose = false;      // Ceres' full reports into result.ceres_report
  bool solver_progress = false;  // a `progress` line per Ceres iteration
  ProgressFn progress;
};

// files: report.json, and for a usable fit (result.fit) scene_calibrated.xml
// and calibrated.urdf.
struct KinematicsRun : JobOutput {
  KinematicCalibrationResult result;
  MjcfCheck check;  // of the written model; default (not ok) when none
};

// Throws std::runtime_error when the calibrated MJCF of a usable fit fails
// its check.
KinematicsRun RunKinematicCalibration(const KinematicsJobOptions& options);

// `rtwin calibrate dynamics`.
struct DynamicsJobOptions {
  std::string data;   // recording CSV with cmd_* columns (required)
  std::string model;  // MJCF of the twin (required)
  std::optional<ArmSide> arm;  // none: a one-arm model
  std::vector<std::string> freeze;  // leg.damping, leg, motor, cable, ...
  double segment = 0.1;  // shooting segment length, s (0.01..10)
  int threads = 2;       // parallel rollouts, 1..256
  bool verbose = false;  // Ceres' full report into result.ceres_report
  ProgressFn progress;
};

// files: report.json, and for a usable fit (result.fit) scene_calibrated.xml.
struct DynamicsRun : JobOutput {
  DynamicsResult result;
};

// Throws std::runtime_error when the MJCF of a usable fit loses an
// identified value.
DynamicsRun RunDynamicCalibration(const DynamicsJobOptions& options);

// `rtwin calibrate tissue`.
struct TissueJobOptions {
  // Phantom-database or displacement,force CSVs; or a law instead.
  std::vector<std::string> curves;
  std::optional<TissueLaw> law;
  TissueTest test = TissueTest::kCompression;
  double max_strain = 0.10;  // compression fit range, engineering strain (0.005..0.9)
  double max_depth = 0.002;  // indentation fit range, m (1e-5..0.03)
  double law_depth = 0.010;  // the law sampled up to this depth, m (1e-4..0.03)
  double poisson = 0.45;     // prior (0..0.499)
  double damping = 0.002;    // prior, s (0..1)
  double young = 50e3;       // start, Pa (> 0)
  std::optional<double> height, diameter;  // specimen, m (default: the file's)
  std::optional<double> rate;  // real test speed, m/s (0..1; default: the file's)
  double pad_size = 0.060, pad_thickness = 0.020, punch_size = 0.020;  // m, > 0
  int cells = 6;                     // indentation cells across the pad, 2..16
  std::optional<double> ramp_time;   // s (0.05..20; compression 1.0, indentation 0.3)
  // Whether the caller draws fit.png: report.json's "plot" says "fit.png"
  // (null without).
  bool plot = true;
  bool verbose = false;  // Ceres' full report into result.ceres_report
  ProgressFn progress;
};

struct TissueRun {
  TissueFitResult result;
  std::vector<ForceCurve> curves;
  nlohmann::json report;    // report.json
  std::string curves_json;  // curves.json: the plot's data
  bool plot = true;
};

// Throws rtw::OptionError "curves" unless exactly one of curves and law is
// given.
TissueRun RunTissueCalibration(const TissueJobOptions& options);

// Draws `png` from `json` (both inside the temporary folder); returns "" or
// why the plot was skipped.
using TissuePlotter = std::function<std::string(const std::string& json, const std::string& png)>;
// Writes curves.json, fit.png (when run->plot, through `plotter`) and
// report.json into `dir` as one set. A skipped plot is recorded in
// run->report ("plot": null, "plot_skipped": why) and returned; "" when it
// was drawn or not asked for. `provenance`: as WriteOutputSet's.
std::string WriteTissueOutputSet(TissueRun* run, const std::string& dir, const TissuePlotter& plotter,
                                 const Provenance* provenance);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_JOBS_H_
