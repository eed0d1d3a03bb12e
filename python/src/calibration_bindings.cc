// rtwin.synth_recording, rtwin.calibrate_kinematics | calibrate_dynamics |
// calibrate_tissue: the calibration jobs (calibration/jobs.h,
// docs/calibration.md) with the defaults of `rtwin synth-recording` and
// `rtwin calibrate ...`; the report as a dict, and with out= the same file
// set as the CLI, written by the same C++ code. And rtwin.calibration_trial:
// one seed of the kinematic-calibration Monte Carlo (a synthetic recording
// with known truth from the twin's nominal parameters, the Ceres calibration,
// and the standardised errors (estimate - truth) / sigma of every
// identifiable parameter); rtwin.batch calibration-mc runs one task per seed.
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include "python/src/bindings.h"
#include "rtwin/calibration/jobs.h"
#include "rtwin/calibration/kinematic_calibration.h"
#include "rtwin/calibration/kinematic_model.h"
#include "rtwin/calibration/synthetic_recording.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"

namespace rtw::python {
namespace {

using namespace rtw::calibration;  // NOLINT: this file binds that library

nb::dict CalibrationTrial(std::uint64_t seed, int samples, const std::string& model_path) {
  nlohmann::json out;
  {
    nb::gil_scoped_release release;
    // The nominal twin from the arm's MJCF, as `rtwin calibrate kinematics`.
    const twin::ModelPtr m = twin::LoadModel(model_path);
    const twin::ArmBinding arm = twin::BindArm(m.get(), "");
    const SlaveGeometry geometry = twin::GeometryFromModel(m.get(), arm);
    SynthOptions so;
    so.seed = seed;
    so.samples = samples;
    so.nominal = NominalParameters(geometry, arm.coupling);
    so.coupling = arm.coupling;
    const SynthResult synth = SynthesizeRecording(so);
    KinematicCalibrationOptions o;
    o.nominal = so.nominal;
    o.seed = seed;
    const KinematicCalibrationResult r = CalibrateKinematics(synth.recording, o);

    nlohmann::json z = nlohmann::json::object();
    const auto truth = ReportedValues(synth.truth);
    for (const ParameterEstimate& e : r.parameters) {
      if (!e.identifiable) continue;
      if (e.name == "registration.rotation") {
        // Left-multiplied tangent (tracker axes): log(R_est R_true^T).
        const Eigen::AngleAxisd aa(r.calibrated.X_XB.R * synth.truth.X_XB.R.transpose());
        const Eigen::Vector3d d = aa.angle() * aa.axis();
        const char* axes[] = {"registration.rx", "registration.ry", "registration.rz"};
        for (int k = 0; k < 3; ++k) z[axes[k]] = d[k] / e.sigma[k];
        continue;
      }
      z[e.name] = (e.value[0] - truth.at(e.name)[0]) / e.sigma[0];
    }
    out["seed"] = seed;
    out["samples"] = samples;
    out["z"] = z;
    out["outliers"] = synth.outlier_samples.size();
    out["flagged"] = r.outlier_lines.size();
    out["fit_after_rms_position"] = r.fit_after.rms_position;
    out["heldout_after_rms_position"] = r.heldout_after.rms_position;
    out["iterations"] = r.iterations;
    out["termination"] = r.termination;
    // docs/formats.md, "Units"; termination is Ceres's enum value.
    out["units"] = {{"z.*", "1"},
                    {"outliers", "count"},
                    {"flagged", "count"},
                    {"fit_after_rms_position", "m"},
                    {"heldout_after_rms_position", "m"},
                    {"termination",
                     "ceres::TerminationType: 0 convergence, 1 no convergence, 2 failure, 3 user "
                     "success, 4 user failure"}};
  }
  return nb::cast<nb::dict>(JsonToPython(out));
}

// The model argument: None -> MJCF_DIR/rtw_arm.xml, the default of the CLI.
std::string ModelArg(const nb::handle& o) {
  if (!o.is_none()) return PathArgument(o, "model");
  return MjcfDir() + "/rtw_arm.xml";
}

// A list of names or paths: one str (or path), or an iterable of them.
std::vector<std::string> StringsArg(const nb::handle& o, const char* name) {
  std::vector<std::string> out;
  if (o.is_none()) return out;
  if (nb::isinstance<nb::str>(o) || nb::hasattr(o, "__fspath__")) return {PathArgument(o, name)};
  if (!nb::hasattr(o, "__iter__") || nb::isinstance<nb::dict>(o)) {
    throw nb::type_error(fmt::format("{}: expected a str or a list of them", name).c_str());
  }
  for (nb::handle item : o) out.push_back(RequiredPathArgument(item, name));
  return out;
}

// A progress callback for the C++ side: None -> none, else f(message: str)
// called with the GIL held (from the calling thread). The Python object is
// owned through a shared pointer whose deleter takes the GIL, so the options
// can be copied while the GIL is released.
calibration::ProgressFn ProgressArg(const nb::handle& callback) {
  if (callback.is_none()) return {};
  if (!PyCallable_Check(callback.ptr())) {
    throw std::invalid_argument("progress: give None or a callable f(message)");
  }
  std::shared_ptr<nb::object> f(new nb::object(nb::borrow(callback)), [](nb::object* p) {
    nb::gil_scoped_acquire acquire;
    delete p;
  });
  return [f](const std::string& message) {
    nb::gil_scoped_acquire acquire;
    (*f)(message);
  };
}

// The arm argument: None (a one-arm model), 'left' or 'right'.
std::optional<ArmSide> ArmArg(const std::optional<std::string>& word) {
  if (!word) return std::nullopt;
  return ParseArmSide(*word, "arm");
}

// Runs `run` with the GIL released; returns what it returns.
template <typename F>
auto WithoutGil(F&& run) {
  nb::gil_scoped_release release;
  return run();
}

// Runs a job (calibration/jobs.h) without the GIL, writes its file set into
// `dir` unless it is empty, and returns its report as a dict.
template <typename Run, typename Options>
nb::dict RunJob(Run (*job)(const Options&), const Options& options,
             const std::string& dir, const Provenance* provenance) {
  const nlohmann::json report = WithoutGil([&] {
    const Run run = job(options);
    if (!dir.empty()) WriteOutputSet(run, dir, provenance);
    return run.report;
  });
  return nb::cast<nb::dict>(JsonToPython(report));
}

nb::dict SynthRecording(const nb::handle& out, std::uint64_t seed, int samples,
                        double sigma_position, double sigma_orientation, double outliers,
                        const nb::handle& perturb, const nb::handle& model,
                        const std::optional<std::string>& arm, const std::string& leg_units,
                        bool orientation, bool dynamics, double duration, const Provenance* provenance) {
  const std::string dir = PathArgument(out, "out");
  if (dir.empty()) throw std::invalid_argument("synth_recording: out (a folder) is required");
  SynthRecordingOptions o;
  o.model = ModelArg(model);
  o.arm = ArmArg(arm);
  o.seed = seed;
  o.samples = samples;
  o.sigma_position = sigma_position;
  o.sigma_orientation = sigma_orientation;
  o.outliers = outliers;
  o.perturb = PathArgument(perturb, "perturb");
  o.leg_units = ParseLegUnits(leg_units, "leg_units");
  o.orientation = orientation;
  o.dynamics = dynamics;
  o.duration = duration;
  return RunJob(&RunSynthRecording, o, dir, provenance);
}

nb::dict CalibrateKinematicsPy(const nb::handle& data, const nb::handle& out,
                               const nb::handle& model, const std::optional<std::string>& arm,
                               const nb::handle& freeze, double heldout, std::uint64_t seed,
                               const std::string& loss, double loss_scale, double rank_tolerance,
                               std::optional<double> sigma_position,
                               std::optional<double> sigma_orientation, int threads,
                               int max_iterations, const nb::handle& progress, bool solver_progress,
                               const Provenance* provenance) {
  KinematicsJobOptions o;
  o.data = PathArgument(data, "data");
  o.model = ModelArg(model);
  o.arm = ArmArg(arm);
  o.freeze = StringsArg(freeze, "freeze");
  o.heldout = heldout;
  o.seed = seed;
  o.loss = ParseLossType(loss, "loss");
  o.loss_scale = loss_scale;
  o.rank_tolerance = rank_tolerance;
  o.sigma_position = sigma_position;
  o.sigma_orientation = sigma_orientation;
  o.threads = threads;
  o.max_iterations = max_iterations;
  o.progress = ProgressArg(progress);
  o.solver_progress = solver_progress;
  if (solver_progress && !o.progress) {
    throw std::invalid_argument("solver_progress: give progress=f(message) to receive its lines");
  }
  return RunJob(&RunKinematicCalibration, o, PathArgument(out, "out"), provenance);
}

nb::dict CalibrateDynamicsPy(const nb::handle& data, const nb::handle& out,
                             const nb::handle& model, const std::optional<std::string>& arm,
                             const nb::handle& freeze, double segment, int threads,
                             const nb::handle& progress, const Provenance* provenance) {
  DynamicsJobOptions o;
  o.data = PathArgument(data, "data");
  o.model = ModelArg(model);
  o.arm = ArmArg(arm);
  o.freeze = StringsArg(freeze, "freeze");
  o.segment = segment;
  o.threads = threads;
  o.progress = ProgressArg(progress);
  return RunJob(&RunDynamicCalibration, o, PathArgument(out, "out"), provenance);
}

nb::dict CalibrateTissuePy(const nb::handle& curves, const nb::handle& out,
                           const std::optional<std::string>& law, const std::string& test,
                           double max_strain, double max_depth, double law_depth,
                           double poisson, double damping, double young,
                           std::optional<double> height, std::optional<double> diameter,
                           std::optional<double> rate, double pad_size, double pad_thickness,
                           double punch_size, int cells, std::optional<double> ramp_time,
                           bool plot, const nb::handle& progress, const Provenance* provenance) {
  TissueJobOptions o;
  o.curves = StringsArg(curves, "curves");
  if (law) o.law = ParseTissueLaw(*law, "law");
  o.test = ParseTissueTest(test, "test");
  o.max_strain = max_strain;
  o.max_depth = max_depth;
  o.law_depth = law_depth;
  o.poisson = poisson;
  o.damping = damping;
  o.young = young;
  o.height = height;
  o.diameter = diameter;
  o.rate = rate;
  o.pad_size = pad_size;
  o.pad_thickness = pad_thickness;
  o.punch_size = punch_size;
  o.cells = cells;
  o.ramp_time = ramp_time;
  const std::string dir = PathArgument(out, "out");
  o.plot = plot && !dir.empty();  // the plot is a file of the set
  o.progress = ProgressArg(progress);
  TissueRun run = WithoutGil([&] { return RunTissueCalibration(o); });
  if (!dir.empty()) {
    // With the GIL: the plot runs scripts/plot_calibration.py with this
    // Python (rtwin._plot_calibration).
    const nb::object plotter = nb::module_::import_("rtwin").attr("_plot_calibration");
    const std::string why =
        WriteTissueOutputSet(&run, dir, [&](const std::string& json, const std::string& png) {
          return nb::cast<std::string>(plotter(json, png));
        }, provenance);
    if (!why.empty() &&
        PyErr_WarnEx(PyExc_RuntimeWarning, ("plot skipped: " + why).c_str(), 1) != 0) {
      throw nb::python_error();
    }
  }
  return nb::cast<nb::dict>(JsonToPython(run.report));
}

}  // namespace

void BindCalibration(nb::module_& m) {
  // The defaults are the option structs' (those of the CLI).
  const SynthRecordingOptions sd;
  m.def("synth_recording", &SynthRecording, nb::arg("out"), nb::arg("seed"),
        nb::arg("samples") = sd.samples, nb::arg("sigma_position") = sd.sigma_position,
        nb::arg("sigma_orientation") = sd.sigma_orientation, nb::arg("outliers") = sd.outliers,
        nb::arg("perturb") = nb::none(), nb::arg("model") = nb::none(),
        nb::arg("arm") = nb::none(), nb::arg("leg_units") = "counts",
        nb::arg("orientation") = sd.orientation, nb::arg("dynamics") = sd.dynamics,
        nb::arg("duration") = sd.duration, nb::kw_only(), nb::arg("provenance").none() = nb::none(),
        "A synthetic calibration recording with known truth, as `rtwin synth-recording`: the "
        "twin of `model` (None: MJCF_DIR/rtw_arm.xml; arm None, 'left' or 'right' in a two-arm "
        "scene) perturbed by seeded known amounts (perturb: None or a JSON file {name or "
        "group: sigma (SI)} over the default perturbation), `samples` poses (12..1e6) reached "
        "by IK, encoder quantisation on the readings (leg_units 'counts' or 'm'), tracker noise "
        "per axis sigma_position (m, 0..0.01) and sigma_orientation (rad, 0..10 deg; with "
        "orientation=False the tracker reports positions only) on the marker pose X_XM (marker "
        "M in the tracker frame X), and a fraction `outliers` (0..0.5) of gross outliers. "
        "dynamics=True: a dynamic recording instead, the arm with perturbed damping, friction, "
        "armature, gains and cable stiffness following an excitation through its servo for "
        "`duration` s (0.2..60); commands and joints at the model timestep. Writes "
        "recording.csv and truth.json into the folder `out` (one atomic set, as the CLI) and "
        "returns truth.json as a dict. The GIL is released while it runs.");
  const KinematicsJobOptions kd;
  m.def("calibrate_kinematics", &CalibrateKinematicsPy, nb::arg("data"),
        nb::arg("out") = nb::none(), nb::arg("model") = nb::none(), nb::arg("arm") = nb::none(),
        nb::arg("freeze") = nb::tuple(), nb::arg("heldout") = kd.heldout,
        nb::arg("seed") = kd.seed, nb::arg("loss") = "cauchy",
        nb::arg("loss_scale") = kd.loss_scale, nb::arg("rank_tolerance") = kd.rank_tolerance,
        nb::arg("sigma_position") = nb::none(), nb::arg("sigma_orientation") = nb::none(),
        nb::arg("threads") = kd.threads, nb::arg("max_iterations") = kd.max_iterations,
        nb::arg("progress") = nb::none(), nb::arg("solver_progress") = false,
        nb::kw_only(), nb::arg("provenance").none() = nb::none(),
        "Kinematic calibration from tracked marker poses, as `rtwin calibrate kinematics`: "
        "Ceres fits d1..d4, the leg anchors, fulcrum, joint offsets, wrist coupling, the "
        "tracker registration X_XB (arm base B in the tracker frame X) and the tool marker to "
        "the recording `data` (CSV, docs/calibration.md; SI units). model: the twin's MJCF "
        "(None: MJCF_DIR/rtw_arm.xml); arm: None, or 'left' / 'right' in a two-arm scene; "
        "freeze: names or groups held at nominal (A, B2, coupling, offset.motor, tool.r, "
        "registration, ...); heldout: fraction held out for validation (0..0.9), seed: of that "
        "split; loss: 'cauchy', 'huber' or 'none', loss_scale in whitened units; "
        "rank_tolerance: relative singular value counted as zero; sigma_position (m), "
        "sigma_orientation (rad): tracker noise when the recording does not state it (None: "
        "2.5e-4 m, 0.25 deg); threads: Ceres threads; max_iterations per stage (a final stage "
        "that does not converge is report['status'] 'not_converged'); progress: None or "
        "f(message); solver_progress: also a progress line per Ceres iteration of every stage "
        "(as the CLI's --solver-progress). Returns report.json as a dict (positions m, angles rad; report['status'] "
        "'usable' or why not, report['reasons']); with out= writes report.json and, for a "
        "usable fit, scene_calibrated.xml and calibrated.urdf into that folder (one atomic "
        "set, as the CLI). The calibrated MJCF is checked against the analytic kinematics first "
        "(report['mjcf_check']). The GIL is released while it runs.");
  const DynamicsJobOptions dd;
  m.def("calibrate_dynamics", &CalibrateDynamicsPy, nb::arg("data"),
        nb::arg("out") = nb::none(), nb::arg("model") = nb::none(), nb::arg("arm") = nb::none(),
        nb::arg("freeze") = nb::tuple(), nb::arg("segment") = dd.segment,
        nb::arg("threads") = dd.threads, nb::arg("progress") = nb::none(), nb::kw_only(), nb::arg("provenance").none() = nb::none(),
        "Dynamic identification with the MuJoCo twin in the loop, as `rtwin calibrate "
        "dynamics`: leg damping (N s/m), friction loss (N), armature (kg), actuator gain, "
        "wrist-motor damping (N m s/rad) and cable time constant (s) from the joint "
        "trajectories of the recording `data` (CSV with cmd_* columns) under its commands. "
        "model: the twin's MJCF (None: MJCF_DIR/rtw_arm.xml; e.g. the kinematic calibration's "
        "scene_calibrated.xml); arm: None, 'left' or 'right'; freeze: parameters held at the "
        "model's values (leg.damping, leg, motor, cable, ...); segment: shooting segment "
        "length, s (0.01..10); threads: parallel rollouts; progress: None or f(message). "
        "Returns report.json as a dict (report['status'] 'usable' or why not, "
        "report['reasons']); with out= writes report.json and, for a usable fit, "
        "scene_calibrated.xml (one atomic set, as the CLI). The GIL is released while it runs.");
  const TissueJobOptions td;
  m.def("calibrate_tissue", &CalibrateTissuePy, nb::arg("curves") = nb::none(),
        nb::arg("out") = nb::none(), nb::arg("law") = nb::none(), nb::arg("test") = "compression",
        nb::arg("max_strain") = td.max_strain, nb::arg("max_depth") = td.max_depth,
        nb::arg("law_depth") = td.law_depth, nb::arg("poisson") = td.poisson,
        nb::arg("damping") = td.damping, nb::arg("young") = td.young,
        nb::arg("height") = nb::none(), nb::arg("diameter") = nb::none(),
        nb::arg("rate") = nb::none(), nb::arg("pad_size") = td.pad_size,
        nb::arg("pad_thickness") = td.pad_thickness, nb::arg("punch_size") = td.punch_size,
        nb::arg("cells") = td.cells, nb::arg("ramp_time") = nb::none(),
        nb::arg("plot") = td.plot, nb::arg("progress") = nb::none(), nb::kw_only(), nb::arg("provenance").none() = nb::none(),
        "Fits the flex elasticity (Young's modulus in Pa; Poisson ratio and damping in s when "
        "identifiable) so that a simulated MuJoCo test reproduces measured force (N) against "
        "displacement (m), as `rtwin calibrate tissue`. curves: a path or a list of paths "
        "(phantom-database CSV or displacement,force CSV in SI units), or law='thigh-skin' "
        "instead (sampled up to law_depth, m); test: 'compression' (between plates, fitted up "
        "to max_strain) or 'indentation' (flat punch, up to max_depth, m); priors poisson, "
        "damping (s) and the start young (Pa); height, diameter: specimen (m; None: the "
        "file's, else 0.03 and 0.05); rate: speed of the real test (m/s; None: from the time "
        "column, 0: quasi-static); pad_size, pad_thickness, punch_size (m) and cells of the "
        "indentation rig; ramp_time: simulated ramp, s (None: compression 1.0, indentation "
        "0.3); progress: None or f(message). Returns report.json as a dict; with out= writes "
        "report.json, curves.json and (plot=True) fit.png, drawn by scripts/plot_calibration.py "
        "with this Python, into that folder (one atomic set, as the CLI; a plot that fails is "
        "skipped with a RuntimeWarning and report['plot_skipped']). Without out there is no "
        "plot (report['plot'] is None). The GIL is released while the fit runs.");
  m.def("calibration_trial", &CalibrationTrial, nb::arg("seed"), nb::arg("samples"),
        nb::arg("model"),
        "One Monte Carlo trial of the kinematic calibration: a synthetic recording (seed, "
        "samples poses, tracker noise and outliers; calibration/synthetic_recording.h) of the "
        "arm in `model`, calibrated with Ceres. Returns a dict: seed, samples, z {parameter: "
        "(estimate - truth) / sigma}, outliers (planted), flagged, fit_after_rms_position and "
        "heldout_after_rms_position (m), iterations, termination (ceres::TerminationType), units (a "
        "map of those units, docs/formats.md). The GIL is released.");
}

}  // namespace rtw::python
