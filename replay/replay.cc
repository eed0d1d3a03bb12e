#include "rtwin/replay/replay.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rtwin/src/base/parallel.h"
#include "rtwin/src/continuity.h"
#include "rtwin/src/kinematics_batch.h"

namespace rtw::replay {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kTwoPi = 2.0 * kPi;

// Opens, extends and closes one kind of segment as samples go by. A segment
// that starts within `merge_gap` seconds of the previous one's end continues
// it (noise around a threshold would otherwise cut one stretch into many).
class SegmentBuilder {
 public:
  SegmentBuilder(std::vector<Segment>* out, std::string joint, double merge_gap,
                 std::string status = "")
      : out_(out), joint_(std::move(joint)), status_(std::move(status)), gap_(merge_gap) {}
  ~SegmentBuilder() {
    Close();
    Flush();
  }

  // `active` for the sample at t; the worst sample has the smallest margin.
  // Small enough to inline: most samples open no segment.
  void Step(bool active, double t_start, double t, double margin, double value) {
    if (!active) {
      Close();
      return;
    }
    Extend(t_start, t, margin, value);
  }
  void SetStatus(const std::string& status) { status_ = status; }
  void Close() {
    if (open_) pending_ = true;
    open_ = false;
  }
  bool open() const { return open_; }

 private:
  void Extend(double t_start, double t, double margin, double value) {
    if (!open_) {
      open_ = true;
      if (pending_ && t_start - current_.t_end <= gap_ && current_.status == status_) {
        pending_ = false;  // continue the previous segment
      } else {
        Flush();
        current_ = Segment{};
        current_.joint = joint_;
        current_.status = status_;
        current_.t_start = t_start;
        current_.margin = std::numeric_limits<double>::infinity();
      }
    }
    current_.t_end = t;
    ++current_.samples;
    if (margin < current_.margin) {
      current_.margin = margin;
      current_.worst = value;
    }
  }
  void Flush() {
    if (pending_) out_->push_back(current_);
    pending_ = false;
  }

  std::vector<Segment>* out_;
  std::string joint_, status_;
  double gap_;
  Segment current_;
  bool open_ = false;
  bool pending_ = false;  // current_ is closed but may still be continued
};

double Margin(double x, const Range& r) { return std::min(x - r.lo, r.hi - x); }

// Whole turns k maximising the samples with x + 2 pi k inside r, then the
// smallest margin, then preferring small |k|. The smallest margin of a
// shift follows from min and max alone, so only shifts that overlap the
// range need a counting pass.
int BestTurns(const std::vector<double>& x, const Range& r) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const double v : x) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (!(lo <= hi)) return 0;
  const int k_lo = static_cast<int>(std::floor((r.lo - hi) / kTwoPi)) - 1;
  const int k_hi = static_cast<int>(std::ceil((r.hi - lo) / kTwoPi)) + 1;
  int best = 0;
  std::int64_t best_count = -1;
  double best_margin = -std::numeric_limits<double>::infinity();
  for (int k = k_lo; k <= k_hi; ++k) {
    const double shift = kTwoPi * k;
    const double margin = std::min(lo + shift - r.lo, r.hi - hi - shift);
    std::int64_t count = 0;
    if (lo + shift <= r.hi && hi + shift >= r.lo) {  // overlaps the range
      for (const double v : x) count += r.Contains(v + shift);
    }
    const bool better =
        count > best_count || (count == best_count && margin > best_margin) ||
        (count == best_count && margin == best_margin && std::abs(k) < std::abs(best));
    if (better) {
      best = k;
      best_count = count;
      best_margin = margin;
    }
  }
  return best;
}

void SetNaN(SlaveJoints<double>* q) {
  q->l.fill(kNaN);
  q->t.fill(kNaN);
  q->m4 = q->m5 = q->m6 = kNaN;
}

}  // namespace

bool Solved(Status s) { return JointsComputed(s); }

std::vector<Pose<double>> WristPoses(const ResolvedArm& arm, const Stream& stream) {
  const Pose<double> X_FX = arm.X_FX();
  std::vector<Pose<double>> out;
  out.reserve(stream.X.size());
  for (const Pose<double>& X_Xtool : stream.X) out.push_back(X_FX * X_Xtool * arm.X_tool_E);
  return out;
}

