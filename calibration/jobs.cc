// The calibration jobs (calibration/jobs.h): the logic of rtwin
// synth-recording and rtwin calibrate {kinematics, dynamics, tissue}, without
// the command line.
#include "rtwin/calibration/jobs.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "rtwin/calibration/synthetic_recording.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/output.h"
#include "rtwin/src/urdf_export.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"

namespace rtw::calibration {
namespace {

// The checks CLI11 makes on the command line, for callers without one; each
// names the option's field.
// The smallest specimen, pad or punch length (m) of the tissue rig.
constexpr double kMinRigLength = 1e-3;

void CheckRange(const char* field, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi)) {
    throw OptionError(field, fmt::format("{} is out of range [{}, {}]", value, lo, hi));
  }
}
void CheckPositive(const char* field, double value) {
  if (!(value > 0 && std::isfinite(value))) {
    throw OptionError(field, fmt::format("{} must be positive", value));
  }
}
void CheckRequired(const char* field, const std::string& value) {
  if (value.empty()) throw OptionError(field, "a path is required");
}

// The word of `value` among `words`, for Parse*: else "<option>: '<word>' is
// not one of a, b".
template <typename T, std::size_t N>
T ParseWord(const std::string& word, const char* option, const std::pair<const char*, T> (&words)[N]) {
  std::string list;
  for (const auto& [w, v] : words) {
    if (word == w) return v;
    list += (list.empty() ? "" : ", ") + std::string(w);
  }
  throw std::invalid_argument(fmt::format("{}: '{}' is not one of {}", option, word, list));
}

void Report(const ProgressFn& progress, const std::string& message) {
  if (progress) progress(message);
}

std::string ReportText(const nlohmann::json& report) { return report.dump(2) + "\n"; }

// The custom text `name` of a model, "" when it has none; one line of
// printable text (it goes into a recording's metadata line).
std::string CustomText(const mjModel* m, const std::string& path, const std::string& name) {
  const int id = mj_name2id(m, mjOBJ_TEXT, name.c_str());
  if (id < 0) return "";
  const std::string text(m->text_data + m->text_adr[id]);
  for (unsigned char c : text) {
    if (c < 0x20 || c == 0x7f) {
      throw std::invalid_argument(
          fmt::format("{}: custom text '{}' must be one line of text", path, name));
    }
  }
  return text;
}

// The robot and arm a calibrated model of `arm` is of: the recording's,
// where it says (a scene's arm is stated by its prefix).
void SetIdentity(const Recording& rec, const CalibrationArm& arm, MjcfCalibration* mc) {
  mc->robot = rec.robot;
  if (arm.prefix.empty()) mc->arm = rec.arm;
}

}  // namespace

const char* ArmSideName(ArmSide side) { return side == ArmSide::kLeft ? "left" : "right"; }

ArmSide ParseArmSide(const std::string& word, const char* option) {
  static constexpr std::pair<const char*, ArmSide> kWords[] = {{"left", ArmSide::kLeft},
                                                               {"right", ArmSide::kRight}};
  return ParseWord(word, option, kWords);
}

LegUnits ParseLegUnits(const std::string& word, const char* option) {
  static constexpr std::pair<const char*, LegUnits> kWords[] = {{"counts", LegUnits::kCounts},
                                                                {"m", LegUnits::kMeters}};
  return ParseWord(word, option, kWords);
}

LossType ParseLossType(const std::string& word, const char* option) {
  static constexpr std::pair<const char*, LossType> kWords[] = {
      {"cauchy", LossType::kCauchy}, {"huber", LossType::kHuber}, {"none", LossType::kNone}};
  return ParseWord(word, option, kWords);
}

TissueTest ParseTissueTest(const std::string& word, const char* option) {
  static constexpr std::pair<const char*, TissueTest> kWords[] = {
      {"compression", TissueTest::kCompression}, {"indentation", TissueTest::kIndentation}};
  return ParseWord(word, option, kWords);
}

