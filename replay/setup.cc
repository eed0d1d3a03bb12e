#include "rtwin/replay/setup.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/parallel.h"
#include "rtwin/src/se3.h"

namespace rtw::replay {
namespace {

void CheckRange(double x, double lo, double hi, const char* field) {
  if (!(x >= lo && x <= hi))
    throw OptionError(field, fmt::format("must be in [{}, {}] (got {})", lo, hi, x));
}

}  // namespace

std::optional<LimitSet> ParseLimitSetWord(const std::string& word, const char* option) {
  if (word.empty()) return std::nullopt;
  if (word == "as_built") return LimitSet::kAsBuilt;
  if (word == "next_generation") return LimitSet::kNextGeneration;
  throw std::invalid_argument(
      fmt::format("{} '{}': expected as_built or next_generation", option, word));
}

PlacementChoice DefaultPlacementFor(TrialFormat f, const std::vector<std::string>& trial_paths) {
  const bool jigsaws =
      f == TrialFormat::kJigsaws ||
      (f == TrialFormat::kAuto && !trial_paths.empty() &&
       std::all_of(trial_paths.begin(), trial_paths.end(), [](const std::string& path) {
         return DetectTrialFormat(path) == TrialFormat::kJigsaws;
       }));
  if (jigsaws) return {JigsawsPlacement(), kJigsawsPlacementSource};
  return {DefaultPlacement(), "(default)"};
}

ReplaySetup MakeReplaySetup(std::optional<SlaveGeometry> geometry, Placement placement,
                            std::string placement_source, const ReplaySettings& a) {
  CheckRange(a.singular_deg, 0.0, 90.0, "singular_deg");
  CheckRange(a.idle_speed, 0.0, 10.0, "idle_speed");
  CheckRange(a.idle_angular, 0.0, 100.0, "idle_angular");
  CheckRange(a.idle_min_time, 0.0, 1e6, "idle_min_time");
  // 0 is the format's own rate.
  if (!(a.rate >= 0))
    throw OptionError("rate", fmt::format("must be >= 0 Hz, 0: the format's (got {})", a.rate));
  if (a.jobs < 0 || a.jobs > 1024) {
    throw OptionError("jobs", fmt::format("must be in [0, 1024] (0: all cores; got {})", a.jobs));
  }
  ReplaySetup s;
  const bool reference = !geometry.has_value();
  s.geometry = reference ? ReferenceGeometry() : *std::move(geometry);
  s.placement = std::move(placement);
  s.placement_source = std::move(placement_source);
  if (a.limits) s.placement.limits = a.limits;
  // Without a geometry the reference geometry's limits are the as-built set.
  if (!s.placement.limits && reference) s.placement.limits = LimitSet::kAsBuilt;
  if (s.placement.limits) ApplyLimitSet(*s.placement.limits, &s.geometry);
  s.format = a.format;
  s.rate = a.rate;
  s.options.legs = a.exact_legs ? LegModel::kExact : LegModel::kApproximate;
  s.options.singular_threshold = a.singular_deg * kDeg;
  s.options.idle.speed = a.idle_speed;
  s.options.idle.angular = a.idle_angular;
  s.options.idle.min_time = a.idle_min_time;
  s.jobs = a.jobs > 0 ? a.jobs : HardwareJobs();
  return s;
}

namespace {

struct Task {
  std::size_t trial;
  int arm;
};

// The results with names and resolved placements filled, and the arms to replay.
std::vector<TrialResult> Prepare(const ReplaySetup& s, const std::vector<Trial>& trials,
                                 std::vector<Task>* tasks, std::int64_t* samples) {
  std::vector<TrialResult> results(trials.size());
  *samples = 0;
  for (std::size_t k = 0; k < trials.size(); ++k) {
    TrialResult& r = results[k];
    r.name = trials[k].name;
    r.path = trials[k].path;
    r.format = trials[k].format;
    r.notes = trials[k].notes;
    const std::array<ResolvedArm, 2> resolved = ResolvePlacement(s.placement, trials[k], s.geometry);
    for (int a = 0; a < 2; ++a) {
      r.arms[a].placement = resolved[a];
      if (!resolved[a].active) continue;
      tasks->push_back({k, a});
      *samples += static_cast<std::int64_t>(trials[k].Find(resolved[a].stream)->t.size());
    }
  }
  return results;
}

}  // namespace

std::int64_t ReplaySampleCount(const ReplaySetup& setup, const std::vector<Trial>& trials) {
  std::vector<Task> tasks;
  std::int64_t samples = 0;
  Prepare(setup, trials, &tasks, &samples);
  return samples;
}

std::vector<TrialResult> ReplayTrials(const ReplaySetup& s, const std::vector<Trial>& trials,
                                      std::atomic<std::int64_t>* progress) {
  std::vector<Task> tasks;
  std::int64_t samples = 0;
  std::vector<TrialResult> results = Prepare(s, trials, &tasks, &samples);
  const bool across = static_cast<int>(tasks.size()) >= s.jobs;
  ParallelFor(static_cast<std::int64_t>(tasks.size()), across ? s.jobs : 1, 1,
              [&](std::int64_t begin, std::int64_t end) {
                for (std::int64_t i = begin; i < end; ++i) {
                  const Task& t = tasks[i];
                  TrialArmResult& r = results[t.trial].arms[t.arm];
                  const Stream& stream = *trials[t.trial].Find(r.placement.stream);
                  r.replay = ReplayStream(s.geometry, r.placement, stream, s.options,
                                          across ? 1 : s.jobs, progress);
                }
              });
  return results;
}

ReportSettings MakeReportSettings(const ReplaySetup& setup, const Shard& shard,
                                  int trials_total) {
  ReportSettings r;
  r.geometry = setup.geometry;
  r.limits = setup.placement.limits;
  r.options = setup.options;
  r.placement_source = setup.placement_source;
  r.shard = shard;
  r.trials_total = trials_total;
  return r;
}

}  // namespace rtw::replay
