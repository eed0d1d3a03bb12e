// rtwin.teleop_serve and rtwin.teleop_master: `rtwin teleop serve` and
// `rtwin teleop master` (docs/teleop_serve.md) through the same library calls
// (experiments/teleop_serve.h): the same checks, messages, reports and, with
// out=, the same files (without the plot). The loops run with the GIL
// released; SIGINT or SIGTERM ends them cleanly (their results are returned).
#include <cstdint>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>

#include <nanobind/stl/string.h>

#include "python/src/bindings.h"
#include "rtwin/experiments/palpation_run.h"
#include "rtwin/experiments/teleop_serve.h"
#include "rtwin/src/base/output.h"
#include "rtwin/src/base/stop_signal.h"

namespace rtw::python {
namespace {

using namespace nb::literals;

experiments::TeleopRunOptions RunOptions(const std::string& controller, const nb::handle& sample, std::uint64_t seed,
                                         double k_hop, double target_force, double weber, double scale,
                                         double duration, const nb::handle& gains) {
  experiments::TeleopRunOptions o;
  o.common.seed = seed;
  o.common.k_hop = k_hop;
  o.common.target_force = target_force;
  o.common.weber = weber;
  o.common.scale = scale;
  o.common.duration = duration;
  o.controller = experiments::ParseControllerOption(controller, "controller");
  o.sample_depth_mm = experiments::ParseSampleDepth(nb::cast<std::string>(nb::str(sample)), "sample");
  o.gains = PathArgument(gains, "gains");
  o.mjcf_dir = MjcfDir();
  return o;
}

}  // namespace

void BindTeleopServe(nb::module_& m) {
  const experiments::PalpationCommonOptions kd;
  const experiments::ServeOptions ks;
  m.def(
      "teleop_serve",
      [](const std::string& controller, const nb::handle& sample, std::uint64_t seed, double k_hop,
         double target_force, double weber, double scale, double duration, const nb::handle& gains,
         const std::string& scene, const nb::handle& arms, const std::string& listen, const std::string& reply,
         double hold_timeout_ms, int resume_packets, double wait_s, int realtime_priority, const nb::handle& out,
         const Provenance* provenance) {
        experiments::ServeOptions o;
        o.run = RunOptions(controller, sample, seed, k_hop, target_force, weber, scale, duration, gains);
        o.scene = experiments::ParseServeScene(scene, "scene");
        if (nb::isinstance<nb::str>(arms)) {
          o.arms = experiments::SplitWordList(nb::cast<std::string>(arms));
        } else {
          o.arms.clear();
          for (nb::handle a : arms) o.arms.push_back(nb::cast<std::string>(a));
        }
        o.listen = listen;
        o.reply = reply;
        o.hold_timeout_s = hold_timeout_ms * 1e-3;
        o.resume_packets = resume_packets;
        o.wait_s = wait_s;
        o.realtime_priority = realtime_priority;
        const std::string dir = PathArgument(out, "out");
        nlohmann::json report;
        {
          nb::gil_scoped_release release;
          if (!std::isfinite(hold_timeout_ms)) throw OptionError("hold_timeout_ms", "must be a finite number");
          experiments::ServeSession session = experiments::PrepareServe(o);
          std::unique_ptr<OutputFolder> folder;
          if (!dir.empty()) folder = std::make_unique<OutputFolder>(dir, "teleop serve", provenance);
          experiments::ServeResult r;
          {
            StopOnSignals signals;
            r = experiments::RunServe(session, signals.flag());
          }
          if (r.ended_by == "no_master") {
            throw std::runtime_error("teleop serve: no master packet on UDP " + session.listen.ToString() +
                                     " within wait_s");
          }
          report = experiments::ServeReport(session, r);
          if (folder) {
            experiments::WriteServeTrials(session, r, [&](const std::string& name) { return folder->File(name); });
            WriteReportJson(folder->File("report.json"), report);
            folder->Commit();
          }
        }
        return nb::cast<nb::dict>(JsonToPython(report));
      },
      nb::arg("controller"), nb::arg("sample") = 10, nb::arg("seed") = 1, nb::arg("k_hop") = kd.k_hop,
      nb::arg("target_force") = kd.target_force, nb::arg("weber") = kd.weber, nb::arg("scale") = 1.0,
      nb::arg("duration") = 10.0, nb::arg("gains") = nb::none(), nb::arg("scene") = "palpation",
      nb::arg("arms") = "left,right", nb::arg("listen") = ks.listen, nb::arg("reply") = "", nb::arg("hold_timeout_ms") = 1e3 * ks.hold_timeout_s,
      nb::arg("resume_packets") = ks.resume_packets, nb::arg("wait_s") = ks.wait_s,
      nb::arg("realtime_priority") = 0, nb::arg("out") = nb::none(), nb::kw_only(), nb::arg("provenance").none() = nb::none(),
      "The twin as a real-time slave over UDP, as `rtwin teleop serve`: listens on `listen` "
      "(HOST:PORT), waits up to wait_s (s) for a master, then runs `scene` ('palpation': the probe over the gel; "
      "'box': the training box with `arms`, 'left', 'right' or both) with "
      "`controller` for `duration` s (from the first packet, [1, 1200]) paced to the wall clock at "
      "1 kHz, replying with the force to display. A master silent for hold_timeout_ms ([2, 1000] ms) "
      "holds the slave until resume_packets of a fresh stream. Returns the report dict (the CLI's "
      "report.json); with out= writes trial.csv and report.json as one set. SIGINT/SIGTERM end the "
      "session (the report is still returned). ValueError names a bad argument.");

  m.def(
      "teleop_master",
      [](const std::string& controller, const nb::handle& sample, std::uint64_t seed, double k_hop,
         double target_force, double weber, double scale, double duration, const nb::handle& gains,
         const std::string& server, const std::string& arm, double rate_hz, const nb::handle& replay,
         double stop_sending_at, double answer_wait_ms, int realtime_priority, const nb::handle& out,
         const Provenance* provenance) {
        experiments::ReferenceMasterOptions o;
        o.run = RunOptions(controller, sample, seed, k_hop, target_force, weber, scale, duration, gains);
        o.server = server;
        o.arm = arm;
        o.rate_hz = rate_hz;
        o.replay_csv = PathArgument(replay, "replay");
        o.stop_sending_at = stop_sending_at;
        o.answer_wait_s = answer_wait_ms * 1e-3;
        o.realtime_priority = realtime_priority;
        const std::string dir = PathArgument(out, "out");
        nlohmann::json report;
        {
          nb::gil_scoped_release release;
          if (rate_hz >= 10.0 && rate_hz <= 10000.0 &&
              !(answer_wait_ms >= 0.0 && answer_wait_ms <= 900.0 / rate_hz)) {
            throw OptionError("answer_wait_ms", "must be in [0, 0.9 / rate_hz] ms (got " +
                                                    std::to_string(answer_wait_ms) + ")");
          }
          std::unique_ptr<OutputFolder> folder;
          if (!dir.empty()) folder = std::make_unique<OutputFolder>(dir, "teleop master", provenance);
          experiments::ReferenceMasterResult r;
          {
            StopOnSignals signals;
            r = experiments::RunReferenceMaster(o, signals.flag());
          }
          report = experiments::ReferenceMasterJson(o, r);
          if (folder) {
            WriteReportJson(folder->File("master.json"), report);
            folder->Commit();
          }
        }
        return nb::cast<nb::dict>(JsonToPython(report));
      },
      nb::arg("controller"), nb::arg("sample") = 10, nb::arg("seed") = 1, nb::arg("k_hop") = kd.k_hop,
      nb::arg("target_force") = kd.target_force, nb::arg("weber") = kd.weber, nb::arg("scale") = 1.0,
      nb::arg("duration") = 10.0, nb::arg("gains") = nb::none(), nb::arg("server") = ks.listen,
      nb::arg("arm") = "", nb::arg("rate_hz") = 1000.0, nb::arg("replay") = nb::none(), nb::arg("stop_sending_at") = -1.0,
      nb::arg("answer_wait_ms") = 0.5, nb::arg("realtime_priority") = 0, nb::arg("out") = nb::none(),
      nb::kw_only(), nb::arg("provenance").none() = nb::none(),
      "The reference master, as `rtwin teleop master`: the palpation study's simulated operator and "
      "Phantom (seed: the operator's; controller: the device, a probe for 'probe') send rtwin "
      "messages (naming `arm`, 'left' or 'right', when not empty: the training box) "
      "to `server` at rate_hz ([10, 10000]) for `duration` s and display the replies' "
      "force; replay= a trial.csv replays its master trajectory instead. stop_sending_at (s) makes "
      "the master fall silent (negative: never); answer_wait_ms ([0, 0.9 / rate_hz] in ms): how long after each packet it waits for that packet's answer before the device steps (0: at once, with the newest reply). Returns master.json's dict (packets, replies, round "
      "trip in ms from the echoed send time).");
}

}  // namespace rtw::python