TissueLaw ParseTissueLaw(const std::string& word, const char* option) {
  static constexpr std::pair<const char*, TissueLaw> kWords[] = {{"thigh-skin", TissueLaw::kThighSkin}};
  return ParseWord(word, option, kWords);
}

CalibrationArm LoadCalibrationArm(const std::string& model_path, std::optional<ArmSide> arm) {
  CheckRequired("model", model_path);
  CalibrationArm a;
  a.model_path = model_path;
  const twin::ModelPtr m = twin::LoadModel(a.model_path);
  const std::vector<std::string> prefixes = twin::ArmPrefixes(m.get());
  if (prefixes.empty()) throw std::invalid_argument(a.model_path + ": no RTW arm in this model");
  if (!arm) {
    if (prefixes.size() != 1) {
      throw OptionError("arm", a.model_path + ": the model has two arms; give left or right");
    }
    a.prefix = prefixes[0];
  } else {
    a.prefix = std::string(ArmSideName(*arm)) + "_";
    if (std::find(prefixes.begin(), prefixes.end(), a.prefix) == prefixes.end()) {
      throw OptionError("arm", fmt::format("{}: no arm '{}'", a.model_path, ArmSideName(*arm)));
    }
  }
  const twin::ArmBinding binding = twin::BindArm(m.get(), a.prefix);
  a.geometry = twin::GeometryFromModel(m.get(), binding);
  a.coupling = binding.coupling;
  a.robot = CustomText(m.get(), a.model_path, a.prefix + "rtw_robot");
  if (a.prefix == "left_" || a.prefix == "right_") {
    a.side = a.prefix.substr(0, a.prefix.size() - 1);
  } else {
    a.side = CustomText(m.get(), a.model_path, a.prefix + "rtw_arm");
    if (!a.side.empty() && a.side != "left" && a.side != "right") {
      throw std::invalid_argument(fmt::format(
          "{}: custom text '{}rtw_arm': '{}' is not left or right", a.model_path, a.prefix, a.side));
    }
  }
  return a;
}

void CheckSameRobot(const Recording& rec, const std::string& data, const CalibrationArm& arm) {
  if (!rec.robot.empty() && !arm.robot.empty() && rec.robot != arm.robot) {
    throw InputError(
        data, 0, 0,
        fmt::format("metadata 'robot' is '{}', but {} is a model of robot '{}' (custom text "
                    "'{}rtw_robot'): a recording and a model of different robots",
                    rec.robot, arm.model_path, arm.robot, arm.prefix));
  }
  if (!rec.arm.empty() && !arm.side.empty() && rec.arm != arm.side) {
    const bool scene = arm.prefix == "left_" || arm.prefix == "right_";
    throw InputError(
        data, 0, 0,
        fmt::format("metadata 'arm' is '{}', but the arm of {} being calibrated is '{}' ({}): a "
                    "recording and a model of different arms",
                    rec.arm, arm.model_path, arm.side,
                    scene ? "arm" : "custom text '" + arm.prefix + "rtw_arm'"));
  }
}

namespace {

// The files of one job in a temporary folder next to `dir`, swapped into
// place by Commit(); destroyed uncommitted, it leaves nothing.
class OutputSet {
 public:
  // `command` goes into the set's marker file ("rtwin calibrate kinematics").
  OutputSet(const std::string& dir, const std::string& command, const Provenance* provenance)
      : folder_(dir, command, provenance) {}
  // Writes `name` now, into the temporary folder.
  void Add(const std::string& name, const std::string& content) {
    std::ofstream out(Path(name), std::ios::binary | std::ios::trunc);
    out << content;
    out.flush();
    if (!out) throw std::runtime_error(fmt::format("{}/{}: write failed", folder_.path(), name));
  }
  // Where `name` goes inside the temporary folder (registered once: the
  // marker lists each file once).
  std::string Path(const std::string& name) {
    auto it = paths_.find(name);
    if (it == paths_.end()) it = paths_.emplace(name, folder_.File(name)).first;
    return it->second;
  }
  void Commit() { folder_.Commit(); }

