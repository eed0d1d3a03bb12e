// Joint statistics of a replay (thesis Table 3.2 and Figs. 3.4/3.5): min,
// max, range and a histogram per joint, the reachable fraction, limit
// margins, and time segments. Everything merges exactly, so per-trial and
// per-shard results aggregate into the same numbers as one big run.
#ifndef RTW_REPLAY_STATISTICS_H_
#define RTW_REPLAY_STATISTICS_H_

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtwin/src/geometry.h"

namespace rtw::replay {

// The joints replay reports, in report order.
enum class Joint { kL1 = 0, kL2, kL3, kT6, kM5, kM6, kM4 };
inline constexpr int kJointCount = 7;
const char* JointName(int joint);  // "l1", "l2", "l3", "t6", "m5", "m6", "m4"
bool IsLengthJoint(int joint);     // l1..l3, m4 (m); the others are angles (rad)
// Index of a joint name, or -1.
int JointFromName(const std::string& name);

// Histogram bin widths: 1 mm for lengths, 5 deg for angles. Bins sit on a
// fixed grid (bin k covers [k w, (k + 1) w)), so histograms of different
// trials add bin by bin.
double HistogramBinWidth(int joint);

struct JointStats {
  std::int64_t count = 0;
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();
  // Smallest signed distance to the joint's limits (joint units; negative:
  // beyond a limit). +inf when the joint has no limit or no sample.
  double min_margin = std::numeric_limits<double>::infinity();
  double bin_width = 0;
  std::int64_t first_bin = 0;
  std::vector<std::int64_t> counts;

  // Inline: replay adds every joint of every sample. The common case, a bin
  // that exists, is the fast path; AddSlow grows the histogram.
  void Add(double x) {
    const double f = x / bin_width;
    if (count > 0 && std::abs(f) < 1e15) {
      double bin = static_cast<double>(static_cast<std::int64_t>(f));
      if (bin > f) bin -= 1.0;  // floor
      const double k = bin - static_cast<double>(first_bin);
      if (k >= 0 && k < static_cast<double>(counts.size())) {
        ++count;
        if (x < min) min = x;
        if (x > max) max = x;
        ++counts[static_cast<std::size_t>(k)];
        return;
      }
    }
    AddSlow(x);
  }
  void AddSlow(double x);
  // Add(x[0]), ..., Add(x[n - 1]) in that order, the same result bit for
  // bit, with the histogram's fields held in registers between growths.
  void AddMany(const double* x, std::size_t n);
  void Merge(const JointStats& other);
  double range() const { return count > 0 ? max - min : 0.0; }
};

// A stretch of consecutive samples where something holds.
struct Segment {
  std::string trial;   // set in aggregates
  // "l1".."m6"; "m5" for singular segments; "ik" for unreachable ones,
  // "idle" for idle ones.
  std::string joint;
  std::string status;  // unreachable: the IK status word; idle: "idle"
  double t_start = 0;  // s, first sample
  double t_end = 0;    // s, last sample
  // Signed distance to the boundary at the worst sample, in joint units
  // (rad, m; rad/s for discontinuities): negative means beyond it.
  double margin = 0;
  double worst = 0;    // the joint value (speed) at the worst sample
  std::int64_t samples = 0;
};

// Min and max of one value (mergeable).
struct Extent {
  std::int64_t count = 0;
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();
  void Add(double x) {
    ++count;
    if (x < min) min = x;
    if (x > max) max = x;
  }
  void Merge(const Extent& o) {
    count += o.count;
    min = std::min(min, o.min);
    max = std::max(max, o.max);
  }
  double range() const { return count > 0 ? max - min : 0.0; }
};

// Winding at the wrist singularity (docs/replay.md, "Winding"): near yaw 0
// the roll m6 and the gross rotation t6 turn about one axis, and a motion
// that circles the tool axis there winds both together by whole turns that
// the grasper's orientation does not need (it depends on t6 - m6 alone). The
// robot sheds such a turn by straightening the wrist for a moment, so the
// ranges the motion needs are those of t6 - 2 pi K and m6 - 2 pi K, K the
// whole turns of their common motion (t6 + m6) / 2 accumulated while near the
// singularity (changed by one only when the accumulation runs a whole turn
// past the last change: a turn of hysteresis).
struct Winding {
  std::int64_t turns = 0;      // sum of |changes of K|: whole turns shed
  std::int64_t net_turns = 0;  // K at the end of the trial (summed over trials)
  double rotation = 0;         // rad, sum of |change of (t6 + m6) / 2| near the singularity
  void Merge(const Winding& o) {
    turns += o.turns;
    net_turns += o.net_turns;
    rotation += o.rotation;
  }
};

struct ArmStats {
  std::int64_t recorded = 0;       // samples in the stream
  std::int64_t idle = 0;           // removed as idle
  std::int64_t samples = 0;        // analysed (recorded - idle)
  std::int64_t solved = 0;         // IK has a solution (limits ignored)
  std::int64_t within_limits = 0;  // solved and every joint within its limits
  std::int64_t singular = 0;       // solved with yaw below the threshold
  // Smallest margin over samples and joints, each divided by the joint's
  // limit width (the port search maximises it). +inf without samples.
  double min_normalized_margin = std::numeric_limits<double>::infinity();
  std::array<JointStats, kJointCount> joints;
  // The ranges of t6 and m6 the motion needs apart from the winding.
  Extent needed_t6, needed_m6;
  Winding winding;

  ArmStats();
  void Merge(const ArmStats& other);
  double reachable_fraction() const {
    return samples > 0 ? static_cast<double>(within_limits) / samples : 0.0;
  }
  double solved_fraction() const {
    return samples > 0 ? static_cast<double>(solved) / samples : 0.0;
  }
};

// Limits of each joint ([lo, hi]; legs: stroke; m4: none, {+-inf}).
std::array<Range, kJointCount> JointLimits(const SlaveGeometry& geometry);

// JSON forms (docs/replay.md). FromJson throws std::invalid_argument naming
// `source` on a malformed object.
nlohmann::json ToJson(const Segment& s, bool with_trial);
Segment SegmentFromJson(const nlohmann::json& j, const std::string& source);
nlohmann::json ToJson(const ArmStats& s);
ArmStats ArmStatsFromJson(const nlohmann::json& j, const std::string& source);

}  // namespace rtw::replay

#endif  // RTW_REPLAY_STATISTICS_H_
