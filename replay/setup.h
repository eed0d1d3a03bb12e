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

#include "rtwin/replay/placement.h"
#include "rtwin/replay/replay.h"
#include "rtwin/replay/report.h"
#include "rtwin/replay/trial.h"
#include "rtwin/src/geometry.h"

namespace rtw::replay {

// The shared settings, typed, in the units of the CLI's options (the field
// names are the options': a bad value throws rtw::OptionError naming the
// field, which the CLI shows as its flag and Python as its keyword).
struct ReplaySettings {
  TrialFormat format = TrialFormat::kAuto;
  std::optional<LimitSet> limits;  // nullopt: the placement's, else the geometry's
  double rate = 0;              // Hz of formats without time stamps; 0: the format's
  int jobs = 0;                 // threads; 0: all cores
  bool exact_legs = false;
  double singular_deg = 10.0;   // deg
  double idle_speed = 0;        // m/s; 0 keeps every sample
  double idle_angular = 0.2;    // rad/s
  double idle_min_time = 1.0;   // s
};

// The limit set a front end's word names: "" (nullopt), "as_built" or
// "next_generation"; else std::invalid_argument "<option> '<word>': expected
// ..." (`option` names what the user typed: the CLI's flag, Python's keyword).
std::optional<LimitSet> ParseLimitSetWord(const std::string& word, const char* option);

// The placement used when the user gives none, with its name for
// report.json: JigsawsPlacement() when every trial is JIGSAWS (`format`
// kJigsaws, or kAuto and DetectTrialFormat says JIGSAWS for every path),
// else DefaultPlacement() as "(default)".
struct PlacementChoice {
  Placement placement;
  std::string source;
};
PlacementChoice DefaultPlacementFor(TrialFormat format,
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
// rtw::OptionError naming the field of `settings` for a value out of range.
ReplaySetup MakeReplaySetup(std::optional<SlaveGeometry> geometry, Placement placement,
                            std::string placement_source, const ReplaySettings& settings);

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
