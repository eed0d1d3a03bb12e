// `rtwin replay` as one library call (docs/replay.md), for the CLI
// (cli/replay_commands.cc) and the Python package (rtwin.replay) alike: the
// settings checked, the trials of this shard read and replayed through the
// IK, optionally driven through the twin (`--sim`), and report.json built.
// Nothing is written; WriteReplayOutputs (replay/report.h) puts the folder in
// place.
#ifndef RTW_REPLAY_RUN_H_
#define RTW_REPLAY_RUN_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtwin/replay/dynamic_replay.h"
#include "rtwin/replay/report.h"
#include "rtwin/replay/setup.h"
#include "rtwin/src/geometry.h"
#include "rtwin/twin/model.h"

namespace rtw::replay {

// A bad value throws rtw::OptionError naming its field (the CLI shows it as
// its flag, `--sim-scene`; Python as the keyword, `sim_scene`).
struct ReplayRunOptions {
  std::vector<std::string> trials;           // trial files (a d-lfd pair is one trial)
  std::optional<SlaveGeometry> geometry;     // nullopt: the reference geometry
  std::optional<PlacementChoice> placement;  // nullopt: DefaultPlacementFor(format, trials)
  ReplaySettings settings;
  Shard shard;  // replay only this block of the trials
  // Also drive the twin with each joint trajectory through its 1 kHz servo
  // (replay/dynamic_replay.h) in `sim_scene` (required then; its ports must
  // be the placement's).
  bool sim = false;
  std::string sim_scene;
};

// What the front ends see while it runs; every member may be empty.
struct ReplayCallbacks {
  // Before the kinematic replay, with the number of samples it replays;
  // returns the counter the workers add replayed samples to (nullptr: none).
  std::function<std::atomic<std::int64_t>*(std::int64_t samples)> replay_started;
  // After the kinematic replay, before any simulation.
  std::function<void()> replay_finished;
  // After each trial's simulation (sim), in trial order.
  std::function<void(const TrialResult& trial, const SimResult& sim)> trial_simulated;
};

struct ReplayRunResult {
  std::vector<TrialResult> trials;  // this shard's trials, replayed
  std::vector<SimResult> sims;      // sim: one per simulated trial, in order, up to a fault
  nlohmann::json report;            // report.json (docs/replay.md)
  int trials_total = 0;             // distinct trials over all shards
  int first_trial = 0;              // index of trials[0] among them
  // A simulation stopped on a MuJoCo warning or a bad state: the later
  // trials are not simulated and the report says so ("complete": false,
  // "fault" with "trial").
  std::optional<twin::Fault> fault;
  std::string fault_trial;
};

// Checks the options (rtw::OptionError), reads every trial of the shard
// (InputError) before anything runs, replays them with settings.jobs threads
// and, with `sim`, simulates them one after the other. The same result for
// any number of threads.
ReplayRunResult RunReplay(const ReplayRunOptions& options, const ReplayCallbacks& callbacks = {});

}  // namespace rtw::replay

#endif  // RTW_REPLAY_RUN_H_
