// Kinematic replay of tracked motion through the slave IK (thesis 3.4,
// docs/replay.md): IK at every sample, multi-turn unwrapping of roll th_m6
// and gross rotation th_t6, the continuous split at the yaw singularity, the
// turn of each multi-turn joint that best fits its limits, then limit checks,
// segments and statistics.
//
// The IK itself ignores the joint limits (as the thesis does: it finds the
// ranges a motion needs); limits are checked on the unwrapped trajectory.
#ifndef RTW_REPLAY_REPLAY_H_
#define RTW_REPLAY_REPLAY_H_

#include <atomic>
#include <cstdint>
#include <vector>

#include "rtwin/replay/placement.h"
#include "rtwin/replay/statistics.h"
#include "rtwin/replay/trial.h"
#include "rtwin/src/kinematics.h"

namespace rtw::replay {

// Idle removal: a sample is idle when the instrument's speed (linear and
// angular, central differences over `window`) stays below both thresholds
// for at least `min_time`. Off when speed <= 0.
struct IdleOptions {
  double speed = 0;         // m/s; <= 0: keep every sample
  double angular = 0.2;     // rad/s
  double min_time = 1.0;    // s
  double window = 0.2;      // s, differentiation window (tracker noise)
};

struct ReplayOptions {
  LegModel legs = LegModel::kApproximate;
  // Yaw below this counts as near the wrist singularity (rad).
  double singular_threshold = 10.0 * kPi / 180.0;
  // Joint speeds above these between consecutive samples are flagged as
  // discontinuities (rad/s): millirobot goals of thesis Table 2.1 (yaw
  // 360 deg/s, roll 540 deg/s; gross rotation assumed as fast as roll).
  double max_speed_t6 = 540.0 * kPi / 180.0;
  double max_speed_m5 = 360.0 * kPi / 180.0;
  double max_speed_m6 = 540.0 * kPi / 180.0;
  // Shift th_t6 and th_m6 by the whole turns that put the most samples
  // within their limits (the operator can start at any turn).
  bool choose_turns = true;
  // Segments of one kind less than this apart (s) are reported as one.
  double merge_gap = 0.25;
  IdleOptions idle;
};

// The replay of one arm over one trial. Per-sample vectors hold the analysed
// samples (idle ones removed), n each.
struct ArmReplay {
  std::vector<double> t;                  // s (n)
  std::vector<Status> status;             // ok, a limit, or the IK failure (n)
  std::vector<SlaveJoints<double>> q;     // unwrapped joints; NaN when unsolved (n)
  int t6_turns = 0, m6_turns = 0;         // whole turns added by choose_turns
  std::vector<Segment> violations;        // per joint, outside its limits
  std::vector<Segment> singular_segments; // yaw below the threshold
  std::vector<Segment> unreachable_segments;  // IK has no solution
  std::vector<Segment> discontinuities;   // joint speed above the goals
  std::vector<Segment> idle_segments;     // removed as idle (joint "idle")
  ArmStats stats;
};

// Wrist poses X_FE(t) = X_FX * X_X,tool(t) * X_tool,E of a stream (n).
std::vector<Pose<double>> WristPoses(const ResolvedArm& arm, const Stream& stream);

// Flags idle samples (n) of a stream; the stretches go to *segments.
std::vector<bool> IdleMask(const Stream& stream, const IdleOptions& options,
                           std::vector<Segment>* segments);

// Replays poses X_FE at times t (both n, t strictly increasing). `jobs`
// threads share the IK; `progress` (may be null) counts solved samples.
ArmReplay ReplayPoses(const SlaveGeometry& geometry, const std::vector<double>& t,
                      const std::vector<Pose<double>>& X_FE, const ReplayOptions& options,
                      int jobs = 1, std::atomic<std::int64_t>* progress = nullptr);

// Idle removal, wrist poses and ReplayPoses for one placed stream.
ArmReplay ReplayStream(const SlaveGeometry& geometry, const ResolvedArm& arm,
                       const Stream& stream, const ReplayOptions& options, int jobs = 1,
                       std::atomic<std::int64_t>* progress = nullptr);

// True for the statuses after which every joint was computed.
bool Solved(Status status);

}  // namespace rtw::replay

#endif  // RTW_REPLAY_REPLAY_H_
