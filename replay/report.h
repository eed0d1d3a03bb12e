// Outputs of `rtwin replay` and `rtwin replay-merge` (schema in
// docs/replay.md): report.json with per-trial and aggregated statistics,
// joints_<arm>.csv, and the thesis Table 3.2-style terminal summary.
//
// Aggregates are always rebuilt from the per-trial objects of report.json,
// so a merged set of shards gives exactly the numbers of one big run.
#ifndef RTW_REPLAY_REPORT_H_
#define RTW_REPLAY_REPORT_H_

#include <array>
#include <optional>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtwin/replay/placement.h"
#include "rtwin/replay/replay.h"
#include "rtwin/replay/trial.h"
#include "rtwin/src/base/provenance.h"

namespace rtw::replay {

inline constexpr const char* kReportSchema = "rtwin.replay.report/1";

struct TrialArmResult {
  ResolvedArm placement;  // placement.active: the arm was replayed
  ArmReplay replay;
};

struct TrialResult {
  std::string name, path, format;
  ReaderNotes notes;
  std::array<TrialArmResult, 2> arms;  // indexed by Arm
};

// Which part of a batch this run is (shard I/N, I in 0..N-1).
struct Shard {
  int index = 0;
  int count = 1;
  bool valid() const { return count >= 1 && index >= 0 && index < count; }
  // Splits `total` items into `count` contiguous blocks; this shard's
  // [begin, end).
  std::pair<int, int> Slice(int total) const;
};

// Parses a front end's "I/N" (0 <= I < N); throws std::invalid_argument
// "<option> '<text>': expected ..." (`option`: the CLI's flag, Python's keyword).
Shard ParseShard(const std::string& text, const char* option);

// Settings recorded in the report (they must agree between merged shards).
struct ReportSettings {
  SlaveGeometry geometry;
  std::optional<LimitSet> limits;  // nullopt: the geometry's own
  ReplayOptions options;
  std::string placement_source;
  Shard shard;
  int trials_total = 0;  // over all shards
};

nlohmann::json TrialToJson(const TrialResult& trial);

// The whole report: settings, aggregated arms, the per-trial objects.
nlohmann::json BuildReport(const ReportSettings& settings,
                           const std::vector<nlohmann::json>& trials);

// Rebuilds the aggregated "arms" of a report from its "trials" (used by
// BuildReport and the merge). Throws std::invalid_argument on bad objects.
nlohmann::json AggregateArms(const std::vector<nlohmann::json>& trials,
                             const std::string& source);

// One row per trial and replayed arm, in trial order (report.json
// "per_trial", the `--per-trial` table): samples, reachability, limit hits,
// the smallest yaw (the margin to the wrist singularity), joint ranges, the
// ranges apart from the winding and the winding; SI units, named in each
// row's "units". Built from the per-trial objects (BuildReport and the merge
// alike); throws std::invalid_argument on bad objects.
nlohmann::json PerTrialRows(const std::vector<nlohmann::json>& trials, const std::string& source);

// The per-trial table of a report (from its "per_trial"; deg, mm, samples).
std::string PerTrialTable(const nlohmann::json& report);

// joints_<arm>.csv text for some trials: header
// t,status,l1,l2,l3,t1,t2,t3,t4,t5,t6,m4,m5,m6; each trial's rows follow a
// "# trial: NAME" comment.
void WriteJointsCsv(const std::vector<TrialResult>& trials, Arm arm, std::ostream& out);

// One row of joints_<arm>.csv; joints are NaN where the IK had no solution.
struct ReplayJointsSample {
  std::string trial;  // the NAME of the "# trial: NAME" line above the row ("" if none)
  double t = 0;
  std::string status;
  SlaveJoints<double> q;
};

// Reads a joints_<arm>.csv written by WriteJointsCsv (time increases within
// each trial). Throws InputError.
std::vector<ReplayJointsSample> ReadReplayJoints(const std::string& path);

// The Table 3.2-style summary of a report (deg and mm), with the rows m6*
// and t6* of the ranges needed apart from the winding and the turns shed.
std::string SummaryTable(const nlohmann::json& report);

// Merges shard directories (each with report.json and joints_*.csv) into
// `out_dir`. Checks that the shards belong to one batch: same settings, the
// same shard count, every index exactly once. Throws InputError naming the
// file and field for a bad report (out-of-range shard fields, wrong types),
// std::invalid_argument for shards that do not fit together.
// Called with the output set's temporary folder just before it is swapped in
// (the plots are drawn there, so that a plot never stands beside another
// run's report and an interrupted run leaves nothing).
using BeforeCommit = std::function<void(const std::string& temporary_folder)>;

// `before_commit` may be empty. `provenance` (src/base/provenance.h; nullptr:
// none) goes into the merged report.json, as WriteReplayOutputs' does.
nlohmann::json MergeShards(const std::vector<std::string>& dirs, const std::string& out_dir,
                           const BeforeCommit& before_commit, const Provenance* provenance);

// Writes report.json and the joints files of a finished run as one output
// set (src/base/output.h OutputFolder): written into `<out_dir>.tmp-<pid>`, then
// swapped into place in one rename; the previous set in out_dir goes.
// report.json gets `provenance` (nullptr: none) as its first key.
void WriteReplayOutputs(const nlohmann::json& report, const std::vector<TrialResult>& trials,
                        const std::string& out_dir, const BeforeCommit& before_commit,
                        const Provenance* provenance);

}  // namespace rtw::replay

#endif  // RTW_REPLAY_REPORT_H_
