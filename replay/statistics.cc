#include "rtwin/replay/statistics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/json_file.h"

namespace rtw::replay {
namespace {

using nlohmann::json;

constexpr const char* kJointNames[kJointCount] = {"l1", "l2", "l3", "t6", "m5", "m6", "m4"};

// The base readers (src/base/json_file.h): errors name the field's path in
// the block, "<source>: field 'ranges.t6.count': ...".
const json& Get(const json& j, const std::string& key, const std::string& source,
                const std::string& path = "") {
  return JsonMember(j, key, source, path);
}

double GetNumber(const json& j, const std::string& key, const std::string& source,
                 const std::string& path = "",
                 double if_null = std::numeric_limits<double>::quiet_NaN()) {
  const json& v = Get(j, key, source, path);
  if (v.is_null()) return if_null;
  return JsonNumber(v, source, JsonFieldPath(path, key));
}

// Counts up to 2^40 (10^12 samples): sums over the trials of a report (at
// most 512 MiB of JSON) then stay far from int64 overflow.
constexpr std::int64_t kMaxCount = std::int64_t{1} << 40;

std::int64_t GetCount(const json& j, const std::string& key, const std::string& source,
                      const std::string& path = "", std::int64_t lo = 0) {
  return JsonInteger(Get(j, key, source, path), source, JsonFieldPath(path, key), lo, kMaxCount);
}

std::string GetString(const json& j, const std::string& key, const std::string& source) {
  return JsonString(Get(j, key, source), source, key);
}

json Finite(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

}  // namespace

const char* JointName(int joint) { return kJointNames[joint]; }

bool IsLengthJoint(int joint) {
  return joint <= static_cast<int>(Joint::kL3) || joint == static_cast<int>(Joint::kM4);
}

int JointFromName(const std::string& name) {
  for (int j = 0; j < kJointCount; ++j) {
    if (name == kJointNames[j]) return j;
  }
  return -1;
}

double HistogramBinWidth(int joint) { return IsLengthJoint(joint) ? 1e-3 : 5.0 * kPi / 180.0; }

void JointStats::AddSlow(double x) {
  ++count;
  min = std::min(min, x);
  max = std::max(max, x);
  const auto bin = static_cast<std::int64_t>(std::floor(x / bin_width));
  if (counts.empty()) {
    first_bin = bin;
    counts.assign(1, 0);
  } else if (bin < first_bin) {
    counts.insert(counts.begin(), static_cast<std::size_t>(first_bin - bin), 0);
    first_bin = bin;
  } else if (bin >= first_bin + static_cast<std::int64_t>(counts.size())) {
    counts.resize(static_cast<std::size_t>(bin - first_bin + 1), 0);
  }
  ++counts[static_cast<std::size_t>(bin - first_bin)];
}

void JointStats::AddMany(const double* x, std::size_t n) {
  constexpr std::int64_t kExact = std::int64_t{1} << 52;
  std::size_t i = 0;
  while (i < n) {
    if (count == 0 || !(first_bin > -kExact && first_bin < kExact)) {
      Add(x[i++]);
      continue;
    }
    // Add's fast path on local copies, until a sample needs a new bin. With
    // |f| < 1e15 and |first_bin| < 2^52 the bin index in integers equals
    // Add's in doubles (every value involved is exact).
    const double width = bin_width;
    const std::int64_t first = first_bin;
    const std::uint64_t size = counts.size();
    std::int64_t* bins = counts.data();
    double lo = min, hi = max;
    std::int64_t c = count;
    for (; i < n; ++i) {
      const double v = x[i];
      const double f = v / width;
      if (!(std::abs(f) < 1e15)) break;
      std::int64_t bin = static_cast<std::int64_t>(f);  // toward zero
      bin -= static_cast<double>(bin) > f;              // floor
      const auto k = static_cast<std::uint64_t>(bin - first);
      if (k >= size) break;
      ++c;
      lo = v < lo ? v : lo;
      hi = v > hi ? v : hi;
      ++bins[k];
    }
    min = lo;
    max = hi;
    count = c;
    if (i < n) AddSlow(x[i++]);
  }
}

void JointStats::Merge(const JointStats& o) {
  if (o.count == 0) {
    min_margin = std::min(min_margin, o.min_margin);
    return;
  }
  if (count == 0) {
    const double margin = std::min(min_margin, o.min_margin);
    *this = o;
    min_margin = margin;
    return;
  }
  count += o.count;
  min = std::min(min, o.min);
  max = std::max(max, o.max);
  min_margin = std::min(min_margin, o.min_margin);
  const std::int64_t lo = std::min(first_bin, o.first_bin);
  const std::int64_t hi = std::max(first_bin + static_cast<std::int64_t>(counts.size()),
                                   o.first_bin + static_cast<std::int64_t>(o.counts.size()));
  std::vector<std::int64_t> merged(static_cast<std::size_t>(hi - lo), 0);
  for (std::size_t k = 0; k < counts.size(); ++k) merged[first_bin - lo + k] += counts[k];
  for (std::size_t k = 0; k < o.counts.size(); ++k) merged[o.first_bin - lo + k] += o.counts[k];
  first_bin = lo;
  counts = std::move(merged);
}

ArmStats::ArmStats() {
  for (int j = 0; j < kJointCount; ++j) joints[j].bin_width = HistogramBinWidth(j);
}

void ArmStats::Merge(const ArmStats& o) {
  recorded += o.recorded;
  idle += o.idle;
  samples += o.samples;
  solved += o.solved;
  within_limits += o.within_limits;
  singular += o.singular;
  min_normalized_margin = std::min(min_normalized_margin, o.min_normalized_margin);
  for (int j = 0; j < kJointCount; ++j) joints[j].Merge(o.joints[j]);
  needed_t6.Merge(o.needed_t6);
  needed_m6.Merge(o.needed_m6);
  winding.Merge(o.winding);
}

std::array<Range, kJointCount> JointLimits(const SlaveGeometry& g) {
  const double inf = std::numeric_limits<double>::infinity();
  return {g.stroke[0], g.stroke[1], g.stroke[2], g.t6_limits,
          g.m5_limits, g.m6_limits, Range{-inf, inf}};
}

json ToJson(const Segment& s, bool with_trial) {
  json j;
  if (with_trial) j["trial"] = s.trial;
  j["joint"] = s.joint;
  if (!s.status.empty()) j["status"] = s.status;
  j["t_start"] = s.t_start;
  j["t_end"] = s.t_end;
  // Unreachable and idle stretches have no joint value to measure.
  j["margin"] = s.status.empty() ? Finite(s.margin) : json(nullptr);
  j["worst"] = s.status.empty() ? Finite(s.worst) : json(nullptr);
  j["samples"] = s.samples;
  // The unit of margin and worst is the joint's (m or rad): named per segment.
  json units = {{"t_start", "s"}, {"t_end", "s"}};
  for (int k = 0; k < kJointCount; ++k) {
    if (s.joint == JointName(k)) units["margin"] = units["worst"] = IsLengthJoint(k) ? "m" : "rad";
  }
  j["units"] = units;
  return j;
}

Segment SegmentFromJson(const json& j, const std::string& source) {
  Segment s;
  JsonObject(j, source, "(segment)");
  if (j.contains("trial")) s.trial = GetString(j, "trial", source);
  if (j.contains("status")) s.status = GetString(j, "status", source);
  s.joint = GetString(j, "joint", source);
  s.margin = GetNumber(j, "margin", source);
  s.worst = GetNumber(j, "worst", source);
  s.t_start = GetNumber(j, "t_start", source);
  s.t_end = GetNumber(j, "t_end", source);
  s.samples = GetCount(j, "samples", source);
  return s;
}

json ToJson(const ArmStats& s) {
  json j;
  j["recorded_samples"] = s.recorded;
  j["idle_samples"] = s.idle;
  j["samples"] = s.samples;
  j["solved"] = s.solved;
  j["solved_fraction"] = s.solved_fraction();
  j["within_limits"] = s.within_limits;
  j["reachable_fraction"] = s.reachable_fraction();
  j["singular_samples"] = s.singular;
  j["min_normalized_margin"] = Finite(s.min_normalized_margin);
  json ranges = json::object(), margins = json::object(), hist = json::object();
  for (int k = 0; k < kJointCount; ++k) {
    const JointStats& js = s.joints[k];
    const char* unit = IsLengthJoint(k) ? "m" : "rad";
    const bool any = js.count > 0;
    ranges[JointName(k)] = {{"min", any ? json(js.min) : json(nullptr)},
                            {"max", any ? json(js.max) : json(nullptr)},
                            {"range", any ? json(js.range()) : json(nullptr)},
                            {"count", js.count},
                            {"unit", unit}};
    margins[JointName(k)] = Finite(js.min_margin);
    hist[JointName(k)] = {{"unit", unit},
                          {"bin_width", js.bin_width},
                          {"first_bin", js.first_bin},
                          {"counts", js.counts}};
  }
  j["ranges"] = ranges;
  j["min_margin"] = margins;
  json margin_units = json::object();
  for (int k = 0; k < kJointCount; ++k) margin_units[JointName(k)] = IsLengthJoint(k) ? "m" : "rad";
  j["min_margin_units"] = margin_units;
  j["histograms"] = hist;
  const auto extent = [](const Extent& e) {
    const bool any = e.count > 0;
    return json{{"min", any ? json(e.min) : json(nullptr)},
                {"max", any ? json(e.max) : json(nullptr)},
                {"range", any ? json(e.range()) : json(nullptr)},
                {"count", e.count},
                {"unit", "rad"}};
  };
  j["needed_ranges"] = {{"t6", extent(s.needed_t6)}, {"m6", extent(s.needed_m6)}};
  // Per field (docs/formats.md, "Units"): a joint's values in its unit;
  // first_bin is a bin index on the grid of bin_width.
  json units = {{"solved", "sample"}, {"within_limits", "sample"}, {"min_normalized_margin", "1"}};
  for (int k = 0; k < kJointCount; ++k) {
    const std::string joint = JointName(k);
    const char* unit = IsLengthJoint(k) ? "m" : "rad";
    for (const char* f : {"min", "max", "range"}) units["ranges." + joint + "." + f] = unit;
    units["histograms." + joint + ".bin_width"] = unit;
    units["histograms." + joint + ".first_bin"] = "bin index";
  }
  for (const char* joint : {"t6", "m6"}) {
    for (const char* f : {"min", "max", "range"}) {
      units[std::string("needed_ranges.") + joint + "." + f] = "rad";
    }
  }
  j["units"] = units;
  j["winding"] = {{"turns", s.winding.turns},
                  {"net_turns", s.winding.net_turns},
                  {"rotation", s.winding.rotation},
                  {"units", {{"turns", "turn"}, {"net_turns", "turn"}, {"rotation", "rad"}}}};
  return j;
}

ArmStats ArmStatsFromJson(const json& j, const std::string& source) {
  ArmStats s;
  s.recorded = GetCount(j, "recorded_samples", source);
  s.idle = GetCount(j, "idle_samples", source);
  s.samples = GetCount(j, "samples", source);
  s.solved = GetCount(j, "solved", source);
  s.within_limits = GetCount(j, "within_limits", source);
  s.singular = GetCount(j, "singular_samples", source);
  s.min_normalized_margin = GetNumber(j, "min_normalized_margin", source, "",
                                      std::numeric_limits<double>::infinity());
  const json& ranges = Get(j, "ranges", source);
  const json& margins = Get(j, "min_margin", source);
  const json& hist = Get(j, "histograms", source);
  for (int k = 0; k < kJointCount; ++k) {
    const std::string joint = JointName(k);
    JointStats& js = s.joints[k];
    const std::string rp = "ranges." + joint;
    const json& r = Get(ranges, joint, source, "ranges");
    js.count = GetCount(r, "count", source, rp);
    if (js.count > 0) {
      js.min = GetNumber(r, "min", source, rp);
      js.max = GetNumber(r, "max", source, rp);
    }
    js.min_margin = GetNumber(margins, joint, source, "min_margin",
                              std::numeric_limits<double>::infinity());
    const std::string hp = "histograms." + joint;
    const json& h = Get(hist, joint, source, "histograms");
    js.bin_width = GetNumber(h, "bin_width", source, hp);
    // Bounded so that merging histograms cannot allocate without limit: a
    // million 1 mm or 5 deg bins is far beyond any joint's travel.
    constexpr std::int64_t kMaxBins = 1000000;
    js.first_bin = JsonInteger(Get(h, "first_bin", source, hp), source, hp + ".first_bin", -kMaxBins, kMaxBins);
    const json& counts = Get(h, "counts", source, hp);
    if (!counts.is_array() || static_cast<std::int64_t>(counts.size()) > kMaxBins) {
      JsonFieldError(source, hp + ".counts", "expected an array of at most a million counts");
    }
    js.counts.clear();
    for (std::size_t i = 0; i < counts.size(); ++i) {
      js.counts.push_back(JsonInteger(counts[i], source, fmt::format("{}.counts[{}]", hp, i), 0, kMaxCount));
    }
    if (std::abs(js.bin_width - HistogramBinWidth(k)) > 1e-15) {
      JsonFieldError(source, hp + ".bin_width", "differs from this rtwin's");
    }
  }
  const json& needed = Get(j, "needed_ranges", source);
  for (const char* joint : {"t6", "m6"}) {
    Extent& e = std::string(joint) == "t6" ? s.needed_t6 : s.needed_m6;
    const std::string np = std::string("needed_ranges.") + joint;
    const json& r = Get(needed, joint, source, "needed_ranges");
    e.count = GetCount(r, "count", source, np);
    if (e.count > 0) {
      e.min = GetNumber(r, "min", source, np);
      e.max = GetNumber(r, "max", source, np);
    }
  }
  const json& w = Get(j, "winding", source);
  s.winding.turns = GetCount(w, "turns", source, "winding");
  s.winding.net_turns = JsonInteger(Get(w, "net_turns", source, "winding"), source,
                                    "winding.net_turns", -kMaxCount, kMaxCount);
  s.winding.rotation = GetNumber(w, "rotation", source, "winding");
  if (!(s.winding.rotation >= 0)) JsonFieldError(source, "winding.rotation", "expected a number >= 0");
  return s;
}

}  // namespace rtw::replay
