// rtwin.teleop_run and rtwin.teleop_compare: the palpation experiment of
// thesis 4.6 in the twin (`rtwin teleop run` and `rtwin teleop compare`,
// docs/teleop.md), through the same library calls as the CLI
// (experiments/palpation_run.h): the same checks and messages, the same report
// and, with out=, the same files (without the plots). rtwin.haptics_teleop:
// `rtwin haptics multirate --teleop` (experiments/teleop_multirate.h), the same
// way.
#include <cstdint>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "rtwin/experiments/teleop_multirate.h"
#include "python/src/bindings.h"
#include "rtwin/src/base/json_file.h"
#include "rtwin/src/base/output.h"
#include "rtwin/teleop/model.h"
#include "rtwin/experiments/palpation_run.h"
#include "rtwin/experiments/palpation_trial.h"

namespace rtw::python {
namespace {

using namespace nb::literals;

// The scene folder: the argument, else rtwin.MJCF_DIR (the CLI's default).
std::string MjcfDirArgument(const nb::handle& o) {
  if (!o.is_none()) return PathArgument(o, "mjcf_dir");
  return MjcfDir();
}

// A comma-separated list as the CLI takes it: a str as given, else the items
// of an iterable (str or int) joined with commas.
// The words of a list argument: the CLI's comma-separated str, or a sequence
// (of str or int) taken item by item.
std::vector<std::string> ListArgument(const nb::handle& o) {
  if (nb::isinstance<nb::str>(o)) return experiments::SplitWordList(nb::cast<std::string>(o));
  std::vector<std::string> out;
  for (nb::handle item : o) out.push_back(nb::cast<std::string>(nb::str(item)));
  return out;
}

experiments::PalpationCommonOptions CommonOptions(std::uint64_t seed, double delay_ms, double jitter_ms,
                                             double loss, double k_hop, double target_force, double weber,
                                             double scale, double duration) {
  experiments::PalpationCommonOptions c;
  c.seed = seed;
  c.delay_ms = delay_ms;
  c.jitter_ms = jitter_ms;
  c.loss = loss;
  c.k_hop = k_hop;
  c.target_force = target_force;
  c.weber = weber;
  c.scale = scale;
  c.duration = duration;
  return c;
}

// The columns of trial.csv as numpy arrays (SI: s, m, N; world frame W, z up).
nb::dict SeriesDict(std::vector<experiments::TrialSample>&& samples) {
  const size_t n = samples.size();
  static const char* const kVectorNames[] = {"master", "command", "tip", "hand_f", "env_f", "sensed_f"};
  std::vector<double> t(n);
  std::vector<std::vector<double>> columns(18, std::vector<double>(n));
  std::vector<bool> contact(n);
  nb::list phase;
  for (size_t i = 0; i < n; ++i) {
    const experiments::TrialSample& s = samples[i];
    t[i] = s.t;
    const teleop::Vec3* v[] = {&s.master, &s.command, &s.tip, &s.hand_force, &s.env_force, &s.sensed_force};
    for (int k = 0; k < 6; ++k) {
      for (int a = 0; a < 3; ++a) columns[3 * k + a][i] = (*v[k])[a];
    }
    contact[i] = s.contact;
    phase.append(teleop::PhaseName(s.phase));
  }
  nb::module_ np = nb::module_::import_("numpy");
  nb::dict d;
  d["t"] = TakeArray(std::move(t), {n});
  d["phase"] = np.attr("array")(phase, "dtype"_a = "U8");
  for (int k = 0; k < 6; ++k) {
    const std::string base = kVectorNames[k];
    const bool force = k >= 3;
    for (int a = 0; a < 3; ++a) {
      const std::string name = force ? base + "xyz"[a] : base + "_" + "xyz"[a];
      d[name.c_str()] = TakeArray(std::move(columns[3 * k + a]), {n});
    }
  }
  std::vector<std::uint8_t> c(contact.begin(), contact.end());
  d["contact"] = np.attr("asarray")(TakeArray(std::move(c), {n}), "dtype"_a = "bool");
  return d;
}

// The study's options, as the CLI's RunCompare sets them (a message names
// the argument).
experiments::TeleopCompareOptions CompareOptions(const nb::handle& controllers, const nb::handle& samples,
                                                 int trials, int jobs, std::uint64_t seed, double delay_ms,
                                                 double jitter_ms, double loss, double k_hop, double target_force,
                                                 double weber, double scale, double duration, int subjects,
                                                 const std::string& task, double position_weber,
                                                 double ideal_noise, const nb::handle& mjcf_dir) {
  experiments::TeleopCompareOptions o;
  o.common = CommonOptions(seed, delay_ms, jitter_ms, loss, k_hop, target_force, weber, scale, duration);
  o.controllers = experiments::ParseControllerList(ListArgument(controllers), "controllers");
  o.sample_depths_mm = experiments::ParseSampleList(ListArgument(samples), "samples");
  o.trials = trials;
  o.jobs = jobs;
  o.subjects = subjects;
  o.task = experiments::ParsePalpationTask(task, "task");
  o.position_weber = position_weber;
  o.ideal_force_sd = ideal_noise;
  o.mjcf_dir = MjcfDirArgument(mjcf_dir);
  return o;
}

// The CLI's last step of `teleop compare`: the report's "statistics" from
// scripts/plot_teleop_study.py (rtwin._teleop_study, with the GIL; its plots
// drawn into the set), then report.json and the set committed.
nb::dict FinishCompare(nlohmann::json report, OutputFolder* folder, bool plots);

// The scenes of `o` loaded and `make(c)` (the study, or the merge of its
// parts) run without the GIL, into the output set of `out` (none: no files),
// then FinishCompare.
template <typename Make>
nb::dict CompareInto(const experiments::TeleopCompareOptions& o, const nb::handle& out, bool plots,
                     const Provenance* provenance, Make make) {
  const std::string dir = PathArgument(out, "out");
  nlohmann::json report;
  std::unique_ptr<OutputFolder> folder;
  {
    nb::gil_scoped_release release;
    const experiments::TeleopCompare c = experiments::PrepareTeleopCompare(o);
    if (!dir.empty()) folder = std::make_unique<OutputFolder>(dir, "teleop compare", provenance);
    report = make(c);
  }
  return FinishCompare(std::move(report), folder.get(), plots);
}

nb::dict FinishCompare(nlohmann::json report, OutputFolder* folder, bool plots) {
  nb::object study = nb::module_::import_("rtwin").attr("_teleop_study");
  nb::object where = nb::none();
  if (folder != nullptr) {
    folder->File("psychometric.png");
    folder->File("paired.png");
    where = nb::str(folder->temporary_path().c_str());
  }
  report["statistics"] = PythonToJson(study(JsonToPython(report), where, plots), "statistics");
  RequireFiniteJson(report, "teleop compare: report.json");
  if (folder != nullptr) {
    WriteReportJson(folder->File("report.json"), report);
    folder->Commit();
  }
  return nb::cast<nb::dict>(JsonToPython(report));
}

// The numbers of a list argument (None: empty, all of the study's).
std::vector<int> IntListArgument(const nb::handle& o) {
  std::vector<int> out;
  if (o.is_none()) return out;
  for (nb::handle item : o) out.push_back(nb::cast<int>(item));
  return out;
}

}  // namespace

void BindTeleopTrials(nb::module_& m) {
  const experiments::PalpationCommonOptions kd;
  m.def(
      "teleop_run",
      [](const std::string& controller, const nb::handle& sample, std::uint64_t seed, double delay_ms,
         double jitter_ms, double loss, double k_hop, double target_force, double weber, double scale,
         double duration, const nb::handle& gains, const nb::handle& out, const nb::handle& mjcf_dir,
         const Provenance* provenance) {
        experiments::TeleopRunOptions o;
        o.common = CommonOptions(seed, delay_ms, jitter_ms, loss, k_hop, target_force, weber, scale, duration);
        // The CLI's words; a message names the argument.
        o.controller = experiments::ParseControllerOption(controller, "controller");
        o.sample_depth_mm = experiments::ParseSampleDepth(nb::cast<std::string>(nb::str(sample)), "sample");
        o.gains = PathArgument(gains, "gains");
        o.mjcf_dir = MjcfDirArgument(mjcf_dir);
        const std::string dir = PathArgument(out, "out");
        nlohmann::json report;
        std::vector<experiments::TrialSample> samples;
        {
          nb::gil_scoped_release release;
          const experiments::TeleopRun run = experiments::PrepareTeleopRun(o);
          std::unique_ptr<OutputFolder> folder;
          if (!dir.empty()) folder = std::make_unique<OutputFolder>(dir, "teleop run", provenance);
          experiments::PalpationTrialResult r = experiments::RunPalpationTrial(*run.scene, teleop::PhantomModel(), run.trial, true);
          report = experiments::TeleopRunReport(o, run, r);
          if (folder) {
            experiments::WriteTrialCsv(folder->File("trial.csv"), r, experiments::TeleopRunDescription(o, run));
            WriteReportJson(folder->File("report.json"), report);
            folder->Commit();
          }
          samples = std::move(r.samples);
        }
        return std::make_pair(nb::cast<nb::dict>(JsonToPython(report)), SeriesDict(std::move(samples)));
      },
      nb::arg("controller"), nb::arg("sample") = 10, nb::arg("seed") = 1, nb::arg("delay_ms") = 0.0,
      nb::arg("jitter_ms") = 0.0, nb::arg("loss") = 0.0, nb::arg("k_hop") = kd.k_hop,
      nb::arg("target_force") = kd.target_force, nb::arg("weber") = kd.weber, nb::arg("scale") = 1.0,
      nb::arg("duration") = 10.0, nb::arg("gains") = nb::none(), nb::arg("out") = nb::none(),
      nb::arg("mjcf_dir") = nb::none(), nb::kw_only(), nb::arg("provenance").none() = nb::none(),
      "One palpation trial in the twin (thesis 4.6), as `rtwin teleop run`: the operator model "
      "scans the gel sample with rod depth `sample` (8, 10, 12 or 14 mm) through the bilateral "
      "`controller` ('perr', 'kff', 'pff' or 'probe') over a channel with one-way delay_ms and "
      "jitter_ms (ms) and packet-loss probability loss; k_hop: operator arm stiffness (N/mm, "
      "[0.2, 2]), target_force: the operator's push (N), weber: the model observer's stiffness "
      "Weber fraction, scale: slave m per master m, duration: trial length (s, [1, 60]). "
      "gains: a design.json of `rtwin teleop design` (default: its optimum, computed). "
      "Returns (report, series): report is the dict of the CLI's report.json (lengths mm, forces "
      "N, stiffness N/mm, time s; wall_s, cpu_s and real_time_factor are timings); series maps "
      "trial.csv's columns to numpy arrays: t (s), phase (str), master_x/y/z, command_x/y/z, "
      "tip_x/y/z (m, world frame W, z up; master is the master position mapped to the slave), "
      "hand_fx/fy/fz, env_fx/fy/fz, sensed_fx/fy/fz (N, world axes) and contact (bool). With "
      "out= (a folder) writes the CLI's trial.csv and report.json as one set (no trial.png). Bad "
      "options raise ValueError naming the argument (the CLI's message with the argument for the flag) and write nothing. The GIL is released.");

  const experiments::TeleopMultirateOptions kt;
  m.def(
      "haptics_teleop",
      [](const std::string& controller, double model_rate, const std::string& paradigm, double duration,
         std::uint64_t seed, double target_force, double k_hop, double delay_ms, double stroke, int cells,
         int vertices_per_cell, std::optional<int> order, double rel_tol, int relinearize_every,
         const nb::handle& out, const nb::handle& mjcf_dir, const Provenance* provenance) {
        experiments::TeleopMultirateOptions o;
        o.controller = experiments::ParseControllerOption(controller, "controller");
        o.common.seed = seed;
        o.common.target_force = target_force;
        o.common.k_hop = k_hop;
        o.common.delay_ms = delay_ms;
        o.common.duration = duration;
        o.model_rate_hz = model_rate;
        o.paradigms = experiments::ParseMultirateParadigms(paradigm, "paradigm");
        o.pad.cells = cells;
        o.pad.vertices_per_cell = vertices_per_cell;
        o.reduced.order = order.value_or(0);
        o.reduced.rel_tol = rel_tol;
        o.reduced.relinearize_every = relinearize_every;
        o.stroke_half_length_m = stroke;
        o.arm_xml = MjcfDirArgument(mjcf_dir) + "/rtw_arm_probe.xml";
        experiments::CheckTeleopMultirateOptions(o);
        const std::string dir = PathArgument(out, "out");
        nlohmann::json report;
        {
          nb::gil_scoped_release release;
          std::unique_ptr<OutputFolder> folder;
          if (!dir.empty()) folder = std::make_unique<OutputFolder>(dir, "haptics multirate --teleop", provenance);
          const experiments::TeleopMultirateRun run = experiments::RunTeleopMultirate(o);
          if (folder) {
            run.WriteReport(folder->File("report.json"));
            run.WriteTrialCsv(folder->File("trial.csv"));
            folder->Commit();
          }
          report = run.report;
        }
        return nb::cast<nb::dict>(JsonToPython(report));
      },
      nb::arg("controller"), nb::arg("model_rate") = kt.model_rate_hz, nb::arg("paradigm") = "all",
      nb::arg("duration") = kt.common.duration, nb::arg("seed") = kt.common.seed,
      nb::arg("target_force") = kt.common.target_force, nb::arg("k_hop") = kt.common.k_hop,
      nb::arg("delay_ms") = kt.common.delay_ms, nb::arg("stroke") = kt.stroke_half_length_m,
      nb::arg("cells") = kt.pad.cells, nb::arg("vertices_per_cell") = kt.pad.vertices_per_cell,
      nb::arg("order") = nb::none(), nb::arg("rel_tol") = kt.reduced.rel_tol,
      nb::arg("relinearize_every") = kt.reduced.relinearize_every, nb::arg("out") = nb::none(),
      nb::arg("mjcf_dir") = nb::none(), nb::kw_only(), nb::arg("provenance").none() = nb::none(),
      "Teleoperation on the multirate flex pad, as `rtwin haptics multirate --teleop`: the "
      "operator presses and strokes (+- stroke m) the haptics study pad through `controller` "
      "('perr', 'kff', 'pff' or 'probe') and the twin's probe arm; the pad's force comes from the "
      "multirate model (the pad at model_rate Hz, `paradigm` 'zoh', 'lpf', 'local', 'reduced' or "
      "'all' at 1 kHz; reduced: linearised every relinearize_every updates, 0: once, to `order` "
      "or within rel_tol), compared with the same loop on the pad at 1 kHz. duration: trial "
      "length (s, [1, 60]); seed, target_force (N), k_hop (N/mm), delay_ms (ms) as teleop_run. "
      "Returns the dict of the CLI's report.json (per paradigm felt_snr_db, felt_lag_ms, "
      "open_loop_env_snr_db, tip_rms_from_reference_mm, stable, ...; wall_s, cpu_s and the "
      "*_cpu_* fields are timings). With out= (a folder) writes the CLI's report.json and trial.csv as "
      "one set (no teleop.png). Bad options raise ValueError naming the argument (the CLI's "
      "message with the argument for the flag) and write nothing. The GIL is released.");

#define RTW_COMPARE_PARAMS                                                                                \
  const nb::handle &controllers, const nb::handle &samples, int trials, int jobs, std::uint64_t seed,   \
      double delay_ms, double jitter_ms, double loss, double k_hop, double target_force, double weber, \
      double scale, double duration, int subjects, const std::string &task, double position_weber,     \
      double ideal_noise
#define RTW_COMPARE_ARGS                                                                                  \
  controllers, samples, trials, jobs, seed, delay_ms, jitter_ms, loss, k_hop, target_force, weber, scale, \
      duration, subjects, task, position_weber, ideal_noise
#define RTW_COMPARE_NB_ARGS                                                                                    \
  nb::arg("controllers") = "perr,kff,pff,probe", nb::arg("samples") = "8,10,12,14", nb::arg("trials") = 20,   \
      nb::arg("jobs") = 0, nb::arg("seed") = 1, nb::arg("delay_ms") = 0.0, nb::arg("jitter_ms") = 0.0,         \
      nb::arg("loss") = 0.0, nb::arg("k_hop") = kd.k_hop, nb::arg("target_force") = kd.target_force,           \
      nb::arg("weber") = kd.weber, nb::arg("scale") = 1.0, nb::arg("duration") = 10.0, nb::arg("subjects") = 1, \
      nb::arg("task") = "scan", nb::arg("position_weber") = experiments::ObserverSet{}.position_weber,        \
      nb::arg("ideal_noise") = experiments::ObserverSet{}.ideal_force_sd
  m.def(
      "teleop_compare",
      [](RTW_COMPARE_PARAMS, bool plots, const nb::handle& out, const nb::handle& mjcf_dir,
         const Provenance* provenance) {
        const experiments::TeleopCompareOptions o = CompareOptions(RTW_COMPARE_ARGS, mjcf_dir);
        return CompareInto(o, out, plots, provenance, [](const experiments::TeleopCompare& c) { return experiments::RunTeleopCompare(c); });
      },
      RTW_COMPARE_NB_ARGS, nb::arg("plots") = true, nb::arg("out") = nb::none(), nb::arg("mjcf_dir") = nb::none(),
      nb::kw_only(), nb::arg("provenance").none() = nb::none(),
      "The palpation experiment (thesis 4.6), as `rtwin teleop compare`: every controller of "
      "`controllers` (a comma-separated str or a list of 'perr', 'kff', 'pff', 'probe', each with "
      "the design tools' optimum gains) on every sample of `samples` (rod depths in mm: a str "
      "'8,10' or a list [8, 10]), `trials` seeded trials each (seeds drawn from `seed`), on `jobs` "
      "threads (0: all cores), for `subjects` operator profiles (1-3) on `task` ('scan' or 'tap'); "
      "position_weber and ideal_noise (N per 10 ms) parameterise the compliance and ideal observers. "
      "Channel and operator options as teleop_run (delay_ms, jitter_ms "
      "ms; k_hop N/mm; target_force N; duration s). Returns the dict of the CLI's report.json: "
      "per controller its gains, percent correct per sample, tracking (mm) and force (N) means, "
      "unstable runs and every run's metrics; table (the text the CLI prints); statistics (the "
      "study.json of scripts/plot_teleop_study.py, as the CLI's; plots=False: {'skipped': "
      "'--no-plots'}, the CLI's --no-plots); wall_s, cpu_s and each run's wall_s, cpu_s are "
      "timings. With out= (a folder) writes the CLI's set: report.json, psychometric.png and "
      "paired.png. Bad options raise ValueError naming the argument (the CLI's message with the "
      "argument for the flag) and write nothing. The GIL is released while the trials run.");

  m.def(
      "teleop_compare_part",
      [](RTW_COMPARE_PARAMS, const nb::handle& subset_subjects, const nb::handle& subset_samples,
         const nb::handle& subset_trials, const nb::handle& subset_controllers, const nb::handle& mjcf_dir) {
        const experiments::TeleopCompareOptions o = CompareOptions(RTW_COMPARE_ARGS, mjcf_dir);
        experiments::TeleopCompareSubset s;
        for (int k : IntListArgument(subset_subjects)) s.subjects.push_back(k - 1);  // s<k>
        s.trials = IntListArgument(subset_trials);
        if (!subset_samples.is_none()) {
          s.sample_depths_mm = experiments::ParseSampleList(ListArgument(subset_samples), "subset_samples");
        }
        if (!subset_controllers.is_none()) {
          s.controllers = experiments::ParseControllerList(ListArgument(subset_controllers), "subset_controllers");
        }
        experiments::CheckTeleopCompareOptions(o);
        experiments::CheckTeleopCompareSubset(o, s);  // before the scenes load
        nlohmann::json part;
        {
          nb::gil_scoped_release release;
          const experiments::TeleopCompare c = experiments::PrepareTeleopCompare(o);
          part = experiments::RunTeleopCompareSubset(c, s);
        }
        return nb::cast<nb::dict>(JsonToPython(part));
      },
      RTW_COMPARE_NB_ARGS, nb::arg("subset_subjects") = nb::none(), nb::arg("subset_samples") = nb::none(),
      nb::arg("subset_trials") = nb::none(), nb::arg("subset_controllers") = nb::none(),
      nb::arg("mjcf_dir") = nb::none(),
      "A part of the teleop_compare study (the same options): only the runs of subset_subjects "
      "(numbers k of the profiles s<k>), subset_samples (rod depths, mm), subset_trials (0-based, "
      "as the report's 'trial') and subset_controllers, each None for all of the study's. Returns "
      "the part, a JSON-able dict (kind 'teleop-compare-part'; per run its controller, subject "
      "index, sample_depth_mm, trial, seed, its entry of the report and the exact values of the "
      "report's means), for teleop_compare_merge. An item outside the study raises ValueError "
      "'subset.<list>: ...'. The GIL is released.");

  m.def(
      "teleop_compare_merge",
      [](const std::vector<nb::object>& parts, RTW_COMPARE_PARAMS, double wall_s, double cpu_s, bool plots,
         const nb::handle& out, const nb::handle& mjcf_dir, const Provenance* provenance) {
        const experiments::TeleopCompareOptions o = CompareOptions(RTW_COMPARE_ARGS, mjcf_dir);
        std::vector<nlohmann::json> ps;
        for (const nb::object& p : parts) ps.push_back(PythonToJson(p, "parts"));
        return CompareInto(o, out, plots, provenance, [&](const experiments::TeleopCompare& c) {
          return experiments::MergeTeleopCompare(c, ps, wall_s, cpu_s);
        });
      },
      nb::arg("parts"), RTW_COMPARE_NB_ARGS, nb::arg("wall_s") = 0.0, nb::arg("cpu_s") = 0.0,
      nb::arg("plots") = true, nb::arg("out") = nb::none(), nb::arg("mjcf_dir") = nb::none(),
      nb::kw_only(), nb::arg("provenance").none() = nb::none(),
      "The teleop_compare report of a study (the same options) from its parts "
      "(teleop_compare_part dicts, in any order, together holding each run once): the report "
      "teleop_compare returns, statistics included, with wall_s and cpu_s (s) as given. With out= "
      "writes teleop_compare's set. A run missing, given twice or of another seed raises "
      "ValueError naming it.");
  m.def(
      "teleop_compare_check",
      [](RTW_COMPARE_PARAMS, const nb::handle& mjcf_dir) {
        const experiments::TeleopCompareOptions o = CompareOptions(RTW_COMPARE_ARGS, mjcf_dir);
        experiments::CheckTeleopCompareOptions(o);
        nlohmann::json names = nlohmann::json::array();
        for (teleop::ControllerKind k : o.controllers) names.push_back(teleop::ControllerName(k));
        const nlohmann::json j = {{"controllers", names}, {"samples", o.sample_depths_mm},
                                  {"trials", o.trials}, {"jobs", o.jobs}, {"seed", o.common.seed},
                                  {"delay_ms", o.common.delay_ms}, {"jitter_ms", o.common.jitter_ms},
                                  {"loss", o.common.loss}, {"k_hop", o.common.k_hop},
                                  {"target_force", o.common.target_force}, {"weber", o.common.weber},
                                  {"scale", o.common.scale}, {"duration", o.common.duration},
                                  {"subjects", o.subjects}, {"task", experiments::PalpationTaskName(o.task)},
                                  {"position_weber", o.position_weber}, {"ideal_noise", o.ideal_force_sd},
                                  {"mjcf_dir", o.mjcf_dir}};
        return nb::cast<nb::dict>(JsonToPython(j));
      },
      RTW_COMPARE_NB_ARGS, nb::arg("mjcf_dir") = nb::none(),
      "Checks the options of teleop_compare (the same arguments) without running or loading "
      "anything (ValueError naming the argument, as teleop_compare's) and returns them as a dict "
      "of teleop_compare's keyword arguments, defaults filled in and lists as lists "
      "(controllers' names, samples in mm).");
#undef RTW_COMPARE_NB_ARGS
#undef RTW_COMPARE_ARGS
#undef RTW_COMPARE_PARAMS
}

}  // namespace rtw::python
