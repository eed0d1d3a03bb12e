// rtwin replay, replay-merge, synth-trial and ports (docs/replay.md).
//
// Every command reads and validates all of its input before it writes
// anything: bad input (InputError, std::invalid_argument) leaves no output
// and exits with status 2 through main.cc.
#include "cli/replay_commands.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "cli/common.h"
#include "cli/progress.h"
#include "rtwin/replay/dynamic_replay.h"
#include "rtwin/replay/placement.h"
#include "rtwin/replay/ports.h"
#include "rtwin/replay/replay.h"
#include "rtwin/replay/report.h"
#include "rtwin/replay/run.h"
#include "rtwin/replay/setup.h"
#include "rtwin/replay/synthetic_trial.h"
#include "rtwin/replay/trial.h"
#include "rtwin/src/base/csv.h"
#include "rtwin/src/base/parallel.h"
#include "rtwin/src/base/text.h"
#include "rtwin/twin/model.h"

namespace rtw::cli {
namespace {

namespace fs = std::filesystem;
using namespace rtw::replay;  // NOLINT: the commands are this library's front end

// Options shared by replay and ports.
struct CommonArgs {
  std::vector<std::string> trials;
  std::string format = "auto", placement, limits, geometry, out;
  double rate = 0;
  int jobs = 0;
  bool exact_legs = false, progress = false, no_plots = false;
  double singular_deg = 10.0;
  double idle_speed = 0, idle_angular = 0.2, idle_min_time = 1.0;
};

void AddCommonOptions(CLI::App* cmd, CommonArgs* a) {
  cmd->add_option("TRIAL", a->trials,
                  "Trial files (rtwin CSV, JIGSAWS .txt, d-lfd Arm1_/Arm2_*.csv)")
      ->required();
  cmd->add_option("--format", a->format, "Input format: auto (by file name), rtwin, jigsaws, dlfd")
      ->capture_default_str();
  cmd->add_option("--rate", a->rate,
                  "Sample rate (Hz) of formats without time stamps (default: jigsaws 30, dlfd 20)")
      ->check(
          [](const std::string& text) {
            // Given, it must be a positive finite number: 0 and nan used
            // to fall back to the default silently.
            char* end = nullptr;
            const double x = std::strtod(text.c_str(), &end);
            if (end == text.c_str() || *end != '\0' || !(x > 0) || !std::isfinite(x)) {
              return std::string("must be a positive number of Hz");
            }
            return std::string();
          },
          "RATE > 0");
  cmd->add_option("--placement", a->placement,
                  "Placement JSON (docs/replay.md): X_SX, ports X_SF, tool offsets, streams, "
                  "limits; default: the training box, tracker frame = S");
  cmd->add_option("--limits", a->limits,
                  "Joint limits: as_built or next_generation (overrides the placement; "
                  "default: as built; with --geometry, the file's own)");
  AddGeometryOption(cmd, &a->geometry);
  cmd->add_option("--out", a->out, "Output folder")->required();
  cmd->add_option("--jobs", a->jobs, "Threads (default: all cores)")->check(CLI::Range(1, 1024));
  cmd->add_flag("--exact-legs", a->exact_legs, "Exact leg model (lead-screw pitch)");
  cmd->add_option("--singular-deg", a->singular_deg,
                  "Yaw below this (deg) counts as near the wrist singularity")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 90.0));
  cmd->add_option("--idle-speed", a->idle_speed,
                  "Remove idle stretches: tool speed below this (m/s; 0: keep everything)")
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_option("--idle-angular", a->idle_angular,
                  "Idle also needs the angular speed below this (rad/s)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--idle-min-time", a->idle_min_time, "Shortest idle stretch removed (s)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e6));
  cmd->add_flag("--progress", a->progress, "Show a progress bar even when stderr is no terminal");
  cmd->add_flag("--no-plots", a->no_plots, "Do not run scripts/plot_replay.py");
}

// The shared settings of replay and ports (replay/setup.h), parsed in the
// order of the checks: geometry file, format, placement file, limits.
struct SetupInputs {
  std::optional<SlaveGeometry> geometry;
  PlacementChoice placement;
  ReplaySettings settings;
};

SetupInputs ParseSetup(const CommonArgs& a) {
  SetupInputs in;
  if (!a.geometry.empty()) in.geometry = ActiveGeometry(a.geometry);
  ReplaySettings& settings = in.settings;
  settings.format = TrialFormatFromWord(a.format);
  in.placement = a.placement.empty() ? DefaultPlacementFor(settings.format, a.trials)
                                     : PlacementChoice{LoadPlacement(a.placement), a.placement};
  settings.limits = ParseLimitSetWord(a.limits, "--limits");
  settings.rate = a.rate;
  settings.jobs = a.jobs;
  settings.exact_legs = a.exact_legs;
  settings.singular_deg = a.singular_deg;
  settings.idle_speed = a.idle_speed;
  settings.idle_angular = a.idle_angular;
  settings.idle_min_time = a.idle_min_time;
  return in;
}

ReplaySetup MakeSetup(const CommonArgs& a) {
  SetupInputs in = ParseSetup(a);
  return MakeReplaySetup(std::move(in.geometry), std::move(in.placement.placement),
                         std::move(in.placement.source), in.settings);
}

void Plot(bool skip, const std::vector<std::string>& args) {
  if (skip) return;
  std::string why;
  if (!RunPlotScript(PlotPython(), ScriptPath("plot_replay.py"), args, &why)) {
    std::fprintf(stderr, "rtwin: warning: plots skipped: %s\n", why.c_str());
  }
}

void AddReplayCommand(CLI::App* app, const Provenance* provenance) {
  struct Args : CommonArgs {
    std::string shard, sim_scene;
    bool sim = false, per_trial = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app->add_subcommand(
      "replay",
      "Replay tracked trials through the slave IK: joint ranges, limits, singularity "
      "(report.json, joints_<arm>.csv, plots)");
  AddCommonOptions(cmd, args.get());
  cmd->add_option("--shard", args->shard,
                  "Replay only part I/N of the trials (I = 0..N-1, contiguous blocks); "
                  "combine the shards' folders with replay-merge");
  cmd->add_flag("--per-trial", args->per_trial,
                "Also print one row per trial and arm: reachability, limit hits, smallest yaw, "
                "joint ranges, ranges apart from the winding (report.json per_trial holds them "
                "always)");
  cmd->add_flag("--sim", args->sim,
                "Also drive the MuJoCo twin with each joint trajectory through its 1 kHz "
                "servo: tool-tip tracking error, loop residuals, contacts (report.json "
                "trials[].sim)");
  cmd->add_option("--sim-scene", args->sim_scene,
                  "Scene for --sim (default: mjcf/rtw/scene_bimanual.xml, both arms and the "
                  "box; its ports must be the placement's)");
  cmd->callback([args, provenance] {
    ReplayRunOptions o;
    o.shard = args->shard.empty() ? Shard{} : ParseShard(args->shard, "--shard");
    SetupInputs in = ParseSetup(*args);
    o.trials = args->trials;
    o.geometry = std::move(in.geometry);
    o.placement = std::move(in.placement);
    o.settings = in.settings;
    o.sim = args->sim;
    o.sim_scene = args->sim_scene.empty() ? DefaultBimanualScene() : args->sim_scene;
    std::unique_ptr<ProgressBar> bar;
    ReplayCallbacks callbacks;
    callbacks.replay_started = [&](std::int64_t samples) {
      bar = std::make_unique<ProgressBar>("replay", samples, args->progress);
      return bar->counter();
    };
    callbacks.replay_finished = [&] { bar->Finish(); };
    callbacks.trial_simulated = [](const TrialResult& r, const SimResult& sim) {
      for (Arm arm : {Arm::kLeft, Arm::kRight}) {
        const ArmSimResult& a = sim.arms[static_cast<int>(arm)];
        if (!a.active) continue;
        std::cout << fmt::format(
            "sim {} {}: tool-tip error rms {:.2f} mm, max {:.2f} mm; loop residual max "
            "{:.3g}\n",
            r.name, ArmName(arm), 1e3 * a.tip_rms, 1e3 * a.tip_max, a.max_equality_residual);
      }
      std::cout << SimContactLine(r.name, SimToJson(sim));
    };
    const ReplayRunResult run = RunReplay(o, callbacks);
    // The plots go into the set before it is swapped in (none after a fault).
    WriteReplayOutputs(run.report, run.trials, args->out, [&](const std::string& tmp) {
      if (!run.fault) Plot(args->no_plots, {"replay", tmp});
    }, provenance);
    if (args->per_trial) std::cout << PerTrialTable(run.report);
    std::cout << SummaryTable(run.report);
    if (o.shard.count > 1) {
      std::cout << fmt::format(
          "shard {}/{}: trials {}..{} of {}\n", o.shard.index, o.shard.count, run.first_trial,
          run.first_trial + static_cast<int>(run.trials.size()) - 1, run.trials_total);
    }
    std::cout << "wrote " << (fs::path(args->out) / "report.json").string() << "\n";
    if (run.fault) {
      std::cerr << fmt::format(
          "rtwin replay --sim: the simulation of trial {} stopped; {} holds the results up "
          "to then, marked incomplete (report.json: \"complete\": false); no plots\n",
          Clip(run.fault_trial), args->out);
      throw twin::SimulationError(*run.fault);
    }
  });
}

void AddReplayMergeCommand(CLI::App* app, const Provenance* provenance) {
  struct Args {
    std::vector<std::string> dirs;
    std::string out;
    bool no_plots = false, per_trial = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app->add_subcommand(
      "replay-merge", "Merge the output folders of `rtwin replay --shard I/N` runs");
  cmd->add_option("DIR", args->dirs, "Shard output folders (every I of 0..N-1 once)")->required();
  cmd->add_option("--out", args->out, "Output folder of the merged report")->required();
  cmd->add_flag("--no-plots", args->no_plots, "Do not run scripts/plot_replay.py");
  cmd->add_flag("--per-trial", args->per_trial,
                "Also print one row per trial and arm (as rtwin replay --per-trial)");
  cmd->callback([args, provenance] {
    const nlohmann::json merged =
        MergeShards(args->dirs, args->out, [&](const std::string& tmp) { Plot(args->no_plots, {"replay", tmp}); }, provenance);
    if (args->per_trial) std::cout << PerTrialTable(merged);
    std::cout << SummaryTable(merged);
    std::cout << "wrote " << (fs::path(args->out) / "report.json").string() << "\n";
  });
}

void AddSynthTrialCommand(CLI::App* app) {
  struct Args {
    SynthOptions o;
    double noise_mm = 0.2, noise_deg = 0.1;
    bool no_drift = false;
    std::string out;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app->add_subcommand(
      "synth-trial",
      "Write a seeded synthetic open-suturing trial (both hands, rtwin trial CSV)");
  cmd->add_option("--seed", args->o.seed, "Random seed, in [0, 2^64 - 1]")->capture_default_str();
  cmd->add_option("--target", args->o.target,
                  "Target 1..6: 1/2 horizontal, 3/4 tilted 45 deg, 5/6 tilted and turned "
                  "-45/+45 deg (docs/replay.md)")
      ->capture_default_str()
      ->check(CLI::Range(1, 6));
  cmd->add_option("--duration", args->o.duration,
                  "Trial length (s) in [0, 3600], 0: the task's natural duration; x --rate at most 2e6 samples")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  cmd->add_option("--rate", args->o.rate, "Sample rate (Hz)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 10000.0));
  cmd->add_option("--noise-mm", args->noise_mm, "Tracker position noise (mm, 1 sigma per axis)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--noise-deg", args->noise_deg,
                  "Tracker orientation noise (deg, 1 sigma per axis)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 45.0));
  cmd->add_flag("--no-drift", args->no_drift, "No slow hand drift");
  cmd->add_option("--out", args->out, "Output trial CSV")->required();
  cmd->callback([args] {
    SynthOptions o = args->o;
    o.position_noise = args->noise_mm * 1e-3;
    o.rotation_noise = args->noise_deg * kDeg;
    o.drift = !args->no_drift;
    const SynthResult r = SynthesizeTrial(o);
    AtomicFile file(args->out, nullptr);  // a trial CSV
    WriteRtwinTrial(r.trial, file.stream());
    file.Commit();
    std::cout << fmt::format(
        "wrote {}: target {}, seed {}, {:.1f} s at {:g} Hz ({} samples per hand; the task "
        "takes {:.1f} s at natural speed)\n",
        args->out, o.target, o.seed, r.trial.streams[0].t.back(), o.rate,
        r.trial.streams[0].t.size(), r.nominal_duration);
  });
}

// "lo:hi:step" (inclusive) or "a,b,c", in the given unit.
std::vector<double> ParseList(const std::string& text, double unit, const std::string& option) {
  std::vector<double> out;
  try {
    if (text.find(':') != std::string::npos) {
      const std::size_t a = text.find(':'), b = text.find(':', a + 1);
      if (b == std::string::npos) throw std::invalid_argument("");
      const double lo = std::stod(text.substr(0, a)), hi = std::stod(text.substr(a + 1, b - a - 1));
      const double step = std::stod(text.substr(b + 1));
      if (!std::isfinite(lo) || !std::isfinite(hi) || !std::isfinite(step)) throw std::invalid_argument("");
      if (!(step > 0) || hi < lo || (hi - lo) / step > 10000) throw std::invalid_argument("");
      for (int k = 0; lo + k * step <= hi + 1e-9 * step; ++k) out.push_back((lo + k * step) * unit);
    } else {
      std::size_t start = 0;
      while (start <= text.size()) {
        const std::size_t comma = std::min(text.find(',', start), text.size());
        std::size_t used = 0;
        const std::string item = text.substr(start, comma - start);
        const double v = std::stod(item, &used);
        // nan and inf parse (std::stod) but are no angle or distance.
        if (used != item.size() || !std::isfinite(v)) throw std::invalid_argument("");
        out.push_back(v * unit);
        start = comma + 1;
      }
    }
  } catch (const std::exception&) {
    throw std::invalid_argument(
        fmt::format("{} '{}': expected lo:hi:step or a comma-separated list", option, text));
  }
  if (out.empty()) throw std::invalid_argument(fmt::format("{} '{}': no values", option, text));
  return out;
}

void AddPortsCommand(CLI::App* app, const Provenance* provenance) {
  struct Args : CommonArgs {
    std::string elevation = "0:60:10", azimuth = "-60:60:15", distance = "0.2", tilt = "0,10";
    int tilt_directions = 4, stride = 0, top = 5;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app->add_subcommand(
      "ports",
      "Search port placements (position on the box wall, approach direction) that keep "
      "the trials reachable within the limits; ports.json, coverage maps");
  AddCommonOptions(cmd, args.get());
  cmd->add_option("--elevation-deg", args->elevation,
                  "Port elevations from the vertical (deg), each in [0, 85]: lo:hi:step (at most 10001 values) or a,b,c")
      ->capture_default_str();
  cmd->add_option("--azimuth-deg", args->azimuth,
                  "Port azimuths about the vertical, relative to the arm's side (deg), each in [-180, 180]")
      ->capture_default_str();
  cmd->add_option("--distance", args->distance, "Port distances from the target (m), each in (0.02, 2)")
      ->capture_default_str();
  cmd->add_option("--tilt-deg", args->tilt,
                  "Tilts of the tool axis off the line to the target (deg), each in [0, 60]")
      ->capture_default_str();
  cmd->add_option("--tilt-directions", args->tilt_directions,
                  "Directions tried for each non-zero tilt")
      ->capture_default_str()
      ->check(CLI::Range(1, 72));
  cmd->add_option("--stride", args->stride,
                  "Use every stride-th sample (default: about 20 Hz)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--top", args->top, "Best placements reported per arm")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->callback([args, provenance] {
    const ReplaySetup s = MakeSetup(*args);
    PortSearchOptions o;
    o.elevations = ParseList(args->elevation, kDeg, "--elevation-deg");
    o.azimuth_offsets = ParseList(args->azimuth, kDeg, "--azimuth-deg");
    o.distances = ParseList(args->distance, 1.0, "--distance");
    o.tilts = ParseList(args->tilt, kDeg, "--tilt-deg");
    o.tilt_directions = args->tilt_directions;
    o.stride = args->stride;
    o.top = args->top;
    ValidatePortSearchOptions(o);
    o.jobs = s.jobs;
    const std::vector<Trial> trials = ReadTrials(args->trials, s.format, args->rate);
    for (const Trial& t : trials) ResolvePlacement(s.placement, t, s.geometry);  // checks names

    ProgressBar bar("ports", 2 * PortCandidateCount(o), args->progress);
    const PortSearchResult result =
        SearchPorts(s.geometry, s.placement, trials, s.options, o, bar.counter());
    bar.Finish();

    nlohmann::json out;
    out["schema"] = "rtwin.ports/1";
    out["objective"] =
        "maximise reachable_fraction (samples within all limits), then "
        "min_normalized_margin (smallest limit margin / limit width)";
    out["units"] = PortsReportUnits();
    out["trials"] = nlohmann::json::array();
    for (const Trial& t : trials) out["trials"].push_back(t.path);
    out["grid"] = {{"elevation_deg", args->elevation},
                   {"azimuth_deg", args->azimuth},
                   {"distance", args->distance},
                   {"tilt_deg", args->tilt},
                   {"tilt_directions", args->tilt_directions}};
    Placement best = s.placement;
    // One set, plots included, swapped in at the end (src/base/output.h).
    OutputFolder folder(args->out, "rtwin ports", provenance);
    for (Arm arm : {Arm::kLeft, Arm::kRight}) {
      const int a = static_cast<int>(arm);
      nlohmann::json arm_json;
      arm_json["searched"] = result.searched[a];
      if (result.searched[a]) {
        const std::vector<PortScore>& scores = result.scores[a];
        arm_json["best"] = nlohmann::json::array();
        for (int k = 0; k < std::min<int>(o.top, static_cast<int>(scores.size())); ++k) {
          arm_json["best"].push_back(ToJson(scores[k]));
        }
        for (const PortScore& sc : scores) {
          if (sc.is_default) arm_json["default"] = ToJson(sc);
        }
        best.arms[a].X_SF = scores.front().X_SF;
        // Coverage map: the best candidate of each (elevation, azimuth).
        AtomicFile f(folder.File(fmt::format("coverage_{}.csv", ArmName(arm))), nullptr);
        f.stream() << "# rtwin ports: each candidate port of the " << ArmName(arm)
                   << " arm; deg, m\n"
                   << "elevation_deg,azimuth_deg,distance,tilt_deg,tilt_direction_deg,x,y,z,"
                      "reachable_fraction,min_normalized_margin,default\n";
        for (const PortScore& sc : scores) {
          f.stream() << fmt::format("{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},"
                                    "{:.6g},{:.6g},{}\n",
                                    sc.spec.elevation / kDeg, sc.spec.azimuth / kDeg,
                                    sc.spec.distance, sc.spec.tilt / kDeg,
                                    sc.spec.tilt_direction / kDeg, sc.X_SF.p.x(), sc.X_SF.p.y(),
                                    sc.X_SF.p.z(), sc.reachable_fraction,
                                    std::isfinite(sc.min_normalized_margin)
                                        ? sc.min_normalized_margin
                                        : std::nan(""),
                                    sc.is_default ? 1 : 0);
        }
        f.Commit();
        const PortScore& b = scores.front();
        const PortScore* d = nullptr;
        for (const PortScore& sc : scores) {
          if (sc.is_default) d = &sc;
        }
        std::cout << fmt::format(
            "{:<6} best port: elevation {:.0f} deg, azimuth {:.0f} deg, distance {:.3f} m, "
            "tilt {:.0f} deg towards {:.0f} deg: within limits {:.1f}% (training-box port "
            "{:.1f}%), min normalised margin {:.3f}\n",
            ArmName(arm), b.spec.elevation / kDeg, b.spec.azimuth / kDeg, b.spec.distance,
            b.spec.tilt / kDeg, b.spec.tilt_direction / kDeg, 100 * b.reachable_fraction,
            d != nullptr ? 100 * d->reachable_fraction : 0.0, b.min_normalized_margin);
      } else {
        std::cout << fmt::format("{:<6} no trial has a stream for this arm\n", ArmName(arm));
      }
      out["arms"][ArmName(arm)] = arm_json;
    }
    {
      AtomicFile f(folder.File("ports.json"), nullptr);  // the folder stamps it
      f.stream() << out.dump(1) << '\n';
      f.Commit();
    }
    {
      AtomicFile f(folder.File("placement_best.json"), nullptr);  // the folder stamps it
      nlohmann::json pj = PlacementToJson(best);
      pj["comment"] = "rtwin ports: the best port of each arm; use with rtwin replay --placement";
      f.stream() << pj.dump(1) << '\n';
      f.Commit();
    }
    Plot(args->no_plots, {"ports", folder.temporary_path()});
    folder.Commit();
    std::cout << "wrote " << (fs::path(args->out) / "ports.json").string() << "\n";
  });
}

}  // namespace

void AddReplayCommands(CLI::App* app, const Provenance* provenance) {
  AddReplayCommand(app, provenance);
  AddReplayMergeCommand(app, provenance);
  AddSynthTrialCommand(app);
  AddPortsCommand(app, provenance);
}

}  // namespace rtw::cli