std::vector<bool> IdleMask(const Stream& s, const IdleOptions& o,
                           std::vector<Segment>* segments) {
  const std::size_t n = s.t.size();
  std::vector<bool> idle(n, false);
  if (o.speed <= 0 || n < 2) return idle;
  // Slow samples: speeds over a window around each sample.
  std::vector<bool> slow(n, false);
  std::size_t j0 = 0, j1 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    while (j0 < i && s.t[j0] < s.t[i] - 0.5 * o.window) ++j0;
    if (j1 < i) j1 = i;
    while (j1 + 1 < n && s.t[j1 + 1] <= s.t[i] + 0.5 * o.window) ++j1;
    std::size_t a = j0, b = j1;
    if (a == b) {  // window shorter than the sample spacing
      a = i > 0 ? i - 1 : i;
      b = i + 1 < n ? i + 1 : i;
    }
    const double dt = s.t[b] - s.t[a];
    const double v = (s.X[b].p - s.X[a].p).norm() / dt;
    const double w = RotationDistance(s.X[a].R, s.X[b].R) / dt;
    slow[i] = v < o.speed && w < o.angular;
  }
  // Runs of slow samples lasting at least min_time.
  for (std::size_t i = 0; i < n;) {
    if (!slow[i]) {
      ++i;
      continue;
    }
    std::size_t k = i;
    while (k + 1 < n && slow[k + 1]) ++k;
    if (s.t[k] - s.t[i] >= o.min_time) {
      for (std::size_t m = i; m <= k; ++m) idle[m] = true;
      Segment seg;
      seg.joint = "idle";
      seg.status = "idle";
      seg.t_start = s.t[i];
      seg.t_end = s.t[k];
      seg.samples = static_cast<std::int64_t>(k - i + 1);
      segments->push_back(seg);
    }
    i = k + 1;
  }
  return idle;
}