 private:
  OutputFolder folder_;
  std::map<std::string, std::string> paths_;  // name -> path in the temporary folder
};

}  // namespace

void WriteOutputSet(const JobOutput& output, const std::string& dir, const Provenance* provenance) {
  OutputSet out(dir, output.command, provenance);
  for (const OutputFile& f : output.files) out.Add(f.name, f.content);
  out.Commit();
}

SynthRecordingRun RunSynthRecording(const SynthRecordingOptions& opt) {
  CheckRange("samples", opt.samples, 12, 1000000);
  CheckRange("sigma_position", opt.sigma_position, 0.0, 0.010);
  CheckRange("sigma_orientation", opt.sigma_orientation, 0.0, 10 * kPi / 180);
  CheckRange("outliers", opt.outliers, 0.0, 0.5);
  CheckRange("duration", opt.duration, 0.2, 60.0);
  const CalibrationArm arm = LoadCalibrationArm(opt.model, opt.arm);
  SynthRecordingRun run;
  if (opt.dynamics) {
    const twin::ModelPtr m = twin::LoadModel(arm.model_path);
    const twin::ArmBinding binding = twin::BindArm(m.get(), arm.prefix);
    const DynamicParameters nominal = ReadDynamics(m.get(), binding);
    const DynamicParameters truth = PerturbDynamics(nominal, opt.seed);
    Recording rec = SynthesizeDynamicsRecording(m.get(), arm.prefix, truth, opt.seed,
                                                opt.duration);
    // A recording of the robot and arm the model is of.
    rec.robot = arm.robot;
    rec.arm = arm.side;
    nlohmann::json t;
    // The command line that makes such a recording, for truth.json and the
    // set's marker (an output's record, not a message).
    const char* const command = "rtwin synth-recording --dynamics";
    t["command"] = command;
    t["seed"] = opt.seed;
    t["samples"] = rec.samples.size();
    nlohmann::json params = nlohmann::json::object(), nom = nlohmann::json::object();
    const auto tv = truth.ToArray(), nv = nominal.ToArray();
    for (int k = 0; k < kNumDynamic; ++k) {
      params[DynamicNames()[k]] = tv[k];
      nom[DynamicNames()[k]] = nv[k];
    }
    t["parameters"] = params;
    t["nominal"] = nom;
    nlohmann::json units = nlohmann::json::object();
    for (int k = 0; k < kNumDynamic; ++k) {
      units[fmt::format("*.{}", DynamicNames()[k])] = DynamicUnits()[k];
    }
    t["units"] = units;
    run.command = command;
    run.samples = static_cast<int>(rec.samples.size());
    run.files = {{"recording.csv", RecordingCsv(rec)}, {"truth.json", ReportText(t)}};
    run.report = std::move(t);
    return run;
  }
  SynthOptions o;
  o.seed = opt.seed;
  o.samples = opt.samples;
  o.sigma_position = opt.sigma_position;
  o.sigma_orientation = opt.sigma_orientation;
  o.outlier_fraction = opt.outliers;
  o.orientation = opt.orientation;
  o.leg_units = opt.leg_units;
  o.nominal = NominalParameters(arm.geometry, arm.coupling);
  o.coupling = arm.coupling;
  if (!opt.perturb.empty()) o.perturbation = LoadPerturbation(opt.perturb);
  SynthResult r = SynthesizeRecording(o);
  r.recording.robot = arm.robot;
  r.recording.arm = arm.side;
  std::vector<int> lines;
  const std::string csv = RecordingCsv(r.recording, &lines);
  // Lines of the outliers in the written file, for comparison with reports.
  nlohmann::json truth = TruthJson(r, o);
  nlohmann::json outlier_lines = nlohmann::json::array();
  for (int k : r.outlier_samples) outlier_lines.push_back(lines[k]);
  truth["outlier_lines"] = outlier_lines;
  run.command = "rtwin synth-recording";
  run.samples = static_cast<int>(r.recording.samples.size());
  run.outliers = static_cast<int>(r.outlier_samples.size());
  run.files = {{"recording.csv", csv}, {"truth.json", ReportText(truth)}};
  run.report = std::move(truth);
  return run;
}

