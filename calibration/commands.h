// The calibration commands as library calls (docs/calibration.md): what
// `rtwin synth-recording` and `rtwin calibrate kinematics | dynamics |
// tissue` do, for the CLI layer (cli/calibration_commands.cc) and the Python
// package (python/src/calibration_bindings.cc) alike.
//
// Each Run* function takes plain options (SI units), computes every output in
// memory and returns them: the report as JSON and the files of the set by
// name. Nothing is written until the caller asks (Write), and then the whole
// set goes into place in one step (rtw::OutputFolder): a failed run or write
// leaves the earlier set whole. Bad options throw std::invalid_argument, bad
// input files rtw::InputError (file:line:column), a result that is no result
// (a non-converged kinematic fit, a calibrated MJCF failing its consistency
// check) std::runtime_error.
//
// Paths are taken as given: the caller resolves the default model (the
// bundled rtw_arm.xml; the CLI from its resource folder, Python from
// rtwin.MJCF_DIR). The tissue plot needs a Python interpreter, so the caller
// draws it (TissueRun::Write's plotter) from curves.json inside the set's
// temporary folder, before the one commit.
#ifndef RTW_CALIBRATION_COMMANDS_H_
#define RTW_CALIBRATION_COMMANDS_H_

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "calibration/dynamics.h"
#include "calibration/kinematic_calibration.h"
#include "calibration/mjcf_writer.h"
#include "calibration/recording.h"
#include "calibration/tissue.h"
#include "src/geometry.h"
#include "src/base/output.h"
#include "src/se3.h"

namespace rtw::calibration {

// A callback for progress lines (without a trailing newline); may be empty.
using ProgressFn = std::function<void(const std::string&)>;

// The arm a command calibrates: its model file, prefix ("" for rtw_arm.xml,
// "left_" / "right_" in a scene), geometry and wrist coupling as the
// compiled model has them.
struct CalibrationArm {
  std::string model_path, prefix;
  SlaveGeometry geometry;
  Eigen::Matrix3d coupling;
};

// Loads `model_path` and picks the arm: `arm` "" for a one-arm model, else
// "left" or "right". Throws std::invalid_argument naming the model when it
// has no RTW arm, two arms and no `arm`, or no arm of that name.
CalibrationArm LoadCalibrationArm(const std::string& model_path, const std::string& arm);

// The files of one command (docs/formats.md, "Outputs"), written into a
// temporary folder next to `dir` and swapped into place by Commit(); destroyed
// uncommitted, it leaves nothing.
class OutputSet {
 public:
  // `command` goes into the set's marker file ("rtwin calibrate kinematics").
  OutputSet(const std::string& dir, const std::string& command);
  // Writes `name` (a file name inside the set) now, into the temporary
  // folder; throws std::runtime_error on a write error.
  void Add(const std::string& name, const std::string& content);
  // Where `name` goes inside the temporary folder (for files another program
  // writes: the plot).
  std::string Path(const std::string& name);
  void Commit();