ArmReplay ReplayPoses(const SlaveGeometry& g, const std::vector<double>& t,
                      const std::vector<Pose<double>>& X_FE, const ReplayOptions& options,
                      int jobs, std::atomic<std::int64_t>* progress) {
  const std::int64_t n = static_cast<std::int64_t>(t.size());
  ArmReplay out;
  out.t = t;
  out.q.resize(static_cast<std::size_t>(n));
  out.status.resize(static_cast<std::size_t>(n));
  // Per sample besides the joints: leg U-joint distances (the stroke limits
  // them) and the exact-singularity flag.
  std::vector<std::array<double, 3>> distance(static_cast<std::size_t>(n));
  std::vector<unsigned char> exactly_singular(static_cast<std::size_t>(n));

  // 1. IK at every sample, independent (parallel). Limits are checked later,
  //    on the unwrapped trajectory.
  //    SolveIkBatch (the AVX2 kernel where the CPU has it) gives SolveIk's
  //    results bit for bit, a block of poses at a time.
  ParallelFor(n, jobs, 4096, [&](std::int64_t begin, std::int64_t end) {
    IkOptions ik;
    ik.legs = options.legs;
    ik.check_limits = false;
    constexpr std::int64_t kBlock = 256;
    std::vector<IkSolution<double>> block(kBlock);
    for (std::int64_t b = begin; b < end; b += kBlock) {
      const std::int64_t count = std::min(kBlock, end - b);
      SolveIkBatch(g, X_FE.data() + b, static_cast<std::size_t>(count), ik, block.data());
      for (std::int64_t j = 0; j < count; ++j) {
        const IkSolution<double>& s = block[j];
        const std::int64_t i = b + j;
        out.status[i] = s.status;
        exactly_singular[i] = s.yaw_singular;
        out.q[i] = s.q;
        for (int k = 0; k < 3; ++k) distance[i][k] = s.legs[k].distance;
      }
    }
    if (progress != nullptr) progress->fetch_add(end - begin);
  });

  // 2. Continuity, in time order: the continuous split at the yaw
  //    singularity, then the turn of th_t6 and th_m6 nearest the previous
  //    solved sample. The solved samples' th_t6 and th_m6 are gathered for
  //    the turn choice, whose counting passes then run over plain arrays.
  std::vector<double> solved_t6, solved_m6;
  if (options.choose_turns) {
    solved_t6.reserve(static_cast<std::size_t>(n));
    solved_m6.reserve(static_cast<std::size_t>(n));
  }
  const SlaveJoints<double>* previous = nullptr;
  for (std::int64_t i = 0; i < n; ++i) {
    if (out.status[i] != Status::kOk) continue;
    SlaveJoints<double>& q = out.q[i];
    if (previous != nullptr) {
      if (exactly_singular[i]) {
        ContinuousSplit(previous->t[5], previous->m6, &q.t[5], &q.m6);
      } else {
        UnwrapMultiTurn(*previous, &q);
      }
    }
    previous = &q;
    if (options.choose_turns) {
      solved_t6.push_back(q.t[5]);
      solved_m6.push_back(q.m6);
    }
  }

  // 3. Whole turns that fit the limits best.
  if (options.choose_turns) {
    out.t6_turns = BestTurns(solved_t6, g.t6_limits);
    out.m6_turns = BestTurns(solved_m6, g.m6_limits);
  }
  // The turns are added to the solved samples in step 4's pass (the others
  // become NaN there), which saves a pass over the joints.

  // 4. Limits, segments, statistics.
  const std::array<Range, kJointCount> limits = JointLimits(g);
  ArmStats& st = out.stats;
  st.recorded = st.samples = n;
  {
    std::vector<SegmentBuilder> violation;
    violation.reserve(6);
    const double gap = options.merge_gap;
    for (int j = 0; j < 6; ++j) violation.emplace_back(&out.violations, JointName(j), gap);
    SegmentBuilder singular(&out.singular_segments, "m5", gap);
    SegmentBuilder unreachable(&out.unreachable_segments, "ik", gap, "unreachable");
    const int speed_joints[3] = {static_cast<int>(Joint::kT6), static_cast<int>(Joint::kM5),
                                 static_cast<int>(Joint::kM6)};
    const double max_speed[3] = {options.max_speed_t6, options.max_speed_m5,
                                 options.max_speed_m6};
    std::vector<SegmentBuilder> jump;
    jump.reserve(3);
    for (int j : speed_joints) jump.emplace_back(&out.discontinuities, JointName(j), gap);

    // The smallest normalised margin: division by a positive width is
    // monotone, so min over samples of m / w is (min over samples of m) / w,
    // taken once per joint after the loop, bit for bit the same.
    bool widths_positive = true;
    for (int j = 0; j < kJointCount; ++j) {
      if (j != static_cast<int>(Joint::kM4)) widths_positive &= limits[j].width() > 0;
    }
    // Joint values of solved samples, a block at a time in time order: each
    // histogram then takes its samples in one tight loop (AddMany), the same
    // values in the same order as sample by sample. Margins likewise.
    constexpr std::size_t kColumn = 512;
    std::vector<double> column(kJointCount * kColumn);
    std::size_t filled = 0;
    const auto flush = [&] {
      for (int j = 0; j < kJointCount; ++j) {
        st.joints[j].AddMany(column.data() + j * kColumn, filled);
      }
      filled = 0;
    };
    double min_margin[kJointCount];
    for (int j = 0; j < kJointCount; ++j) min_margin[j] = st.joints[j].min_margin;
    bool violation_open = false;  // some violation segment is open
    std::int64_t last_solved = -1;
    // Winding (statistics.h, Winding): K whole turns of the common motion
    // sigma = (t6 + m6) / 2 over the steps that touch a near-singular
    // sample; `residual` is the accumulation since K last changed.
    std::int64_t winding = 0;
    double residual = 0, previous_sigma = 0;
    bool have_sigma = false, previous_near = false;
    for (std::int64_t i = 0; i < n; ++i) {
      if (out.status[i] != Status::kOk) {
        SetNaN(&out.q[i]);
        for (SegmentBuilder& b : violation) b.Close();
        violation_open = false;
        singular.Close();
        for (SegmentBuilder& b : jump) b.Close();
        if (!unreachable.open()) unreachable.SetStatus(StatusWord(out.status[i]));
        unreachable.Step(true, t[i], t[i], 0, 0);
        continue;
      }
      unreachable.Close();
      ++st.solved;
      SlaveJoints<double>& q = out.q[i];
      if (options.choose_turns) {
        q.t[5] += kTwoPi * out.t6_turns;
        q.m6 += kTwoPi * out.m6_turns;
      }
      const std::array<double, 3>& d = distance[i];
      const double value[kJointCount] = {q.l[0], q.l[1], q.l[2], q.t[5], q.m5, q.m6, q.m4};
      for (int j = 0; j < kJointCount; ++j) column[j * kColumn + filled] = value[j];
      if (++filled == kColumn) flush();
      // Leg stroke limits the U-joint distance (the same as l_i in the
      // approximate model).
      const double checked[6] = {d[0], d[1], d[2], q.t[5], q.m5, q.m6};
      double margin[6];
      bool inside = true;
      for (int j = 0; j < 6; ++j) {
        margin[j] = Margin(checked[j], limits[j]);
        min_margin[j] = std::min(min_margin[j], margin[j]);
        inside &= !(margin[j] < 0);
      }
      Status status = Status::kOk;
      if (!widths_positive) {
        double normalized = std::numeric_limits<double>::infinity();
        for (int j = 0; j < 6; ++j) {
          normalized = std::min(normalized, margin[j] / limits[j].width());
        }
        st.min_normalized_margin = std::min(st.min_normalized_margin, normalized);
      }
      // A sample inside every limit only closes violation segments.
      if (!inside || violation_open) {
        for (int j = 0; j < 6; ++j) {
          violation[j].Step(margin[j] < 0, t[i], t[i], margin[j], value[j]);
        }
        violation_open = !inside;
      }
      // Report order of the first violated limit: stroke, yaw, roll, gross.
      if (!inside) {
        const bool stroke = margin[0] < 0 || margin[1] < 0 || margin[2] < 0;
        status = stroke ? Status::kLegStrokeExceeded
                 : Margin(q.m5, g.m5_limits) < 0 ? Status::kYawOutOfRange
                 : Margin(q.m6, g.m6_limits) < 0 ? Status::kRollOutOfRange
                                                 : Status::kGrossRotationOutOfRange;
      }
      out.status[i] = status;
      st.within_limits += inside;
      const bool near = q.m5 < options.singular_threshold;
      st.singular += near;
      singular.Step(near, t[i], t[i], q.m5 - options.singular_threshold, q.m5);
      const double sigma = 0.5 * (q.t[5] + q.m6);
      if (have_sigma && (near || previous_near)) {
        const double step = sigma - previous_sigma;
        st.winding.rotation += std::abs(step);
        residual += step;
        const auto turns = static_cast<std::int64_t>(residual / kTwoPi);  // toward zero
        if (turns != 0) {
          winding += turns;
          residual -= kTwoPi * static_cast<double>(turns);
          st.winding.turns += turns < 0 ? -turns : turns;
        }
      }
      have_sigma = true;
      previous_sigma = sigma;
      previous_near = near;
      st.needed_t6.Add(q.t[5] - kTwoPi * static_cast<double>(winding));
      st.needed_m6.Add(q.m6 - kTwoPi * static_cast<double>(winding));
      // Speeds from the previous sample, when that one was solved too.
      for (int k = 0; k < 3; ++k) {
        if (last_solved != i - 1 || i == 0) {
          jump[k].Close();
          continue;
        }
        const int j = speed_joints[k];
        const SlaveJoints<double>& p = out.q[i - 1];
        const double before = j == static_cast<int>(Joint::kT6)   ? p.t[5]
                              : j == static_cast<int>(Joint::kM5) ? p.m5
                                                                  : p.m6;
        const double change = std::abs(value[j] - before);
        const double dt = t[i] - t[i - 1];
        // Below half the limit's change the speed cannot exceed it: no
        // division (rounding moves the quotient far less than a factor 2).
        if (change < 0.5 * (max_speed[k] * dt)) {
          jump[k].Close();
          continue;
        }
        const double v = change / dt;
        jump[k].Step(v > max_speed[k], t[i - 1], t[i], max_speed[k] - v, v);
      }
      last_solved = i;
    }
    st.winding.net_turns = winding;
    flush();
    for (int j = 0; j < 6; ++j) st.joints[j].min_margin = min_margin[j];
    if (widths_positive) {
      for (int j = 0; j < kJointCount; ++j) {
        if (j == static_cast<int>(Joint::kM4)) continue;
        st.min_normalized_margin =
            std::min(st.min_normalized_margin, st.joints[j].min_margin / limits[j].width());
      }
    }
  }
  const auto by_start = [](const Segment& a, const Segment& b) {
    return a.t_start < b.t_start || (a.t_start == b.t_start && a.joint < b.joint);
  };
  std::stable_sort(out.violations.begin(), out.violations.end(), by_start);
  std::stable_sort(out.discontinuities.begin(), out.discontinuities.end(), by_start);
  return out;
}

ArmReplay ReplayStream(const SlaveGeometry& geometry, const ResolvedArm& arm,
                       const Stream& stream, const ReplayOptions& options, int jobs,
                       std::atomic<std::int64_t>* progress) {
  std::vector<Segment> idle_segments;
  const std::vector<bool> idle = IdleMask(stream, options.idle, &idle_segments);
  std::vector<Pose<double>> X_FE = WristPoses(arm, stream);
  std::vector<double> t = stream.t;
  std::int64_t removed = 0;
  if (!idle_segments.empty()) {
    std::size_t k = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (idle[i]) continue;
      t[k] = t[i];
      X_FE[k] = X_FE[i];
      ++k;
    }
    removed = static_cast<std::int64_t>(t.size() - k);
    t.resize(k);
    X_FE.resize(k);
    if (progress != nullptr) progress->fetch_add(removed);
  }
  ArmReplay out = ReplayPoses(geometry, t, X_FE, options, jobs, progress);
  out.idle_segments = std::move(idle_segments);
  out.stats.recorded = static_cast<std::int64_t>(stream.t.size());
  out.stats.idle = removed;
  return out;
}

}  // namespace rtw::replay
