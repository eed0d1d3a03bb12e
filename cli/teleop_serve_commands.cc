// `rtwin teleop serve` (the twin as a real-time slave over UDP) and `rtwin
// teleop master` (the reference master), docs/teleop_serve.md.
#include "cli/teleop_serve_commands.h"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/common.h"
#include "rtwin/experiments/palpation_run.h"
#include "rtwin/experiments/teleop_serve.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/output.h"
#include "rtwin/src/base/stop_signal.h"
#include "rtwin/teleop/model.h"

namespace rtw::cli {
namespace {

void AddRunOptions(CLI::App* c, experiments::TeleopRunOptions* o, std::string* controller, std::string* sample) {
  c->add_option("--controller", *controller, "perr | kff | pff | probe")->required();
  c->add_option("--sample", *sample, "Gel sample: rod depth 8, 10, 12 or 14 mm")->capture_default_str();
  c->add_option("--gains", o->gains, "design.json of `rtwin teleop design` (default: its optimum, computed)");
  c->add_option("--seed", o->common.seed, "Seed (serve: the sensor model's; master: the operator's), in [0, 2^64 - 1]")
      ->capture_default_str();
  c->add_option("--k-hop", o->common.k_hop, "Operator arm stiffness K_hop (4.49), N/mm, in [0.2, 2]")
      ->capture_default_str();
  c->add_option("--target-force", o->common.target_force, "Operator's normal push during the scan, N, in (0, 5]")
      ->capture_default_str();
  c->add_option("--weber", o->common.weber, "Model observer's stiffness Weber fraction, in [0, 2]")
      ->capture_default_str();
  c->add_option("--scale", o->common.scale, "Motion scaling, slave m per master m, in [0.1, 10]")->capture_default_str();
}

void FinishRunOptions(experiments::TeleopRunOptions* o, const std::string& controller, const std::string& sample) {
  o->controller = experiments::ParseControllerOption(controller, "--controller");
  o->sample_depth_mm = experiments::ParseSampleDepth(sample, "--sample");
  o->mjcf_dir = MjcfDir();
}

// The library names its options' fields; a few flags are spelled otherwise
// (another unit or a shorter word): the error names the flag the user typed.
template <typename F>
auto WithFlagNames(F&& f) {
  try {
    return f();
  } catch (const OptionError& e) {
    static const std::pair<const char*, const char*> kFlags[] = {
        {"wait_s", "wait"}, {"master_rotation_wxyz", "master_rotation"}, {"max_bytes", "max_packet_bytes"},
        {"rate_hz", "rate"}, {"replay_csv", "replay"}};
    for (const auto& [field, flag] : kFlags) {
      if (e.field() == field) throw OptionError(flag, e.detail());
    }
    throw;
  }
}

// ---- serve ---------------------------------------------------------------
struct ServeArgs {
  experiments::ServeOptions o;
  std::string controller, sample = "10", out, python, scene = "palpation", arms = "left,right";
  double hold_timeout_ms = 20.0;
  std::vector<double> rotation;
  bool no_plots = false, progress = false;
};

void RunServeCommand(ServeArgs& a, const Provenance* provenance) {
  if (a.out.empty()) throw std::invalid_argument("--out: required");
  FinishRunOptions(&a.o.run, a.controller, a.sample);
  a.o.scene = experiments::ParseServeScene(a.scene, "scene");
  a.o.arms = experiments::SplitWordList(a.arms);
  if (!(a.hold_timeout_ms >= 2.0 && a.hold_timeout_ms <= 1000.0)) {
    throw OptionError("hold_timeout", fmt::format("must be in [2, 1000] ms (got {})", a.hold_timeout_ms));
  }
  a.o.hold_timeout_s = a.hold_timeout_ms * 1e-3;
  if (!a.rotation.empty()) {
    if (a.rotation.size() != 4) throw std::invalid_argument("--master-rotation: expected 4 numbers w,x,y,z");
    for (int i = 0; i < 4; ++i) a.o.master_rotation_wxyz[static_cast<std::size_t>(i)] = a.rotation[static_cast<std::size_t>(i)];
  }
  experiments::ServeSession session = WithFlagNames([&] { return experiments::PrepareServe(a.o); });
  OutputFolder out(a.out, "teleop serve", provenance);
  for (const std::string& w : session.warnings) std::fprintf(stderr, "rtwin: warning: %s\n", w.c_str());
  const std::string length = a.o.run.common.duration > 0.0 ? fmt::format("{:g} s", a.o.run.common.duration)
                                                           : std::string("until a signal (at most 1200 s)");
  std::fprintf(stderr, "[teleop serve] %s on the %s: listening on UDP %s, %s from the first packet "
                       "(waiting up to %g s); Ctrl-C ends the session\n",
               teleop::ControllerName(session.run.kind),
               session.box ? "training box" : fmt::format("{} mm sample", session.run.depth).c_str(),
               session.listen.ToString().c_str(), length.c_str(), a.o.wait_s);
  std::fflush(stderr);
  experiments::ServeResult r;
  {
    StopOnSignals signals;
    const bool tty = isatty(fileno(stderr)) != 0;
    r = experiments::RunServe(session, signals.flag(), [&](double t, const experiments::LinkStats& l) {
      if (!tty && !a.progress) return;
      std::fprintf(stderr, "[teleop serve] t %.0f s: %lld packets (%lld bad), %lld overruns\n", t,
                   static_cast<long long>(l.accepted), static_cast<long long>(l.datagrams - l.accepted),
                   static_cast<long long>(l.overruns));
    });
  }
  if (r.ended_by == "no_master") {
    throw std::runtime_error(fmt::format("teleop serve: no master packet on UDP {} within {} s (--wait)",
                                         session.listen.ToString(), a.o.wait_s));
  }
  const nlohmann::json j = experiments::ServeReport(session, r);
  experiments::WriteServeTrials(session, r, [&](const std::string& name) { return out.File(name); });
  {
    std::ofstream f(out.File("report.json"));
    f << j.dump(2) << "\n";
  }
  if (!a.no_plots && session.box == nullptr) {
    std::string why;
    if (!RunPlotScript(PlotPython(a.python), ScriptPath("plot_teleop_trial.py"),
                       {"trial", out.File("trial.csv"), out.File("trial.png")}, &why)) {
      std::fprintf(stderr, "rtwin: warning: plots skipped: %s\n", why.c_str());
    }
  }
  out.Commit();
  std::cout << fmt::format("teleop serve: ended by {} after {:.2f} s, scheduler {}\n", r.ended_by,
                           r.trial.metrics.simulated, r.scheduler);
  for (const experiments::ServedArmResult& arm : r.arms) {
    const nlohmann::json l = experiments::LinkStatsJson(arm.link);
    const nlohmann::json& rtt = l["round_trip_ms"];
    std::cout << fmt::format(
        "  {} arm: packets {} accepted of {} datagrams ({:.1f} Hz), lost {}, late {}, out of order {}, bad {}, "
        "foreign {}\n    round trip ms p50 {} p99 {} max {}; longest gap {} ms; holds {}\n",
        arm.name, arm.link.accepted, arm.link.datagrams, l["accepted_rate_hz"].get<double>(), arm.link.lost,
        arm.link.late, arm.link.out_of_order, l["dropped"]["bad_total"].get<std::int64_t>(), arm.link.foreign,
        rtt.value("p50", nlohmann::json(nullptr)).dump(), rtt.value("p99", nlohmann::json(nullptr)).dump(),
        rtt.value("max", nlohmann::json(nullptr)).dump(), l["longest_gap_ms"].dump(), arm.holds.size());
  }
  const experiments::LinkStats& timing = r.arms.at(0).link;
  std::cout << fmt::format("  periods {}, overruns {} ({:.3f} %)\n", timing.periods, timing.overruns,
                           timing.periods ? 100.0 * static_cast<double>(timing.overruns) /
                                                static_cast<double>(timing.periods)
                                          : 0.0);
}

// ---- master --------------------------------------------------------------
struct MasterArgs {
  experiments::ReferenceMasterOptions o;
  double answer_wait_ms = 0.5;
  std::string controller, sample = "10", out;
};

void RunMasterCommand(MasterArgs& a, const Provenance* provenance) {
  FinishRunOptions(&a.o.run, a.controller, a.sample);
  if (!(a.answer_wait_ms >= 0.0 && a.answer_wait_ms <= 900.0 / a.o.rate_hz)) {
    throw OptionError("answer_wait", fmt::format("must be in [0, 0.9 / rate] = [0, {:.6g}] ms (got {})",
                                                 900.0 / a.o.rate_hz, a.answer_wait_ms));
  }
  a.o.answer_wait_s = a.answer_wait_ms * 1e-3;
  std::unique_ptr<OutputFolder> out;
  if (!a.out.empty()) out = std::make_unique<OutputFolder>(a.out, "teleop master", provenance);
  experiments::ReferenceMasterResult r;
  {
    StopOnSignals signals;
    r = WithFlagNames([&] { return experiments::RunReferenceMaster(a.o, signals.flag()); });
  }
  const nlohmann::json j = experiments::ReferenceMasterJson(a.o, r);
  if (out) {
    {
      std::ofstream f(out->File("master.json"));
      f << j.dump(2) << "\n";
    }
    out->Commit();
  }
  const nlohmann::json& rtt = j["round_trip_ms"];
  std::cout << fmt::format("teleop master: {} packets sent, {} replies ({} in a hold), round trip ms p50 {} p99 {}; "
                           "{} of {} periods overran\n",
                           r.sent, r.replies, r.hold_replies, rtt.value("p50", nlohmann::json(nullptr)).dump(),
                           rtt.value("p99", nlohmann::json(nullptr)).dump(), r.overruns, r.periods);
}

}  // namespace

void AddTeleopServeCommands(CLI::App* group, const Provenance* provenance) {
  auto sa = std::make_shared<ServeArgs>();
  sa->o.run.common.duration = 10.0;
  CLI::App* s = group->add_subcommand(
      "serve", "The twin as a real-time slave over UDP: a master (dVRK socket streamer, rtwin JSON) drives the "
               "palpation scene or the training box at 1 kHz; report.json, trial.csv, trial.png");
  AddRunOptions(s, &sa->o.run, &sa->controller, &sa->sample);
  s->add_option("--duration", sa->o.run.common.duration,
                "Session length from the first master packet, s, in [1, 1200], or 0: until Ctrl-C or SIGTERM (at most 1200)")
      ->capture_default_str();
  s->add_option("--scene", sa->scene,
                "palpation (the probe over the gel, one arm) or box (the training box, --arms with their tools)")
      ->capture_default_str();
  s->add_option("--arms", sa->arms, "The training box's served arms: left, right or left,right")->capture_default_str();
  s->add_option("--listen", sa->o.listen,
                "UDP HOST:PORT to listen on (port 0: any free one). Beyond 127.0.0.1 only when asked: the protocol "
                "has no authentication")
      ->capture_default_str();
  s->add_option("--reply", sa->o.reply, "UDP HOST:PORT for the replies (default: the master's own address)");
  s->add_option("--hold-timeout", sa->hold_timeout_ms,
                "Hold the slave after this long without a master packet, ms, in [2, 1000]")
      ->capture_default_str();
  s->add_option("--resume-packets", sa->o.resume_packets,
                "Packets of a fresh stream before a hold ends, in [1, 1000]")
      ->capture_default_str();
  s->add_option("--wait", sa->o.wait_s, "Wait this long for the first master packet, s, in [0, 3600]")
      ->capture_default_str();
  s->add_option("--master-rotation", sa->rotation,
                "R_WM: the master frame in the slave's world, unit quaternion w,x,y,z (norm in [1 - 1e-6, 1 + 1e-6]; "
                "default identity)")
      ->delimiter(',')
      ->expected(4);
  s->add_option("--max-packet-bytes", sa->o.limits.max_bytes, "Larger packets are dropped, bytes, in [64, 65000]")
      ->capture_default_str();
  s->add_option("--realtime-priority", sa->o.realtime_priority,
                "SCHED_FIFO priority of the loop, in [1, 99] (needs CAP_SYS_NICE); 0: the normal scheduler")
      ->capture_default_str();
  s->add_option("--python", sa->python, "Python with matplotlib for the plot (default: the project's .venv)");
  s->add_flag("--no-plots", sa->no_plots, "Do not draw trial.png");
  s->add_flag("--progress", sa->progress, "Print the link's figures every second also when stderr is not a terminal");
  s->add_option("--out", sa->out, "Output folder")->required();
  s->callback([sa, provenance] { RunServeCommand(*sa, provenance); });

  auto ma = std::make_shared<MasterArgs>();
  ma->o.run.common.duration = 10.0;
  CLI::App* m = group->add_subcommand(
      "master", "The reference master: the palpation study's simulated operator and Phantom over UDP against "
                "`teleop serve` (or a recorded master trajectory)");
  AddRunOptions(m, &ma->o.run, &ma->controller, &ma->sample);
  m->add_option("--duration", ma->o.run.common.duration, "Session length, s, in [1, 1200]")->capture_default_str();
  m->add_option("--server", ma->o.server, "UDP HOST:PORT of `teleop serve`")->capture_default_str();
  m->add_option("--rate", ma->o.rate_hz, "Packets per second, in [10, 10000]")->capture_default_str();
  m->add_option("--arm", ma->o.arm, "The slave arm its messages name (left, right; the training box)");
  m->add_option("--replay", ma->o.replay_csv,
                "trial.csv of `teleop run` or `teleop serve`: replay its master trajectory instead of the operator");
  m->add_option("--stop-sending-at", ma->o.stop_sending_at,
                "Stop sending at this time, s, at most 1200 (a silent master: the slave's hold); negative: never")
      ->capture_default_str();
  m->add_option("--answer-wait", ma->answer_wait_ms,
                "Wait up to this long after each packet for its answer before the device steps, ms, in [0, "
                "0.9 / rate] (0: step at once with the newest reply)")
      ->capture_default_str();
  m->add_option("--realtime-priority", ma->o.realtime_priority,
                "SCHED_FIFO priority of the loop, in [1, 99] (needs CAP_SYS_NICE); 0: the normal scheduler")
      ->capture_default_str();
  m->add_option("--out", ma->out, "Output folder for master.json (optional)");
  m->callback([ma, provenance] { RunMasterCommand(*ma, provenance); });
}

}  // namespace rtw::cli
