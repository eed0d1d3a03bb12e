#include "rtwin/replay/run.h"

#include <utility>

#include <fmt/format.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/twin/fault_report.h"

namespace rtw::replay {

ReplayRunResult RunReplay(const ReplayRunOptions& o, const ReplayCallbacks& callbacks) {
  if (!o.shard.valid()) {
    throw OptionError(
        "shard", fmt::format("{}/{}: expected I/N with 0 <= I < N", o.shard.index, o.shard.count));
  }
  if (o.sim && o.sim_scene.empty())
    throw OptionError("sim_scene", "give the scene of the simulation");
  PlacementChoice placement =
      o.placement ? *o.placement : DefaultPlacementFor(o.settings.format, o.trials);
  const ReplaySetup s = MakeReplaySetup(o.geometry, std::move(placement.placement),
                                        std::move(placement.source), o.settings);
  const std::vector<std::string> all = UniqueTrialPaths(o.trials, s.format);
  const auto [begin, end] = o.shard.Slice(static_cast<int>(all.size()));
  const std::vector<std::string> mine(all.begin() + begin, all.begin() + end);
  // All input is read and checked before anything runs.
  const std::vector<Trial> trials = ReadTrials(mine, s.format, s.rate);

  ReplayRunResult r;
  r.trials_total = static_cast<int>(all.size());
  r.first_trial = begin;
  std::atomic<std::int64_t>* progress =
      callbacks.replay_started ? callbacks.replay_started(ReplaySampleCount(s, trials)) : nullptr;
  r.trials = ReplayTrials(s, trials, progress);
  if (callbacks.replay_finished) callbacks.replay_finished();

  std::vector<nlohmann::json> trial_json;
  for (const TrialResult& t : r.trials) {
    trial_json.push_back(TrialToJson(t));
    // A fault in one trial's simulation stops the simulations: the kinematic
    // results and the simulations so far are the result, marked incomplete.
    if (!o.sim || r.fault) continue;
    r.sims.push_back(SimulateTrial(o.sim_scene, t));
    const SimResult& sim = r.sims.back();
    trial_json.back()["sim"] = SimToJson(sim);
    if (callbacks.trial_simulated) callbacks.trial_simulated(t, sim);
    if (sim.fault) {
      r.fault = sim.fault;
      r.fault_trial = t.name;
    }
  }
  r.report = BuildReport(MakeReportSettings(s, o.shard, r.trials_total), trial_json);
  if (o.sim) {
    twin::MarkCompletion(&r.report, r.fault);
    if (r.fault) r.report["fault"]["trial"] = r.fault_trial;
  }
  return r;
}

}  // namespace rtw::replay
