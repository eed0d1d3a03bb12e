// rtwin synth-recording and rtwin calibrate {kinematics, dynamics, tissue}
// (docs/calibration.md). Every command computes all its outputs in memory,
// then writes them atomically: a failed run leaves nothing half-written.
#include "cli/calibration_commands.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "calibration/dynamics.h"
#include "cli/common.h"
#include "calibration/kinematic_calibration.h"
#include "calibration/mjcf_writer.h"
#include "calibration/recording.h"
#include "calibration/synthetic_recording.h"
#include "calibration/tissue.h"
#include "src/csv.h"
#include "src/output.h"
#include "src/urdf_export.h"
#include "twin/arm_binding.h"
#include "twin/model.h"

namespace rtw::cli {
namespace {

using namespace rtw::calibration;  // NOLINT: the command file of this library

// The twin's arm: its model file, prefix, geometry and coupling.
struct Arm {
  std::string model_path, prefix;
  SlaveGeometry geometry;
  Eigen::Matrix3d coupling;
};

Arm LoadArm(const std::string& model_path, const std::string& arm_name) {
  Arm a;
  a.model_path = model_path.empty() ? DefaultArm() : model_path;
  const twin::ModelPtr m = twin::LoadModel(a.model_path);
  const std::vector<std::string> prefixes = twin::ArmPrefixes(m.get());
  if (prefixes.empty()) throw std::invalid_argument(a.model_path + ": no RTW arm in this model");
  if (arm_name.empty()) {
    if (prefixes.size() != 1) {
      throw std::invalid_argument(a.model_path + ": the model has two arms; pass --arm left|right");
    }
    a.prefix = prefixes[0];
  } else {
    a.prefix = arm_name + "_";
    if (std::find(prefixes.begin(), prefixes.end(), a.prefix) == prefixes.end()) {
      throw std::invalid_argument(fmt::format("{}: no arm '{}'", a.model_path, arm_name));
    }
  }
  const twin::ArmBinding binding = twin::BindArm(m.get(), a.prefix);
  a.geometry = twin::GeometryFromModel(m.get(), binding);
  a.coupling = binding.coupling;
  return a;
}

void Progress(const std::string& message) { std::fprintf(stderr, "rtwin: %s\n", message.c_str()); }

// The files of one command, written into a temporary folder and swapped into
// place as one step at the end (rtw::OutputFolder; docs/formats.md,
// "Outputs"): an interrupted or failed run leaves the earlier set whole.
class OutputSet {
 public:
  OutputSet(const std::string& dir, const std::string& command) : folder_(dir, command) {}
  // Writes `name` (a file name inside the set) now, into the temporary folder.
  void Add(const std::string& name, const std::string& content) {
    const std::string path = folder_.File(name);
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << content;
    out.flush();
    if (!out) {
      throw std::runtime_error(fmt::format("{}/{}: write failed", folder_.path(), name));
    }
  }
  // Where `name` goes inside the temporary folder (for files another program
  // writes, the plot).
  std::string Path(const std::string& name) { return folder_.File(name); }
  void Commit() { folder_.Commit(); }

