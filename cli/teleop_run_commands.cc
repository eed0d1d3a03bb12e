// `rtwin teleop run` and `rtwin teleop compare`: the palpation experiment of
// thesis 4.6 in the twin (docs/teleop.md, "Teleoperation in the twin").
#include "cli/teleop_run_commands.h"

#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/common.h"
#include "cli/progress.h"
#include "cli/teleop_video.h"
#include "rtwin/src/base/json_file.h"
#include "rtwin/src/base/output.h"
#include "rtwin/teleop/model.h"
#include "rtwin/experiments/palpation_run.h"
#include "rtwin/experiments/palpation_trial.h"

namespace rtw::cli {
namespace {

using teleop::ControllerKind;

struct TrialCommon {
  experiments::PalpationCommonOptions o;
  std::string python;
  bool no_plots = false;
};

void AddTrialCommon(CLI::App* c, TrialCommon* o) {
  c->add_option("--delay-ms", o->o.delay_ms, "One-way channel delay master <-> slave, ms, in [0, 1000]")->capture_default_str();
  c->add_option("--jitter-ms", o->o.jitter_ms, "Channel jitter (uniform, added to the delay), ms, in [0, 1000]")->capture_default_str();
  c->add_option("--loss", o->o.loss, "Channel packet-loss probability in [0, 1)")->capture_default_str();
  c->add_option("--seed", o->o.seed, "Seed of every random draw of the run, in [0, 2^64 - 1]")->capture_default_str();
  c->add_option("--k-hop", o->o.k_hop, "Operator arm stiffness K_hop (4.49), N/mm, in [0.2, 2]")->capture_default_str();
  c->add_option("--target-force", o->o.target_force, "Operator's normal push during the scan, N, in (0, 5]")->capture_default_str();
  c->add_option("--weber", o->o.weber, "Model observer's stiffness Weber fraction, in [0, 2]")->capture_default_str();
  c->add_option("--scale", o->o.scale, "Motion scaling, slave m per master m, in [0.1, 10]")->capture_default_str();
  c->add_option("--duration", o->o.duration,
                 "Trial length, s, in [1, 60] (the operator's timeline scales with it; the experiment is 10 s)")
      ->capture_default_str();
  c->add_option("--python", o->python, "Python with matplotlib for the plots (default: the project's .venv)");
  c->add_flag("--no-plots", o->no_plots, "Do not run scripts/plot_teleop_trial.py");
}

void RunTrialPlot(const TrialCommon& c, const std::vector<std::string>& args) {
  if (c.no_plots) return;
  std::string why;
  if (!RunPlotScript(PlotPython(c.python), ScriptPath("plot_teleop_trial.py"), args, &why)) {
    std::fprintf(stderr, "rtwin: warning: plots skipped: %s\n", why.c_str());
  }
}

// ---- run ---------------------------------------------------------------
struct RunArgs {
  TrialCommon common;
  std::string controller, sample = "10", gains, out;
  bool video = false;
  TrialVideoOptions video_options;
  std::string quality = "fast";
};

void RunTrial(const RunArgs& a, const Provenance* provenance) {
  if (a.out.empty()) throw std::invalid_argument("--out: required");
  if (a.video && (a.video_options.width % 2 != 0 || a.video_options.height % 2 != 0)) {
    throw std::invalid_argument(fmt::format("--width/--height: the video needs even sizes (got {} x {})",
                                            a.video_options.width, a.video_options.height));
  }
  experiments::TeleopRunOptions ro;
  ro.common = a.common.o;
  ro.controller = experiments::ParseControllerOption(a.controller, "--controller");
  ro.sample_depth_mm = experiments::ParseSampleDepth(a.sample, "--sample");
  ro.gains = a.gains;
  ro.mjcf_dir = MjcfDir();
  const experiments::TeleopRun run = experiments::PrepareTeleopRun(ro);
  const ControllerKind kind = run.kind;
  const int depth = run.depth;
  OutputFolder out(a.out, "teleop run", provenance);
  // The video samples the running trial (an observer: the trial's results
  // are the same without it); a renderer or ffmpeg that cannot start fails
  // the run before it simulates, and nothing is written.
  std::unique_ptr<TrialVideo> video;
  if (a.video) {
    TrialVideoOptions vo = a.video_options;
    vo.quality = a.quality == "full" ? media::Quality::kFull : media::Quality::kFast;
    vo.title = fmt::format("{}, {} mm, seed {}", teleop::ControllerName(kind), depth, ro.common.seed);
    video = std::make_unique<TrialVideo>(*run.scene, out.File("video.mp4"), vo);
  }
  std::fprintf(stderr, "[teleop run] %s on the %d mm sample, %g s ...\n", teleop::ControllerName(kind), depth,
               ro.common.duration);
  experiments::TrialObserver observer;
  if (video) {
    observer = [&video](const mjData* d, const experiments::PalpationTrialController& c) { video->Observe(d, c); };
  }
  const experiments::PalpationTrialResult r = experiments::RunPalpationTrial(*run.scene, teleop::PhantomModel(), run.trial, true, observer);
  if (video) video->Finish();
  nlohmann::json j = experiments::TeleopRunReport(ro, run, r);
  if (video) {
    j["video"] = {{"file", "video.mp4"},
                  {"frames", video->frames()},
                  {"width", video->frame_width()},  // the view and its side panel
                  {"height", a.video_options.height},
                  {"fps", a.video_options.fps},
                  {"camera", video->camera()},
                  {"arrow_mm_per_N", a.video_options.arrow_mm_per_newton},
                  {"render_s", video->render_seconds()},
                  {"encode_s", video->encode_seconds()},
                  {"wall_s", r.observer_wall_seconds}};
  }
  experiments::WriteTrialCsv(out.File("trial.csv"), r, experiments::TeleopRunDescription(ro, run));
  {
    std::ofstream f(out.File("report.json"));
    f << j.dump(2) << "\n";
  }
  RunTrialPlot(a.common, {"trial", out.File("trial.csv"), out.File("trial.png")});
  out.Commit();
  const auto& m = r.metrics;
  std::cout << fmt::format(
      "{} on the {} mm sample: {}{}\n  free-space tracking rms {:.3f} mm, max {:.3f} mm\n"
      "  force: push felt - environment rms {:.3f} N, felt/environment {:.3f}, mean push {:.3f} N\n"
      "  stiffness felt  - half {:.4f}  + half {:.4f} N/mm\n  stiffness true  - half {:.4f}  + half {:.4f} N/mm\n"
      "  rod on the {} half; observer answered {} ({})\n  {:.2f} s simulated in {:.2f} s wall, {:.2f} s CPU\n",
      teleop::ControllerName(kind), depth, m.stable() ? "stable" : "UNSTABLE", m.stable() ? "" : " (incomplete: " + experiments::StopReasonText(m.run) + ")",
      teleop::kMm * m.free_rms_m, teleop::kMm * m.free_max_m, m.force_rms_error, m.force_ratio, m.mean_push,
      m.felt_stiffness[0] / teleop::kMm, m.felt_stiffness[1] / teleop::kMm, m.true_stiffness[0] / teleop::kMm,
      m.true_stiffness[1] / teleop::kMm, m.rod_side > 0 ? "+" : "-",
      m.answer == 0 ? "nothing" : (m.answer > 0 ? "+" : "-"), m.correct ? "correct" : "wrong", m.simulated,
      r.wall_seconds, r.cpu_seconds);
}

// ---- compare -----------------------------------------------------------
struct CompareArgs {
  TrialCommon common;
  std::string controllers = "perr,kff,pff,probe", samples = "8,10,12,14";
  int trials = 20, jobs = 0, subjects = 1;
  std::string task = "scan";
  double position_weber = experiments::ObserverSet{}.position_weber;
  double ideal_force_sd = experiments::ObserverSet{}.ideal_force_sd;
  std::string out;
  bool progress = false;
};

// The statistics of the study (scripts/plot_teleop_study.py: intervals,
// paired differences, the binomial GLM, psychometric.png, paired.png) into
// the folder; its study.json becomes the report's "statistics". Without
// Python or its libraries the report says why and the command goes on.
nlohmann::json RunStudyScript(const TrialCommon& c, const std::string& report, const std::string& folder) {
  if (c.no_plots) return {{"skipped", "--no-plots"}};
  std::string why;
  if (!RunPlotScript(PlotPython(c.python), ScriptPath("plot_teleop_study.py"), {report, folder}, &why)) {
    std::fprintf(stderr, "rtwin: warning: statistics and plots skipped: %s\n", why.c_str());
    return {{"skipped", why}};
  }
  std::ifstream f(folder + "/study.json");
  nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
  if (j.is_discarded()) return {{"skipped", "study.json unreadable"}};
  return j;
}

void RunCompare(const CompareArgs& a, const Provenance* provenance) {
  experiments::TeleopCompareOptions co;
  co.common = a.common.o;
  co.controllers = experiments::ParseControllerList(experiments::SplitWordList(a.controllers), "--controllers");
  co.sample_depths_mm = experiments::ParseSampleList(experiments::SplitWordList(a.samples), "--samples");
  co.trials = a.trials;
  co.jobs = a.jobs;
  co.subjects = a.subjects;
  co.task = experiments::ParsePalpationTask(a.task, "--task");
  co.position_weber = a.position_weber;
  co.ideal_force_sd = a.ideal_force_sd;
  co.mjcf_dir = MjcfDir();
  if (a.out.empty()) throw std::invalid_argument("--out: required");
  OutputFolder out(a.out, "teleop compare", provenance);  // a bad --out fails before the gains are designed
  const experiments::TeleopCompare c = experiments::PrepareTeleopCompare(co);
  std::fprintf(stderr, "[teleop compare] %zu trials (%zu controllers x %zu samples x %d) on %d threads\n",
               c.trial_count(), c.kinds.size(), c.depths.size(), a.trials, c.threads);
  ProgressBar bar("teleop compare", static_cast<std::int64_t>(c.trial_count()), a.progress);
  nlohmann::json report;
  try {
    report = experiments::RunTeleopCompare(c, bar.counter());
  } catch (...) {
    bar.Finish();
    throw;
  }
  bar.Finish();
  {
    std::ofstream f(out.File("report.json"));
    f << report.dump(2) << "\n";
  }
  out.File("psychometric.png");
  out.File("paired.png");
  const std::string study_json = out.File("study.json");
  nlohmann::json stats = RunStudyScript(a.common, out.File("report.json"), out.temporary_path());
  std::remove(study_json.c_str());
  report["statistics"] = stats;
  RequireFiniteJson(report, "teleop compare: report.json");
  {
    std::ofstream f(out.File("report.json"));
    f << report.dump(2) << "\n";
    if (!f.good()) throw std::runtime_error("cannot write " + out.File("report.json"));
  }
  out.Commit();
  std::cout << report["table"].get<std::string>()
            << (stats.contains("table") && stats["table"].is_string() ? stats["table"].get<std::string>() : "")
            << fmt::format("{} trials in {:.1f} s wall, {:.1f} s CPU on {} threads\n", c.trial_count(),
                           report["wall_s"].get<double>(), report["cpu_s"].get<double>(), c.threads);
}

}  // namespace

void AddTeleopRunCommands(CLI::App* group, const Provenance* provenance) {
  auto ra = std::make_shared<RunArgs>();
  CLI::App* r = group->add_subcommand("run", "One 10 s palpation trial in the twin: trial.csv, report.json, trial.png (and video.mp4 with --video)");
  AddTrialCommon(r, &ra->common);
  r->add_option("--controller", ra->controller, "perr | kff | pff | probe")->required();
  r->add_option("--sample", ra->sample, "Gel sample: rod depth 8, 10, 12 or 14 mm")->capture_default_str();
  r->add_option("--gains", ra->gains, "design.json of `rtwin teleop design` (default: its optimum, computed)");
  r->add_flag("--video", ra->video,
              "Also write video.mp4: the laparoscope's view of the trial with the force arrows (F_e green, "
              "F_h orange)");
  TrialVideoOptions& vo = ra->video_options;
  r->add_option("--width", vo.width, "Video frame width (px, even)")->check(CLI::Range(16, 4096))->capture_default_str();
  r->add_option("--height", vo.height, "Video frame height (px, even)")->check(CLI::Range(16, 4096))->capture_default_str();
  r->add_option("--fps", vo.fps, "Video frames per second of simulated time")
      ->check(CLI::Range(1.0, 240.0))
      ->capture_default_str();
  r->add_option("--quality", ra->quality,
                "Video: fast (no shadows, reflections or antialiasing) or full (the model's settings)")
      ->check(CLI::IsMember({"fast", "full"}))
      ->capture_default_str();
  r->add_option("--crf", vo.crf, "Video: x264 quality, 0 (lossless) to 51")->check(CLI::Range(0, 51))->capture_default_str();
  r->add_option("--arrow-scale", vo.arrow_mm_per_newton, "Video: force arrow length, mm per N")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  r->add_option("--out", ra->out, "Output folder")->required();
  r->callback([ra, provenance] { RunTrial(*ra, provenance); });

  auto ca = std::make_shared<CompareArgs>();
  CLI::App* c = group->add_subcommand(
      "compare", "The palpation experiment (thesis 4.6), paired: subjects x samples x trials x controllers; report.json (with the statistics), psychometric.png, paired.png");
  AddTrialCommon(c, &ca->common);
  c->add_option("--controllers", ca->controllers, "Comma-separated: perr,kff,pff,probe")->capture_default_str();
  c->add_option("--samples", ca->samples, "Comma-separated rod depths (mm): 8,10,12,14")->capture_default_str();
  c->add_option("--trials", ca->trials, "Trials per controller and sample, in [1, 1000]")->capture_default_str();
  c->add_option("--jobs", ca->jobs, "Worker threads, in [0, 256] (0: all cores)")->capture_default_str();
  c->add_option("--subjects", ca->subjects, "Operator profiles s1 .. sN (subjects of the study), N in [1, 3]")
      ->check(CLI::Range(1, experiments::kSubjectCount))
      ->capture_default_str();
  c->add_option("--task", ca->task, "scan (the thesis's 2 Hz palpation) or tap (20 Hz: force at 20-40 Hz)")
      ->check(CLI::IsMember({"scan", "tap"}))
      ->capture_default_str();
  c->add_option("--position-weber", ca->position_weber, "Compliance observer's depth Weber fraction, in [0.01, 2]")
      ->check(CLI::Range(0.01, 2.0))
      ->capture_default_str();
  c->add_option("--ideal-noise", ca->ideal_force_sd, "Ideal observer's force noise, N per 10 ms sample, in [0.01, 10]")
      ->check(CLI::Range(0.01, 10.0))
      ->capture_default_str();
  c->add_flag("--progress", ca->progress, "Show the progress bar also when stderr is not a terminal");
  c->add_option("--out", ca->out, "Output folder")->required();
  c->callback([ca, provenance] { RunCompare(*ca, provenance); });
}

}  // namespace rtw::cli
