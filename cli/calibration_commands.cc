// rtwin synth-recording and rtwin calibrate {kinematics, dynamics, tissue}
// (docs/calibration.md): the flags, their words and the progress lines of the
// commands. What they compute and write is the calibration library's
// (calibration/jobs.h): all outputs in memory first, then one atomic write, so
// a failed run leaves nothing half-written.
#include "cli/calibration_commands.h"

#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "cli/common.h"
#include "rtwin/calibration/jobs.h"

namespace rtw::cli {
namespace {

using namespace rtw::calibration;  // NOLINT: the command file of this library

void Progress(const std::string& message) { std::fprintf(stderr, "rtwin: %s\n", message.c_str()); }

// After the set is written: a fit whose answer is not usable is exit status
// 3 with its first reason (calibration/fit_status.h); `hint` is appended.
void RequireUsable(const FitAssessment& fit, const std::string& out, const std::string& hint = "") {
  if (fit.usable()) return;
  throw UnusableResultError(fmt::format("fit not usable ({}): {}{}; see {}/report.json",
                                        FitStatusName(fit.status), fit.Summary(), hint, out));
}

// The --arm word; none when not given.
std::optional<ArmSide> ArmOption(const std::string& word) {
  if (word.empty()) return std::nullopt;
  return ParseArmSide(word, "--arm");
}

void AddSynthCommand(CLI::App* app, const Provenance* provenance) {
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
  cmd->add_option("--seed", a->seed, "Random seed (reproducible output), in [0, 2^64 - 1]")->required();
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
  cmd->callback([a, provenance] {
    SynthRecordingOptions o;
    o.model = a->model.empty() ? DefaultArm() : a->model;
    o.arm = ArmOption(a->arm);
    o.seed = a->seed;
    o.samples = a->samples;
    o.sigma_position = a->noise * 1e-3;
    o.sigma_orientation = a->noise * kPi / 180;
    o.outliers = a->outliers;
    o.perturb = a->perturb;
    o.leg_units = ParseLegUnits(a->leg_units, "--leg-units");
    o.orientation = !a->no_orientation;
    o.dynamics = a->dynamics;
    o.duration = a->duration;
    const SynthRecordingRun run = RunSynthRecording(o);
    WriteOutputSet(run, a->out, provenance);
    if (a->dynamics) {
      Progress(fmt::format("wrote {}/recording.csv ({} samples, dynamics) and truth.json", a->out,
                           run.samples));
    } else {
      Progress(fmt::format("wrote {}/recording.csv ({} samples, {} outliers) and {}/truth.json",
                           a->out, run.samples, run.outliers, a->out));
    }
  });
}

void AddDynamicsCommand(CLI::App* calibrate, const Provenance* provenance) {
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
  cmd->callback([a, provenance] {
    DynamicsJobOptions o;
    o.data = a->data;
    o.model = a->model.empty() ? DefaultArm() : a->model;
    o.arm = ArmOption(a->arm);
    o.freeze = a->freeze;
    o.segment = a->segment;
    o.threads = a->threads;
    o.verbose = a->verbose;
    o.progress = Progress;
    const DynamicsRun run = RunDynamicCalibration(o);
    if (a->verbose) std::fprintf(stderr, "%s\n", run.result.ceres_report.c_str());
    WriteOutputSet(run, a->out, provenance);
    if (!run.result.fit.usable()) {
      Progress(fmt::format("wrote {}/report.json (no scene_calibrated.xml)", a->out));
      RequireUsable(run.result.fit, a->out);
    }
    Progress(fmt::format("wrote {}/report.json and scene_calibrated.xml", a->out));
  });
}

void AddKinematicsCommand(CLI::App* calibrate, const Provenance* provenance) {
  struct Args {
    std::string data, out, model, arm, loss = "cauchy";
    std::vector<std::string> freeze;
    double heldout = 0.2, loss_scale = 4.0, rank_tolerance = 1e-6;
    double sigma_position = -1, sigma_orientation = -1;
    std::uint64_t seed = 1;
    int threads = 1, max_iterations = 100;
    bool verbose = false, solver_progress = false;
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
  cmd->add_option("--seed", a->seed, "Seed of the held-out split, in [0, 2^64 - 1]");
  cmd->add_option("--loss", a->loss, "Robust loss: cauchy, huber or none")
      ->check(CLI::IsMember({"cauchy", "huber", "none"}));
  cmd->add_option("--loss-scale", a->loss_scale, "Robust loss scale, whitened units (4)")
      ->check(PositiveUpTo(1e3));
  cmd->add_option("--rank-tolerance", a->rank_tolerance,
                  "Relative singular value counted as zero (1e-6)")
      ->check(CLI::Range(1e-15, 1e-1));
  cmd->add_option("--sigma-position", a->sigma_position,
                  "Tracker position noise (m) if the recording does not state it (2.5e-4)")
      ->check(PositiveUpTo(0.1));
  cmd->add_option("--sigma-orientation", a->sigma_orientation,
                  "Tracker orientation noise (rad) if not stated (0.25 deg)")
      ->check(PositiveUpTo(1));
  cmd->add_option("--threads", a->threads, "Ceres threads (1)")->check(CLI::Range(1, 256));
  cmd->add_option("--max-iterations", a->max_iterations,
                  "Ceres iterations per stage (100); a final stage that does not converge "
                  "is an error")
      ->check(CLI::Range(1, 100000));
  cmd->add_flag("--verbose", a->verbose, "Print Ceres' full reports");
  cmd->add_flag("--solver-progress", a->solver_progress,
                "Print a line per Ceres iteration of every stage (cost, gradient, step) on stderr");
  cmd->callback([a, provenance] {
    KinematicsJobOptions o;
    o.data = a->data;
    o.model = a->model.empty() ? DefaultArm() : a->model;
    o.arm = ArmOption(a->arm);
    o.freeze = a->freeze;
    o.heldout = a->heldout;
    o.seed = a->seed;
    o.loss = ParseLossType(a->loss, "--loss");
    o.loss_scale = a->loss_scale;
    o.rank_tolerance = a->rank_tolerance;
    if (a->sigma_position > 0) o.sigma_position = a->sigma_position;
    if (a->sigma_orientation > 0) o.sigma_orientation = a->sigma_orientation;
    o.threads = a->threads;
    o.max_iterations = a->max_iterations;
    o.verbose = a->verbose;
    o.solver_progress = a->solver_progress;
    o.progress = Progress;
    const KinematicsRun run = RunKinematicCalibration(o);
    const KinematicCalibrationResult& r = run.result;
    if (a->verbose) std::fprintf(stderr, "%s\n", r.ceres_report.c_str());
    WriteOutputSet(run, a->out, provenance);
    if (!r.fit.usable()) {
      Progress(fmt::format("wrote {}/report.json (no scene_calibrated.xml, calibrated.urdf)",
                           a->out));
      RequireUsable(r.fit, a->out,
                    r.termination == ceres::NO_CONVERGENCE
                        ? " (raise " + FlagOfField("max_iterations") + ")"
                        : "");
    }
    Progress(fmt::format(
        "position rms {:.3f} -> {:.3f} mm (held out {:.3f} -> {:.3f} mm); wrote {}/report.json, "
        "scene_calibrated.xml, calibrated.urdf",
        1e3 * r.fit_before.rms_position, 1e3 * r.fit_after.rms_position,
        1e3 * r.heldout_before.rms_position, 1e3 * r.heldout_after.rms_position, a->out));
  });
}

// Runs scripts/plot_calibration.py JSON PNG, PNG inside the output set's
// temporary folder (the set's commit puts it in place). Returns an empty
// string on success, else why the plot was skipped (WriteTissueOutputSet then
// removes what the script left).
std::string RunPlot(const std::string& python_option, const std::string& json,
                    const std::string& png) {
  std::string why;
  if (!RunPlotScript(PlotPython(python_option), ScriptPath("plot_calibration.py"), {json, png},
                     &why)) {
    return why;
  }
  return "";
}

void AddTissueCommand(CLI::App* calibrate, const Provenance* provenance) {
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
  cmd->add_option("--max-depth", a->max_depth, "Indentation: fit up to this depth, m (0.002); 1.15 x it at most 90% of --pad-thickness")
      ->check(CLI::Range(1e-5, 0.03));
  cmd->add_option("--law-depth", a->law_depth,
                  "--law: sample the law up to this depth, m (0.010)")
      ->check(CLI::Range(1e-4, 0.03));
  cmd->add_option("--poisson", a->poisson, "Poisson ratio prior (0.45, the twin's pad)")
      ->check(CLI::Range(0.0, 0.499));
  cmd->add_option("--damping", a->damping, "Damping prior, s (0.002)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--young", a->young, "Young's modulus start, Pa (50e3)")
      ->check(PositiveUpTo(1e9));
  cmd->add_option("--height", a->height, "Specimen height, m (default: from the file, 0.03); 1.15 x the curve at most 90% of it")
      ->check(CLI::Range(1e-3, 1.0));
  cmd->add_option("--diameter", a->diameter, "Specimen diameter, m (from the file, 0.05); bounded work: see --cells")
      ->check(CLI::Range(1e-3, 1.0));
  cmd->add_option("--rate", a->rate,
                  "Speed of the real test, m/s (default: from the time column; 0: quasi-static)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--pad-size", a->pad_size, "Indentation pad side, m (0.06)")
      ->check(CLI::Range(1e-3, 1.0));
  cmd->add_option("--pad-thickness", a->pad_thickness, "Indentation pad thickness, m (0.02); 1.15 x the curve at most 90% of it")
      ->check(CLI::Range(1e-3, 1.0));
  cmd->add_option("--punch-size", a->punch_size, "Flat square punch side, m (0.02), smaller than --pad-size and at least one cell (--pad-size / --cells)")
      ->check(CLI::Range(1e-3, 1.0));
  cmd->add_option("--cells", a->cells, "Indentation: cells across the pad (6). Bounded work: one simulation is at most 1e6 vertex-steps (vertices x ramp steps; the timestep is 1 ms or less for a stiff, fine rig), else refused")
      ->check(CLI::Range(2, 16));
  cmd->add_option("--ramp-time", a->ramp_time,
                  "Simulated ramp duration, s (compression 1.0, indentation 0.3)")
      ->check(CLI::Range(0.05, 20.0));
  cmd->add_option("--python", a->python, "Python with matplotlib for the plot (.venv/bin/python)");
  cmd->add_flag("--no-plot", a->no_plot, "Skip the PNG plot");
  cmd->add_flag("--verbose", a->verbose, "Print Ceres' full report");
  cmd->callback([a, provenance] {
    if (a->curves.empty() == a->law.empty()) {
      throw std::invalid_argument("calibrate tissue: give --curve FILE... or --law thigh-skin");
    }
    TissueJobOptions o;
    o.curves = a->curves;
    if (!a->law.empty()) o.law = ParseTissueLaw(a->law, "--law");
    o.test = ParseTissueTest(a->test, "--test");
    o.max_strain = a->max_strain;
    o.max_depth = a->max_depth;
    o.law_depth = a->law_depth;
    o.poisson = a->poisson;
    o.damping = a->damping;
    o.young = a->young;
    if (a->height > 0) o.height = a->height;
    if (a->diameter > 0) o.diameter = a->diameter;
    if (a->rate >= 0) o.rate = a->rate;
    o.pad_size = a->pad_size;
    o.pad_thickness = a->pad_thickness;
    o.punch_size = a->punch_size;
    o.cells = a->cells;
    if (a->ramp_time > 0) o.ramp_time = a->ramp_time;
    o.plot = !a->no_plot;
    o.verbose = a->verbose;
    o.progress = Progress;
    TissueRun run = RunTissueCalibration(o);
    const TissueFitResult& r = run.result;
    if (a->verbose) std::fprintf(stderr, "%s\n", r.ceres_report.c_str());
    const std::string why = WriteTissueOutputSet(&run, a->out, [&](const std::string& json, const std::string& png) {
      return RunPlot(a->python, json, png);
    }, provenance);
    if (!why.empty()) Progress("warning: plot skipped: " + why);
    RequireUsable(r.fit, a->out);
    Progress(fmt::format("young_modulus {:.4g} kPa (sigma {:.2g} kPa); wrote {}/report.json{}",
                         1e-3 * r.material.young,
                         r.parameters[0].sigma ? 1e-3 * *r.parameters[0].sigma : 0.0, a->out,
                         why.empty() && !a->no_plot ? ", fit.png" : ""));
  });
}

}  // namespace

void AddCalibrationCommands(CLI::App* app, const Provenance* provenance) {
  AddSynthCommand(app, provenance);
  CLI::App* calibrate =
      app->add_subcommand("calibrate", "Calibrate the twin against recorded data");
  calibrate->require_subcommand(1);
  AddKinematicsCommand(calibrate, provenance);
  AddDynamicsCommand(calibrate, provenance);
  AddTissueCommand(calibrate, provenance);
}

}  // namespace rtw::cli