 private:
  OutputFolder folder_;
};

void AddSynthCommand(CLI::App* app) {
  struct Args {
    std::uint64_t seed = 1;
    int samples = 300;
    double noise = 0.25;
    double outliers = 0.02;
    std::string perturb, out, model, arm, leg_units = "counts";
    bool no_orientation = false, dynamics = false;
    double duration = 2.0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app->add_subcommand(
      "synth-recording",
      "Synthetic calibration recording with known truth: the twin perturbed by known "
      "amounts, poses by IK, encoder quantisation, tracker noise and outliers");
  cmd->add_option("--seed", a->seed, "Random seed (reproducible output)")->required();
  cmd->add_option("--samples", a->samples, "Number of poses")->check(CLI::Range(12, 1000000));
  cmd->add_option("--noise-tracker", a->noise,
                  "Tracker noise per axis: M mm in position and M deg in orientation "
                  "(default 0.25)")
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_option("--outliers", a->outliers, "Fraction of gross tracker outliers (0.02)")
      ->check(CLI::Range(0.0, 0.5));
  cmd->add_option("--perturb", a->perturb,
                  "JSON {name or group: sigma (SI)} over the default perturbation");
  cmd->add_option("--model", a->model, "MJCF of the twin (default: mjcf/rtw/rtw_arm.xml)");
  cmd->add_option("--arm", a->arm, "Arm of a two-arm scene: left or right");
  cmd->add_option("--leg-units", a->leg_units, "Leg readings as encoder 'counts' or 'm'")
      ->check(CLI::IsMember({"counts", "m"}));
  cmd->add_flag("--no-orientation", a->no_orientation,
                "The tracker reports positions only");
  cmd->add_flag("--dynamics", a->dynamics,
                "A dynamic recording instead: the arm with perturbed damping, friction, "
                "armature, gains and cable stiffness follows an excitation through its servo; "
                "commands and joints at the model timestep");
  cmd->add_option("--duration", a->duration, "--dynamics: recording length, s (2)")
      ->check(CLI::Range(0.2, 60.0));
  cmd->add_option("--out", a->out, "Output directory: recording.csv, truth.json")->required();
  cmd->callback([a] {
    const Arm arm = LoadArm(a->model, a->arm);
    if (a->dynamics) {
      const twin::ModelPtr m = twin::LoadModel(arm.model_path);
      const twin::ArmBinding binding = twin::BindArm(m.get(), arm.prefix);
      const DynamicParameters nominal = ReadDynamics(m.get(), binding);
      const DynamicParameters truth = PerturbDynamics(nominal, a->seed);
      Recording rec = SynthesizeDynamicsRecording(m.get(), arm.prefix, truth, a->seed, a->duration);
      rec.arm = a->arm;
      nlohmann::json t;
      t["command"] = "rtwin synth-recording --dynamics";
      t["seed"] = a->seed;
      t["samples"] = rec.samples.size();
      nlohmann::json params = nlohmann::json::object(), nom = nlohmann::json::object();
      const auto tv = truth.ToArray(), nv = nominal.ToArray();
      for (int k = 0; k < kNumDynamic; ++k) {
        params[DynamicNames()[k]] = tv[k];
        nom[DynamicNames()[k]] = nv[k];
      }
      t["parameters"] = params;
      t["nominal"] = nom;
      OutputSet out(a->out, "rtwin synth-recording --dynamics");
      out.Add("recording.csv", RecordingCsv(rec));
      out.Add("truth.json", t.dump(2) + "\n");
      out.Commit();
      Progress(fmt::format("wrote {}/recording.csv ({} samples, dynamics) and truth.json", a->out,
                           rec.samples.size()));
      return;
    }
    SynthOptions o;
    o.seed = a->seed;
    o.samples = a->samples;
    o.sigma_position = a->noise * 1e-3;
    o.sigma_orientation = a->noise * kPi / 180;
    o.outlier_fraction = a->outliers;
    o.orientation = !a->no_orientation;
    o.leg_units = a->leg_units == "m" ? LegUnits::kMeters : LegUnits::kCounts;
    o.nominal = NominalParameters(arm.geometry, arm.coupling);
    o.coupling = arm.coupling;
    if (!a->perturb.empty()) o.perturbation = LoadPerturbation(a->perturb);
    SynthResult r = SynthesizeRecording(o);
    r.recording.arm = a->arm;
    std::vector<int> lines;
    const std::string csv = RecordingCsv(r.recording, &lines);
    // Lines of the outliers in the written file, for comparison with reports.
    nlohmann::json truth = TruthJson(r, o);
    nlohmann::json outlier_lines = nlohmann::json::array();
    for (int k : r.outlier_samples) outlier_lines.push_back(lines[k]);
    truth["outlier_lines"] = outlier_lines;
    const std::string rec_path = a->out + "/recording.csv";
    OutputSet out(a->out, "rtwin synth-recording");
    out.Add("recording.csv", csv);
    out.Add("truth.json", truth.dump(2) + "\n");
    out.Commit();
    Progress(fmt::format("wrote {} ({} samples, {} outliers) and {}/truth.json", rec_path,
                         r.recording.samples.size(), r.outlier_samples.size(), a->out));
  });
}

void AddDynamicsCommand(CLI::App* calibrate) {
  struct Args {
    std::string data, out, model, arm;
    std::vector<std::string> freeze;
    double segment = 0.1;
    int threads = 2;
    bool verbose = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = calibrate->add_subcommand(
      "dynamics",
      "Dynamic identification with the MuJoCo twin in the loop: damping, friction loss, "
      "armature, gains, cable stiffness from joint trajectories under recorded commands");
  cmd->add_option("--data", a->data, "Recording CSV with cmd_* columns (docs/calibration.md)")
      ->required();
  cmd->add_option("--out", a->out, "Output directory: report.json, scene_calibrated.xml")
      ->required();
  cmd->add_option("--model", a->model,
                  "MJCF of the twin (default: mjcf/rtw/rtw_arm.xml; e.g. the kinematic "
                  "calibration's scene_calibrated.xml)");
  cmd->add_option("--arm", a->arm, "Arm of a two-arm scene: left or right");
  cmd->add_option("--freeze", a->freeze,
                  "Hold parameters at the model's values (leg.damping, leg, motor, cable, ...)");
  cmd->add_option("--segment", a->segment, "Shooting segment length, s (0.1)")
      ->check(CLI::Range(0.01, 10.0));
  cmd->add_option("--threads", a->threads, "Parallel rollouts (2)")->check(CLI::Range(1, 256));
  cmd->add_flag("--verbose", a->verbose, "Print Ceres' full report");
  cmd->callback([a] {
    const Arm arm = LoadArm(a->model, a->arm);
    const Recording rec = ReadRecording(a->data);
    const twin::ModelPtr m = twin::LoadModel(arm.model_path);
    DynamicsOptions o;
    o.segment = a->segment;
    o.threads = a->threads;
    o.freeze = a->freeze;
    o.verbose = a->verbose;
    o.progress = Progress;
    const DynamicsResult r = IdentifyDynamics(m.get(), arm.prefix, rec, o);
    if (a->verbose) std::fprintf(stderr, "%s\n", r.ceres_report.c_str());
    MjcfCalibration mc;
    const DynamicParameters& p = r.calibrated;
    for (int i = 1; i <= 3; ++i) {
      mc.joints.push_back({fmt::format("leg{}", i), p.leg_damping, p.leg_frictionloss,
                           p.leg_armature});
      mc.joints.push_back({fmt::format("wrist_motor{}", i), p.motor_damping, std::nullopt,
                           std::nullopt});
      mc.actuator_gear.push_back({fmt::format("leg{}", i), p.leg_gear});
    }
    mc.cable_timeconst = p.cable_timeconst;
    mc.comment = fmt::format(" Dynamics identified by rtwin calibrate dynamics from {} ", a->data);
    const std::string xml = CalibratedMjcf(arm.model_path, arm.prefix, mc);
    // The written model carries the identified values.
    const twin::ModelPtr written = twin::LoadModelFromString(xml, "scene_calibrated.xml");
    const DynamicParameters back =
        ReadDynamics(written.get(), twin::BindArm(written.get(), arm.prefix));
    const auto want = p.ToArray(), got = back.ToArray();
    for (int k = 0; k < kNumDynamic; ++k) {
      if (std::abs(want[k] - got[k]) > 1e-9 * std::max(1.0, std::abs(want[k]))) {
        throw std::runtime_error(fmt::format("the written MJCF lost {}", DynamicNames()[k]));
      }
    }
    nlohmann::json report = DynamicsReportJson(r, a->data);
    report["model"] = arm.model_path;
    report["arm"] = arm.prefix;
    OutputSet out(a->out, "rtwin calibrate dynamics");
    out.Add("report.json", report.dump(2) + "\n");
    out.Add("scene_calibrated.xml", xml);
    out.Commit();
    Progress(fmt::format("wrote {}/report.json and scene_calibrated.xml", a->out));
  });
}

void AddKinematicsCommand(CLI::App* calibrate) {
  struct Args {
    std::string data, out, model, arm, loss = "cauchy";
    std::vector<std::string> freeze;
    double heldout = 0.2, loss_scale = 4.0, rank_tolerance = 1e-6;
    double sigma_position = -1, sigma_orientation = -1;
    std::uint64_t seed = 1;
    int threads = 1, max_iterations = 100;
    bool verbose = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = calibrate->add_subcommand(
      "kinematics",
      "Kinematic calibration from tracked marker poses: report.json, scene_calibrated.xml, "
      "calibrated.urdf");
  cmd->add_option("--data", a->data, "Recording CSV (docs/calibration.md)")->required();
  cmd->add_option("--out", a->out, "Output directory")->required();
  cmd->add_option("--model", a->model, "MJCF of the twin (default: mjcf/rtw/rtw_arm.xml)");
  cmd->add_option("--arm", a->arm, "Arm of a two-arm scene: left or right");
  cmd->add_option("--freeze", a->freeze,
                  "Hold parameters at nominal: names or groups (A, B2, coupling, offset.motor, "
                  "tool.r, registration, ...)");
  cmd->add_option("--heldout", a->heldout, "Fraction held out for validation (0.2)")
      ->check(CLI::Range(0.0, 0.9));
  cmd->add_option("--seed", a->seed, "Seed of the held-out split");
  cmd->add_option("--loss", a->loss, "Robust loss: cauchy, huber or none")
      ->check(CLI::IsMember({"cauchy", "huber", "none"}));
  cmd->add_option("--loss-scale", a->loss_scale, "Robust loss scale, whitened units (4)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--rank-tolerance", a->rank_tolerance,
                  "Relative singular value counted as zero (1e-6)")
      ->check(CLI::Range(1e-15, 1e-1));
  cmd->add_option("--sigma-position", a->sigma_position,
                  "Tracker position noise (m) if the recording does not state it (2.5e-4)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--sigma-orientation", a->sigma_orientation,
                  "Tracker orientation noise (rad) if not stated (0.25 deg)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--threads", a->threads, "Ceres threads (1)")->check(CLI::Range(1, 256));
  cmd->add_option("--max-iterations", a->max_iterations,
                  "Ceres iterations per stage (100); a final stage that does not converge "
                  "is an error")
      ->check(CLI::Range(1, 100000));
  cmd->add_flag("--verbose", a->verbose, "Print Ceres' full reports");
  cmd->callback([a] {
    for (const std::string& key : a->freeze) MatchParameters(key);  // validate first
    const Arm arm = LoadArm(a->model, a->arm);
    const Recording rec = ReadRecording(a->data);
    KinematicCalibrationOptions o;
    o.nominal = NominalParameters(arm.geometry, arm.coupling);
    o.heldout_fraction = a->heldout;
    o.seed = a->seed;
    o.loss = a->loss == "none" ? LossType::kNone
             : a->loss == "huber" ? LossType::kHuber
                                  : LossType::kCauchy;
    o.loss_scale = a->loss_scale;
    o.rank_tolerance = a->rank_tolerance;
    o.freeze = a->freeze;
    if (a->sigma_position > 0) o.sigma_position = a->sigma_position;
    if (a->sigma_orientation > 0) o.sigma_orientation = a->sigma_orientation;
    o.num_threads = a->threads;
    o.max_iterations = a->max_iterations;
    o.verbose = a->verbose;
    o.progress = Progress;
    Progress(fmt::format("{}: {} samples", a->data, rec.samples.size()));
    const KinematicCalibrationResult r = CalibrateKinematics(rec, o);
    if (a->verbose) std::fprintf(stderr, "%s\n", r.ceres_report.c_str());
    if (r.termination != ceres::CONVERGENCE) {
      // Nothing is written: a calibration Ceres did not finish is no result.
      throw std::runtime_error(fmt::format(
          "{}: the final least-squares stage ended with {} after {} iterations{}", a->data,
          ceres::TerminationTypeToString(r.termination), r.iterations,
          r.termination == ceres::NO_CONVERGENCE ? " (raise --max-iterations)" : ""));
    }

    // The calibrated MJCF and its consistency check.
    MjcfCalibration mc;
    mc.geometry = r.calibrated.geometry;
    mc.coupling = r.calibrated.coupling;
    const KinematicParameters& p = r.calibrated;
    mc.joint_offsets = std::array<double, 7>{p.leg_offset[0],   p.leg_offset[1],
                                             p.leg_offset[2],   p.gross_rotation_offset,
                                             p.motor_offset[0], p.motor_offset[1],
                                             p.motor_offset[2]};
    mc.comment = fmt::format(" Calibrated by rtwin calibrate kinematics from {} ", a->data);
    const std::string xml = CalibratedMjcf(arm.model_path, arm.prefix, mc);
    const twin::ModelPtr model = twin::LoadModelFromString(xml, "scene_calibrated.xml");
    const MjcfCheck check = CheckCalibratedModel(model.get(), arm.prefix, r.calibrated.geometry);
    if (!check.ok) {
      throw std::runtime_error(fmt::format(
          "the calibrated MJCF fails the consistency check (geometry {:.3g} m, wrist {:.3g} m, "
          "wrist vs calibrated FK {:.3g} m, {} samples)",
          check.geometry_error, check.wrist_error, check.wrist_error_expected, check.samples));
    }
    nlohmann::json report = KinematicReportJson(r, a->data);
    report["model"] = arm.model_path;
    report["arm"] = arm.prefix;
    report["mjcf_check"] = {{"geometry_error", check.geometry_error},
                            {"geometry_tolerance", kMjcfGeometryTolerance},
                            {"wrist_error", check.wrist_error},
                            {"wrist_error_calibrated_fk", check.wrist_error_expected},
                            {"equality_residual", check.equality_residual},
                            {"samples", check.samples},
                            {"ok", check.ok}};
    OutputSet out(a->out, "rtwin calibrate kinematics");
    out.Add("report.json", report.dump(2) + "\n");
    out.Add("scene_calibrated.xml", xml);
    out.Add("calibrated.urdf", MillirobotUrdf(r.calibrated.geometry));
    out.Commit();
    Progress(fmt::format(
        "position rms {:.3f} -> {:.3f} mm (held out {:.3f} -> {:.3f} mm); wrote {}/report.json, "
        "scene_calibrated.xml, calibrated.urdf",
        1e3 * r.fit_before.rms_position, 1e3 * r.fit_after.rms_position,
        1e3 * r.heldout_before.rms_position, 1e3 * r.heldout_after.rms_position, a->out));
  });
}

// Runs scripts/plot_calibration.py JSON PNG, PNG inside an OutputSet's
// temporary folder (the set's commit puts it in place). Returns an empty
// string on success, else why the plot was skipped.
std::string RunPlot(const std::string& python_option, const std::string& json,
                    const std::string& png) {
  std::string why;
  if (!RunPlotScript(PlotPython(python_option), ScriptPath("plot_calibration.py"), {json, png},
                     &why)) {
    std::remove(png.c_str());
    return why;
  }
  return "";
}

void AddTissueCommand(CLI::App* calibrate) {
  struct Args {
    std::vector<std::string> curves;
    std::string law, test = "compression", out, python;
    double max_strain = 0.10, max_depth = 0.002, law_depth = 0.010;
    double poisson = 0.45, damping = 0.002, young = 50e3;
    double height = -1, diameter = -1, rate = -1;
    double pad_size = 0.060, pad_thickness = 0.020, punch_size = 0.020, ramp_time = -1;
    int cells = 6;
    bool no_plot = false, verbose = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = calibrate->add_subcommand(
      "tissue",
      "Fit the flex elasticity (Young's modulus, Poisson ratio, damping) so that a simulated "
      "MuJoCo test reproduces measured force against displacement");
  cmd->add_option("--curve", a->curves,
                  "Measured curve(s): phantom-database CSV or displacement,force CSV (SI)");
  cmd->add_option("--law", a->law, "Use a published law instead of files: thigh-skin")
      ->check(CLI::IsMember({"thigh-skin"}));
  cmd->add_option("--test", a->test, "compression (between plates) or indentation (punch)")
      ->check(CLI::IsMember({"compression", "indentation"}));
  cmd->add_option("--out", a->out, "Output directory: report.json, curves.json, fit.png")
      ->required();
  cmd->add_option("--max-strain", a->max_strain,
                  "Compression: fit up to this engineering strain (0.10)")
      ->check(CLI::Range(0.005, 0.9));
  cmd->add_option("--max-depth", a->max_depth, "Indentation: fit up to this depth, m (0.002)")
      ->check(CLI::Range(1e-5, 0.03));
  cmd->add_option("--law-depth", a->law_depth,
                  "--law: sample the law up to this depth, m (0.010)")
      ->check(CLI::Range(1e-4, 0.03));
  cmd->add_option("--poisson", a->poisson, "Poisson ratio prior (0.45, the twin's pad)")
      ->check(CLI::Range(0.0, 0.499));
  cmd->add_option("--damping", a->damping, "Damping prior, s (0.002)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--young", a->young, "Young's modulus start, Pa (50e3)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--height", a->height, "Specimen height, m (default: from the file, 0.03)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--diameter", a->diameter, "Specimen diameter, m (from the file, 0.05)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--rate", a->rate,
                  "Speed of the real test, m/s (default: from the time column; 0: quasi-static)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--pad-size", a->pad_size, "Indentation pad side, m (0.06)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--pad-thickness", a->pad_thickness, "Indentation pad thickness, m (0.02)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--punch-size", a->punch_size, "Flat square punch side, m (0.02)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--cells", a->cells, "Indentation: cells across the pad (6)")
      ->check(CLI::Range(2, 16));
  cmd->add_option("--ramp-time", a->ramp_time,
                  "Simulated ramp duration, s (compression 1.0, indentation 0.3)")
      ->check(CLI::Range(0.05, 20.0));
  cmd->add_option("--python", a->python, "Python with matplotlib for the plot (.venv/bin/python)");
  cmd->add_flag("--no-plot", a->no_plot, "Skip the PNG plot");
  cmd->add_flag("--verbose", a->verbose, "Print Ceres' full report");
  cmd->callback([a] {
    if (a->curves.empty() == a->law.empty()) {
      throw std::invalid_argument("calibrate tissue: give --curve FILE... or --law thigh-skin");
    }
    std::vector<ForceCurve> curves;
    for (const std::string& path : a->curves) curves.push_back(ReadForceCurve(path));
    if (!a->law.empty()) curves.push_back(ThighSkinLaw(a->law_depth, 200));
    TissueRig rig;
    rig.test = a->test == "compression" ? TissueTest::kCompression : TissueTest::kIndentation;
    if (a->height > 0) rig.height = a->height;
    if (a->diameter > 0) rig.diameter = a->diameter;
    if (a->height > 0 || a->diameter > 0) {
      for (ForceCurve& c : curves) {
        if (a->height > 0) c.height = a->height;
        if (a->diameter > 0) c.diameter = a->diameter;
      }
    }
    if (a->rate >= 0) {
      rig.test_rate = a->rate;
      for (ForceCurve& c : curves) c.rate.reset();
    }
    rig.pad_size = a->pad_size;
    rig.pad_thickness = a->pad_thickness;
    rig.punch_size = a->punch_size;
    rig.cells_xy = a->cells;
    rig.cells_z = std::max(1, static_cast<int>(std::lround(a->cells * a->pad_thickness /
                                                           a->pad_size)));
    rig.ramp_time = a->ramp_time > 0 ? a->ramp_time
                    : rig.test == TissueTest::kCompression ? 1.0
                                                           : 0.3;
    TissueFitOptions o;
    o.max_strain = a->max_strain;
    o.max_depth = a->max_depth;
    o.prior = {a->young, a->poisson, a->damping};
    o.verbose = a->verbose;
    o.progress = Progress;
    const TissueFitResult r = FitTissue(curves, rig, o);
    if (a->verbose) std::fprintf(stderr, "%s\n", r.ceres_report.c_str());
    nlohmann::json report = TissueReportJson(r, curves);
    const std::string title =
        fmt::format("{} ({}): E = {:.4g} kPa", a->test,
                    curves.size() == 1 ? curves[0].name : std::to_string(curves.size()) + " curves",
                    1e-3 * r.material.young);
    report["plot"] = a->no_plot ? nlohmann::json(nullptr) : nlohmann::json("fit.png");
    OutputSet out(a->out, "rtwin calibrate tissue");
    out.Add("curves.json", TissuePlotJson(r, curves, title)
                               .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) +
                               "\n");
    std::string why;
    if (!a->no_plot) {
      // The plot is drawn from the set's curves.json into the set, before the
      // one commit.
      why = RunPlot(a->python, out.Path("curves.json"), out.Path("fit.png"));
      if (!why.empty()) {
        Progress("warning: plot skipped: " + why);
        report["plot"] = nullptr;
        report["plot_skipped"] = why;
      }
    }
    out.Add("report.json", report.dump(2) + "\n");
    out.Commit();
    Progress(fmt::format("young_modulus {:.4g} kPa (sigma {:.2g} kPa); wrote {}/report.json{}",
                         1e-3 * r.material.young,
                         r.parameters[0].sigma ? 1e-3 * *r.parameters[0].sigma : 0.0, a->out,
                         why.empty() && !a->no_plot ? ", fit.png" : ""));
  });
}

}  // namespace

void AddCalibrationCommands(CLI::App* app) {
  AddSynthCommand(app);
  CLI::App* calibrate =
      app->add_subcommand("calibrate", "Calibrate the twin against recorded data");
  calibrate->require_subcommand(1);
  AddKinematicsCommand(calibrate);
  AddDynamicsCommand(calibrate);
  AddTissueCommand(calibrate);
}

}  // namespace rtw::cli