 private:
  OutputFolder folder_;
  std::map<std::string, std::string> paths_;  // name -> path in the temporary folder
};

struct OutputFile {
  std::string name, content;
};

// A finished command: its report and files, not yet written.
struct CommandOutput {
  std::string command;  // the marker's "rtwin calibrate kinematics", ...
  // report.json as a value (synth-recording: truth.json).
  nlohmann::json report;
  std::vector<OutputFile> files;  // every file of the set, in writing order
  // Writes the files into the folder `dir` as one set.
  void Write(const std::string& dir) const;
};

// `rtwin synth-recording`: a synthetic recording with known truth.
struct SynthRecordingOptions {
  std::string model;  // MJCF of the twin (required)
  std::string arm;    // "" (one-arm model), "left" or "right"
  std::uint64_t seed = 1;
  // Kinematic recording.
  int samples = 300;                      // poses, 12..1e6
  double sigma_position = 0.25e-3;        // tracker noise per axis, m (0..0.01)
  double sigma_orientation = 0.25 * kPi / 180;  // rad (0..10 deg)
  double outliers = 0.02;                 // fraction of gross outliers (0..0.5)
  std::string perturb;                    // JSON {name or group: sigma (SI)}, or ""
  std::string leg_units = "counts";       // leg columns: "counts" or "m"
  bool orientation = true;                // the tracker reports orientation
  // A dynamic recording instead (commands and joints at the model timestep).
  bool dynamics = false;
  double duration = 2.0;  // s, 0.2..60
};

struct SynthRecordingRun : CommandOutput {  // files: recording.csv, truth.json
  int samples = 0, outliers = 0;
};

SynthRecordingRun RunSynthRecording(const SynthRecordingOptions& options);

// `rtwin calibrate kinematics`.
struct KinematicsCommandOptions {
  std::string data;   // recording CSV (required)
  std::string model;  // MJCF of the twin (required)
  std::string arm;    // "" (one-arm model), "left" or "right"
  // Parameters held at nominal: names or groups (A, B2, coupling, ...).
  std::vector<std::string> freeze;
  double heldout = 0.2;  // fraction held out for validation, 0..0.9
  std::uint64_t seed = 1;  // of the held-out split
  std::string loss = "cauchy";  // robust loss: cauchy, huber or none
  double loss_scale = 4.0;      // whitened units, > 0
  double rank_tolerance = 1e-6;  // relative singular value counted as zero, 1e-15..0.1
  // Tracker noise when the recording does not state it (default 2.5e-4 m,
  // 0.25 deg), > 0.
  std::optional<double> sigma_position;     // m
  std::optional<double> sigma_orientation;  // rad
  int threads = 1;           // Ceres threads, 1..256
  int max_iterations = 100;  // per stage, 1..1e5; a final stage that does not
                             // converge is an error
  bool verbose = false;      // Ceres' full reports into result.ceres_report
  ProgressFn progress;
};

struct KinematicsRun : CommandOutput {  // report.json, scene_calibrated.xml, calibrated.urdf
  KinematicCalibrationResult result;
  MjcfCheck check;
};

// Throws std::runtime_error (naming the data file) when Ceres' final stage
// ends other than CONVERGENCE, or the calibrated MJCF fails its check.
KinematicsRun RunKinematicCalibration(const KinematicsCommandOptions& options);

// `rtwin calibrate dynamics`.
struct DynamicsCommandOptions {
  std::string data;   // recording CSV with cmd_* columns (required)
  std::string model;  // MJCF of the twin (required)
  std::string arm;    // "" (one-arm model), "left" or "right"
  std::vector<std::string> freeze;  // leg.damping, leg, motor, cable, ...
  double segment = 0.1;  // shooting segment length, s (0.01..10)
  int threads = 2;       // parallel rollouts, 1..256
  bool verbose = false;  // Ceres' full report into result.ceres_report
  ProgressFn progress;
};

struct DynamicsRun : CommandOutput {  // report.json, scene_calibrated.xml
  DynamicsResult result;
};

// Throws std::runtime_error when the written MJCF loses an identified value.
DynamicsRun RunDynamicCalibration(const DynamicsCommandOptions& options);

// `rtwin calibrate tissue`.
struct TissueCommandOptions {
  std::vector<std::string> curves;  // phantom-database or displacement,force CSVs
  std::string law;                  // "" or "thigh-skin" (instead of curves)
  std::string test = "compression";  // or "indentation"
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
  // Draws `png` from `json` (both inside the temporary folder); returns ""
  // or why the plot was skipped.
  using Plotter = std::function<std::string(const std::string& json, const std::string& png)>;
  // Writes curves.json, fit.png (when plot, through `plotter`) and
  // report.json into `dir` as one set. A skipped plot is recorded in report
  // ("plot": null, "plot_skipped": why) and returned; "" when it was drawn or
  // not asked for.
  std::string Write(const std::string& dir, const Plotter& plotter);
};

TissueRun RunTissueCalibration(const TissueCommandOptions& options);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_COMMANDS_H_
