// The settings `rtwin replay` and `rtwin ports` share (and the Python
// package's rtwin.replay and rtwin.search_ports), turned into what the replay
// needs: one place for the rules, used by the CLI and the bindings.
#ifndef RTW_REPLAY_SETUP_H_
#define RTW_REPLAY_SETUP_H_

#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "replay/placement.h"
#include "replay/replay.h"
#include "replay/report.h"
#include "replay/trial.h"
#include "src/geometry.h"

namespace rtw::replay {

// How a message names a setting: the CLI's option (`--singular-deg`) or the
// Python keyword (`singular_deg`).
enum class SettingNames { kCli, kPython };

// The user's words for the shared settings (units as the CLI's options).
struct ReplaySettings {
  std::string format = "auto";  // auto, rtwin, jigsaws, dlfd
  std::string limits;           // "", as_built, next_generation
  double rate = 0;              // Hz of formats without time stamps; 0: the format's
  int jobs = 0;                 // threads; 0: all cores
  bool exact_legs = false;
  double singular_deg = 10.0;   // deg
  double idle_speed = 0;        // m/s; 0 keeps every sample
  double idle_angular = 0.2;    // rad/s
  double idle_min_time = 1.0;   // s
};

// The placement used when the user gives none, with its name for
// report.json: JigsawsPlacement() when every trial is JIGSAWS (`format`
// "jigsaws", or "auto" and DetectTrialFormat says JIGSAWS for every path),
// else DefaultPlacement() as "(default)". Throws std::invalid_argument for an
// unknown format word.
struct PlacementChoice {
  Placement placement;
  std::string source;
};
PlacementChoice DefaultPlacementFor(const std::string& format,
                                    const std::vector<std::string>& trial_paths);

struct ReplaySetup {
  SlaveGeometry geometry;       // with the limit set applied
  Placement placement;
  std::string placement_source = "(default)";
  ReplayOptions options;
  TrialFormat format = TrialFormat::kAuto;
  double rate = 0;
  int jobs = 1;                 // resolved (>= 1)
};

// The rules of `rtwin replay`: `geometry` nullopt is the reference geometry,
// whose limits are then the as-built set unless the placement or `limits`
// names one; an explicit `limits` overrides the placement's. Throws
// std::invalid_argument naming the setting (in `names` style) for a value out
// of range or an unknown word.
ReplaySetup MakeReplaySetup(std::optional<SlaveGeometry> geometry, Placement placement,
                            std::string placement_source, const ReplaySettings& settings,
                            SettingNames names);

// Replays every active arm of every trial with `setup.jobs` threads, across
// trials and arms (or inside a trial when there are fewer tasks than
// threads); `progress` (optional) counts replayed samples. The same results
// for any number of threads.
std::vector<TrialResult> ReplayTrials(const ReplaySetup& setup, const std::vector<Trial>& trials,
                                      std::atomic<std::int64_t>* progress = nullptr);

// Samples ReplayTrials will replay (the total of its progress counter).
std::int64_t ReplaySampleCount(const ReplaySetup& setup, const std::vector<Trial>& trials);

// The report settings of a replay of shard `shard` of `trials_total` trials.
ReportSettings MakeReportSettings(const ReplaySetup& setup, const Shard& shard, int trials_total);

}  // namespace rtw::replay

#endif  // RTW_REPLAY_SETUP_H_