KinematicsRun RunKinematicCalibration(const KinematicsJobOptions& opt) {
  CheckRequired("data", opt.data);
  CheckRange("heldout", opt.heldout, 0.0, 0.9);
  CheckPositive("loss_scale", opt.loss_scale);
  CheckRange("rank_tolerance", opt.rank_tolerance, 1e-15, 1e-1);
  if (opt.sigma_position) CheckPositive("sigma_position", *opt.sigma_position);
  if (opt.sigma_orientation) CheckPositive("sigma_orientation", *opt.sigma_orientation);
  CheckRange("threads", opt.threads, 1, 256);
  CheckRange("max_iterations", opt.max_iterations, 1, 100000);
  for (const std::string& key : opt.freeze) MatchParameters(key);  // validate first
  const CalibrationArm arm = LoadCalibrationArm(opt.model, opt.arm);
  const Recording rec = ReadRecording(opt.data);
  CheckSameRobot(rec, opt.data, arm);
  KinematicCalibrationOptions o;
  o.nominal = NominalParameters(arm.geometry, arm.coupling);
  o.heldout_fraction = opt.heldout;
  o.seed = opt.seed;
  o.loss = opt.loss;
  o.loss_scale = opt.loss_scale;
  o.rank_tolerance = opt.rank_tolerance;
  o.freeze = opt.freeze;
  if (opt.sigma_position) o.sigma_position = *opt.sigma_position;
  if (opt.sigma_orientation) o.sigma_orientation = *opt.sigma_orientation;
  o.num_threads = opt.threads;
  o.max_iterations = opt.max_iterations;
  o.verbose = opt.verbose;
  o.solver_progress = opt.solver_progress;
  o.progress = opt.progress;
  Report(opt.progress, fmt::format("{}: {} samples", opt.data, rec.samples.size()));
  KinematicsRun run;
  run.result = CalibrateKinematics(rec, o);
  const KinematicCalibrationResult& r = run.result;
  nlohmann::json report = KinematicReportJson(r, opt.data);
  report["model"] = arm.model_path;
  report["arm"] = arm.prefix;
  report["robot"] = rec.robot.empty() ? nlohmann::json(nullptr) : nlohmann::json(rec.robot);
  run.command = "rtwin calibrate kinematics";
  if (!r.fit.usable()) {
    // The report says why; no model is written from an answer that is not
    // usable.
    report["mjcf_check"] = nullptr;
    run.files = {{"report.json", ReportText(report)}};
    run.report = std::move(report);
    return run;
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
  mc.comment = fmt::format(" Calibrated by rtwin calibrate kinematics from {} ", opt.data);
  SetIdentity(rec, arm, &mc);
  const std::string xml = CalibratedMjcf(arm.model_path, arm.prefix, mc);
  const twin::ModelPtr model = twin::LoadModelFromString(xml, "scene_calibrated.xml");
  run.check = CheckCalibratedModel(model.get(), arm.prefix, r.calibrated.geometry);
  const MjcfCheck& check = run.check;
  if (!check.ok) {
    throw std::runtime_error(fmt::format(
        "the calibrated MJCF fails the consistency check (geometry {:.3g} m, wrist {:.3g} m, "
        "wrist vs calibrated FK {:.3g} m, {} samples)",
        check.geometry_error, check.wrist_error, check.wrist_error_expected, check.samples));
  }
  report["mjcf_check"] = {{"geometry_error", check.geometry_error},
                          {"geometry_tolerance", kMjcfGeometryTolerance},
                          {"wrist_error", check.wrist_error},
                          {"wrist_error_calibrated_fk", check.wrist_error_expected},
                          {"equality_residual", check.equality_residual},
                          {"samples", check.samples},
                          {"ok", check.ok}};
  // The geometry check takes the largest difference over values of mixed
  // units (lengths, the pitch h, R_BF); the equality residual over connects
  // and joint equalities.
  const char* const geometry_units = "m, m/rad (h) or 1 (R_BF): the largest difference";
  report["units"]["mjcf_check.geometry_error"] = geometry_units;
  report["units"]["mjcf_check.geometry_tolerance"] = geometry_units;
  report["units"]["mjcf_check.wrist_error"] = "m";
  report["units"]["mjcf_check.wrist_error_calibrated_fk"] = "m";
  report["units"]["mjcf_check.equality_residual"] = "m (connect) or rad (joint, cable tendon): the largest";
  run.files = {{"report.json", ReportText(report)},
               {"scene_calibrated.xml", xml},
               {"calibrated.urdf", MillirobotUrdf(r.calibrated.geometry)}};
  run.report = std::move(report);
  return run;
}

DynamicsRun RunDynamicCalibration(const DynamicsJobOptions& opt) {
  CheckRequired("data", opt.data);
  CheckRange("segment", opt.segment, 0.01, 10.0);
  CheckRange("threads", opt.threads, 1, 256);
  const CalibrationArm arm = LoadCalibrationArm(opt.model, opt.arm);
  const Recording rec = ReadRecording(opt.data);
  CheckSameRobot(rec, opt.data, arm);
  const twin::ModelPtr m = twin::LoadModel(arm.model_path);
  DynamicsOptions o;
  o.segment = opt.segment;
  o.threads = opt.threads;
  o.freeze = opt.freeze;
  o.verbose = opt.verbose;
  o.progress = opt.progress;
  DynamicsRun run;
  run.result = IdentifyDynamics(m.get(), arm.prefix, rec, o);
  const DynamicsResult& r = run.result;
  nlohmann::json report = DynamicsReportJson(r, opt.data);
  report["model"] = arm.model_path;
  report["arm"] = arm.prefix;
  report["robot"] = rec.robot.empty() ? nlohmann::json(nullptr) : nlohmann::json(rec.robot);
  run.command = "rtwin calibrate dynamics";
  if (!r.fit.usable()) {
    // The report says why; no model is written from an answer that is not
    // usable.
    run.files = {{"report.json", ReportText(report)}};
    run.report = std::move(report);
    return run;
  }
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
  mc.comment = fmt::format(" Dynamics identified by rtwin calibrate dynamics from {} ", opt.data);
  SetIdentity(rec, arm, &mc);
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
  run.files = {{"report.json", ReportText(report)}, {"scene_calibrated.xml", xml}};
  run.report = std::move(report);
  return run;
}

TissueRun RunTissueCalibration(const TissueJobOptions& opt) {
  CheckRange("max_strain", opt.max_strain, 0.005, 0.9);
  CheckRange("max_depth", opt.max_depth, 1e-5, 0.03);
  CheckRange("law_depth", opt.law_depth, 1e-4, 0.03);
  CheckRange("poisson", opt.poisson, 0.0, 0.499);
  CheckRange("damping", opt.damping, 0.0, 1.0);
  CheckPositive("young", opt.young);
  // Lengths from 1 mm to 1 m: smaller ones gave the rig's nodes a mass below
  // MuJoCo's smallest (its compile error named no option).
  if (opt.height) CheckRange("height", *opt.height, kMinRigLength, 1.0);
  if (opt.diameter) CheckRange("diameter", *opt.diameter, kMinRigLength, 1.0);
  if (opt.rate) CheckRange("rate", *opt.rate, 0.0, 1.0);
  CheckRange("pad_size", opt.pad_size, kMinRigLength, 1.0);
  CheckRange("pad_thickness", opt.pad_thickness, kMinRigLength, 1.0);
  CheckRange("punch_size", opt.punch_size, kMinRigLength, 1.0);
  if (!(opt.punch_size < opt.pad_size)) {
    throw OptionError("punch_size", fmt::format("must be smaller than the pad's side ({:g} m; got {:g} m)",
                                                opt.pad_size, opt.punch_size));
  }
  CheckRange("cells", opt.cells, 2, 16);
  if (opt.ramp_time) CheckRange("ramp_time", *opt.ramp_time, 0.05, 20.0);
  // The options first (each names its field), then which input there is.
  if (opt.curves.empty() == !opt.law) {
    throw OptionError("curves", "give curve files or the law thigh-skin");
  }

  TissueRun run;
  std::vector<ForceCurve>& curves = run.curves;
  for (const std::string& path : opt.curves) curves.push_back(ReadForceCurve(path));
  if (opt.law == TissueLaw::kThighSkin) curves.push_back(ThighSkinLaw(opt.law_depth, 200));
  TissueRig rig;
  rig.test = opt.test;
  if (opt.height) rig.height = *opt.height;
  if (opt.diameter) rig.diameter = *opt.diameter;
  for (ForceCurve& c : curves) {
    if (opt.height) c.height = *opt.height;
    if (opt.diameter) c.diameter = *opt.diameter;
  }
  if (opt.rate) {
    rig.test_rate = *opt.rate;
    for (ForceCurve& c : curves) c.rate.reset();
  }
  rig.pad_size = opt.pad_size;
  rig.pad_thickness = opt.pad_thickness;
  rig.punch_size = opt.punch_size;
  rig.cells_xy = opt.cells;
  rig.cells_z =
      std::max(1, static_cast<int>(std::lround(opt.cells * opt.pad_thickness / opt.pad_size)));
  rig.ramp_time = opt.ramp_time                             ? *opt.ramp_time
                  : rig.test == TissueTest::kCompression ? 1.0
                                                         : 0.3;
  TissueFitOptions o;
  o.max_strain = opt.max_strain;
  o.max_depth = opt.max_depth;
  o.prior = {opt.young, opt.poisson, opt.damping};
  o.verbose = opt.verbose;
  o.progress = opt.progress;
  run.result = FitTissue(curves, rig, o);
  const TissueFitResult& r = run.result;
  run.report = TissueReportJson(r, curves);
  const std::string title =
      fmt::format("{} ({}): E = {:.4g} kPa", opt.test == TissueTest::kCompression ? "compression" : "indentation",
                  curves.size() == 1 ? curves[0].name : std::to_string(curves.size()) + " curves",
                  1e-3 * r.material.young);
  run.plot = opt.plot;
  run.report["plot"] = opt.plot ? nlohmann::json("fit.png") : nlohmann::json(nullptr);
  run.curves_json = TissuePlotJson(r, curves, title)
                        .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) +
                    "\n";
  return run;
}

std::string WriteTissueOutputSet(TissueRun* run, const std::string& dir, const TissuePlotter& plotter,
                                 const Provenance* provenance) {
  OutputSet out(dir, "rtwin calibrate tissue", provenance);
  out.Add("curves.json", run->curves_json);
  std::string why;
  if (run->plot) {
    // The plot is drawn from the set's curves.json into the set, before the
    // one commit.
    const std::string json = out.Path("curves.json"), png = out.Path("fit.png");
    why = plotter ? plotter(json, png) : "no plotter";
    if (!why.empty()) {
      std::remove(png.c_str());
      run->report["plot"] = nullptr;
      run->report["plot_skipped"] = why;
    }
  }
  out.Add("report.json", ReportText(run->report));
  out.Commit();
  return why;
}

}  // namespace rtw::calibration
