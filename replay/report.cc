#include "rtwin/replay/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/csv.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/json_file.h"
#include "rtwin/src/base/text.h"
#include "rtwin/src/geometry_io.h"

namespace rtw::replay {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kDegPerRad = 180.0 / kPi;
constexpr std::int64_t kMaxShards = 1000000;
constexpr const char* kSegmentLists[] = {"violations", "singular_segments",
                                         "unreachable_segments", "discontinuities",
                                         "idle_segments"};

json Segments(const std::vector<Segment>& segments) {
  json out = json::array();
  for (const Segment& s : segments) out.push_back(ToJson(s, /*with_trial=*/false));
  return out;
}

const char* LimitSetWord(const std::optional<LimitSet>& set) {
  if (!set) return "geometry";
  return *set == LimitSet::kAsBuilt ? "as_built" : "next_generation";
}

json OptionsToJson(const ReplayOptions& o) {
  return {{"legs", o.legs == LegModel::kExact ? "exact" : "approximate"},
          {"singular_threshold", o.singular_threshold},
          {"max_speed", {{"t6", o.max_speed_t6}, {"m5", o.max_speed_m5}, {"m6", o.max_speed_m6}}},
          {"choose_turns", o.choose_turns},
          {"merge_gap", o.merge_gap},
          {"idle",
           {{"speed", o.idle.speed},
            {"angular", o.idle.angular},
            {"min_time", o.idle.min_time},
            {"window", o.idle.window}}}};
}

json JointLimitsJson(const SlaveGeometry& g) {
  const std::array<Range, kJointCount> limits = JointLimits(g);
  json out = json::object();
  for (int j = 0; j < kJointCount; ++j) {
    out[JointName(j)] = std::isfinite(limits[j].lo) ? json::array({limits[j].lo, limits[j].hi})
                                                    : json(nullptr);
  }
  return out;
}

// The units of the report's settings (docs/formats.md, "Units"); the arm
// and trial blocks carry their own maps.
json ReportUnits() {
  json u = {{"geometry.d*", "m"},
            {"geometry.h", "m/rad"},
            {"geometry.p_BF", "m"},
            {"geometry.R_BF", "1"},
            {"geometry.legs.A", "m"},
            {"geometry.legs.U", "m"},
            {"geometry.legs.stroke", "m"},
            {"geometry.limits.*", "rad"},
            {"geometry.wrist_to_tip", "m"},
            {"options.singular_threshold", "rad"},
            {"options.max_speed.*", "rad/s"},
            {"options.merge_gap", "s"},
            {"options.idle.speed", "m/s"},
            {"options.idle.angular", "rad/s"},
            {"options.idle.min_time", "s"},
            {"options.idle.window", "s"},
            {"trials_total", "count"},
            {"shard.merged_from", "count"}};  // shards, in a merged report
  for (int j = 0; j < kJointCount; ++j) {
    u["joint_limits." + std::string(JointName(j))] = IsLengthJoint(j) ? "m" : "rad";
  }
  return u;
}

std::string Num(double x) { return std::isfinite(x) ? fmt::format("{:.9g}", x) : "nan"; }

// Report text: invalid UTF-8 (a trial file name with byte 0xFF) becomes
// U+FFFD instead of an exception after the run.
void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.flush();
  if (!out) throw std::runtime_error(path + ": write failed");
}

std::string Dump(const json& j) { return j.dump(1, ' ', false, json::error_handler_t::replace); }

// A shard's report.json, with the fields the merge relies on checked.
json ReadShardReport(const std::string& path) {
  if (!fs::exists(path)) {
    throw InputError(path, 0, 0, "cannot open (is it a replay output folder?)");
  }
  json r = ReadJsonFile(path, "replay report");
  if (!r.is_object() || !r.contains("schema") || r["schema"] != kReportSchema) {
    throw InputError(path, 0, 0,
                     fmt::format("not an rtwin replay report (schema '{}')", kReportSchema));
  }
  // A run that a simulation fault stopped is not a result to merge.
  if (r.contains("complete") && !JsonBool(r["complete"], path, "complete")) {
    std::string why = "a fault stopped its simulation";
    if (r.contains("fault") && r["fault"].is_object() && r["fault"].contains("time_s") &&
        r["fault"]["time_s"].is_number() && r["fault"].contains("cause") &&
        r["fault"]["cause"].is_string()) {
      why = fmt::format("its simulation stopped at t = {:.4f} s: {}",
                        r["fault"]["time_s"].get<double>(),
                        Clip(r["fault"]["cause"].get<std::string>()));
    }
    throw InputError(path, 0, 0,
                     fmt::format("incomplete replay output (\"complete\": false: {}); run "
                                 "this shard again",
                                 why));
  }
  const json& shard = JsonObject(JsonMember(r, "shard", path, ""), path, "shard");
  const std::int64_t count =
      JsonInteger(JsonMember(shard, "count", path, "shard"), path, "shard.count", 1, kMaxShards);
  JsonInteger(JsonMember(shard, "index", path, "shard"), path, "shard.index", 0, count - 1);
  JsonInteger(JsonMember(r, "trials_total", path, ""), path, "trials_total", 0, 1 << 30);
  const json& trials = JsonMember(r, "trials", path, "");
  if (!trials.is_array()) JsonFieldError(path, "trials", "expected an array");
  for (std::size_t k = 0; k < trials.size(); ++k) {
    const std::string f = fmt::format("trials[{}]", k);
    const json& t = JsonObject(trials[k], path, f);
    JsonString(JsonMember(t, "name", path, f), path, f + ".name");
    const json& arms = JsonObject(JsonMember(t, "arms", path, f), path, f + ".arms");
    for (const auto& [arm, a] : arms.items()) {
      const std::string fa = f + ".arms." + Clip(arm);
      JsonObject(a, path, fa);
      if (a.contains("active")) JsonBool(a["active"], path, fa + ".active");
      for (const char* name : kSegmentLists) {
        if (a.contains(name) && !a[name].is_array()) {
          JsonFieldError(path, fa + "." + name, "expected an array");
        }
      }
    }
  }
  return r;
}

}  // namespace

std::pair<int, int> Shard::Slice(int total) const {
  const auto at = [&](int k) {
    return static_cast<int>(static_cast<long long>(total) * k / count);
  };
  return {at(index), at(index + 1)};
}

Shard ParseShard(const std::string& text, const char* option) {
  const std::size_t slash = text.find('/');
  Shard s;
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    std::size_t used = 0;
    s.index = std::stoi(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("");
    const std::string n = text.substr(slash + 1);
    s.count = std::stoi(n, &used);
    if (used != n.size()) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument(
        fmt::format("{} '{}': expected I/N with integers 0 <= I < N", option, text));
  }
  if (!s.valid()) {
    throw std::invalid_argument(
        fmt::format("{} '{}': expected I/N with 0 <= I < N (shards count from 0)", option, text));
  }
  return s;
}

json TrialToJson(const TrialResult& t) {
  json j;
  j["name"] = t.name;
  j["path"] = t.path;
  j["format"] = t.format;
  j["reader"] = {{"max_orthonormality_error", t.notes.max_orthonormality_error},
                 {"mean_orthonormality_error", t.notes.mean_orthonormality_error},
                 {"max_rotation_correction", t.notes.max_rotation_correction},
                 {"repaired_rotations", t.notes.repaired_rotations}};
  j["units"] = {{"reader.max_orthonormality_error", "1"},
                {"reader.mean_orthonormality_error", "1"},
                {"reader.max_rotation_correction", "1"},
                {"reader.repaired_rotations", "count"}};
  json arms = json::object();
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const TrialArmResult& r = t.arms[static_cast<int>(arm)];
    json a;
    if (r.placement.active) {
      a = ToJson(r.replay.stats);
      a["placement"] = ResolvedToJson(r.placement);
      a["turns"] = {{"t6", r.replay.t6_turns}, {"m6", r.replay.m6_turns}};
      // A pose's rotation matrix is unitless, its translation in m.
      a["units"]["placement.*.R"] = "1";
      a["units"]["placement.*.p"] = "m";
      a["units"]["turns.*"] = "turn";
      a["violations"] = Segments(r.replay.violations);
      a["singular_segments"] = Segments(r.replay.singular_segments);
      a["unreachable_segments"] = Segments(r.replay.unreachable_segments);
      a["discontinuities"] = Segments(r.replay.discontinuities);
      a["idle_segments"] = Segments(r.replay.idle_segments);
    }
    a["active"] = r.placement.active;
    a["stream"] = r.placement.stream;
    arms[ArmName(arm)] = a;
  }
  j["arms"] = arms;
  return j;
}

json AggregateArms(const std::vector<json>& trials, const std::string& source) {
  json out = json::object();
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    ArmStats stats;
    int active = 0;
    std::map<std::string, json> lists;
    for (const char* name : kSegmentLists) lists[name] = json::array();
    for (const json& t : trials) {
      const bool named = t.is_object() && t.contains("name") && t["name"].is_string();
      const std::string trial_name = named ? t["name"].get<std::string>() : std::string();
      const std::string where = fmt::format("{}: trial '{}' arm {}", source,
                                            named ? Clip(trial_name) : "?", ArmName(arm));
      if (!t.is_object() || !t.contains("arms") || !t["arms"].is_object() ||
          !t["arms"].contains(ArmName(arm))) {
        throw std::invalid_argument(where + ": missing");
      }
      const json& a = t["arms"][ArmName(arm)];
      if (!a.is_object()) throw std::invalid_argument(where + ": expected an object");
      if (!a.contains("active")) continue;
      if (!a["active"].is_boolean()) throw std::invalid_argument(where + ": 'active' must be true or false");
      if (!a["active"].get<bool>()) continue;
      ++active;
      stats.Merge(ArmStatsFromJson(a, where));
      for (const char* name : kSegmentLists) {
        if (!a.contains(name)) continue;
        if (!a[name].is_array()) throw std::invalid_argument(where + ": '" + name + "' must be an array");
        for (const json& s : a[name]) {
          Segment seg = SegmentFromJson(s, where);
          seg.trial = trial_name;
          lists[name].push_back(ToJson(seg, /*with_trial=*/true));
        }
      }
    }
    json a = ToJson(stats);
    a["trials"] = active;
    for (const char* name : kSegmentLists) a[name] = lists[name];
    out[ArmName(arm)] = a;
  }
  return out;
}

json PerTrialRows(const std::vector<json>& trials, const std::string& source) {
  json rows = json::array();
  for (const json& t : trials) {
    const bool named = t.is_object() && t.contains("name") && t["name"].is_string();
    const std::string trial_name = named ? t["name"].get<std::string>() : std::string();
    for (Arm arm : {Arm::kLeft, Arm::kRight}) {
      const std::string where = fmt::format("{}: trial '{}' arm {}", source,
                                            named ? Clip(trial_name) : "?", ArmName(arm));
      if (!t.is_object() || !t.contains("arms") || !t["arms"].is_object() ||
          !t["arms"].contains(ArmName(arm)) || !t["arms"][ArmName(arm)].is_object()) {
        throw std::invalid_argument(where + ": missing");
      }
      const json& a = t["arms"][ArmName(arm)];
      if (!a.contains("active") || !a["active"].is_boolean() || !a["active"].get<bool>()) continue;
      const ArmStats st = ArmStatsFromJson(a, where);
      json hits = json::object();
      std::int64_t segments = 0;
      for (int j = 0; j < kJointCount; ++j) {
        if (j != static_cast<int>(Joint::kM4)) hits[JointName(j)] = 0;
      }
      if (a.contains("violations")) {
        if (!a["violations"].is_array()) throw std::invalid_argument(where + ": 'violations' must be an array");
        for (const json& v : a["violations"]) {
          const Segment seg = SegmentFromJson(v, where);
          if (!hits.contains(seg.joint)) {
            throw std::invalid_argument(where + ": violation of unknown joint '" + Clip(seg.joint) + "'");
          }
          hits[seg.joint] = hits[seg.joint].get<std::int64_t>() + 1;
          ++segments;
        }
      }
      json ranges = json::object();
      for (int j = 0; j < kJointCount; ++j) {
        const JointStats& js = st.joints[j];
        ranges[JointName(j)] = js.count > 0 ? json(js.range()) : json(nullptr);
      }
      const auto needed = [](const Extent& e) { return e.count > 0 ? json(e.range()) : json(nullptr); };
      const JointStats& yaw = st.joints[static_cast<int>(Joint::kM5)];
      json row;
      row["trial"] = trial_name;
      row["arm"] = ArmName(arm);
      row["samples"] = st.samples;
      row["unreachable_samples"] = st.samples - st.solved;
      row["solved_fraction"] = st.solved_fraction();
      row["reachable_fraction"] = st.reachable_fraction();
      row["outside_limits_samples"] = st.solved - st.within_limits;
      row["limit_segments"] = segments;
      row["limit_segments_by_joint"] = hits;
      row["min_yaw"] = yaw.count > 0 ? json(yaw.min) : json(nullptr);
      row["singular_samples"] = st.singular;
      row["ranges"] = ranges;
      row["needed_ranges"] = {{"t6", needed(st.needed_t6)}, {"m6", needed(st.needed_m6)}};
      row["winding_turns"] = st.winding.turns;
      row["winding_rotation"] = st.winding.rotation;
      json units = {{"samples", "sample"},
                    {"unreachable_samples", "sample"},
                    {"solved_fraction", "1"},
                    {"reachable_fraction", "1"},
                    {"outside_limits_samples", "sample"},
                    {"limit_segments", "segment"},
                    {"limit_segments_by_joint.*", "segment"},
                    {"min_yaw", "rad"},
                    {"singular_samples", "sample"},
                    {"needed_ranges.t6", "rad"},
                    {"needed_ranges.m6", "rad"},
                    {"winding_turns", "turn"},
                    {"winding_rotation", "rad"}};
      for (int j = 0; j < kJointCount; ++j) {
        units["ranges." + std::string(JointName(j))] = IsLengthJoint(j) ? "m" : "rad";
      }
      row["units"] = units;
      rows.push_back(row);
    }
  }
  return rows;
}

std::string PerTrialTable(const json& report) {
  const json& rows = report.at("per_trial");
  std::size_t width = 5;
  for (const json& r : rows) width = std::max(width, r["trial"].get<std::string>().size());
  width = std::min<std::size_t>(width, 32);
  std::string out = fmt::format(
      "Per trial ({} row(s), one per trial and arm; counts in samples, angles in deg, lengths "
      "in mm; 'need': apart from the winding at the wrist singularity)\n",
      rows.size());
  out += fmt::format(
      "{:<{}} {:<5} {:>8} {:>7} {:>7} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>6} "
      "{:>6} {:>6} {:>6}  {}\n",
      "trial", width, "arm", "samples", "unreach", "within%", "outside", "min yaw", "near-sg",
      "m6 rng", "m6 need", "t6 rng", "t6 need", "m5 rng", "wind", "l1 rng", "l2 rng", "l3 rng",
      "limit hits (segments)");
  const auto deg = [](const json& v) {
    return v.is_null() ? std::string("-") : fmt::format("{:.0f}", v.get<double>() * kDegPerRad);
  };
  const auto mm = [](const json& v) {
    return v.is_null() ? std::string("-") : fmt::format("{:.0f}", v.get<double>() * 1e3);
  };
  for (const json& r : rows) {
    std::string name = r["trial"].get<std::string>();
    if (name.size() > width) name = name.substr(0, width - 3) + "...";
    std::string hits;
    for (const auto& [joint, n] : r["limit_segments_by_joint"].items()) {
      if (n.get<std::int64_t>() == 0) continue;
      hits += fmt::format("{}{} {}", hits.empty() ? "" : ", ", joint, n.get<std::int64_t>());
    }
    if (hits.empty()) hits = "none";
    const json& rg = r["ranges"];
    out += fmt::format(
        "{:<{}} {:<5} {:>8} {:>7} {:>7.1f} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7} "
        "{:>6} {:>6} {:>6} {:>6}  {}\n",
        name, width, r["arm"].get<std::string>(), r["samples"].get<std::int64_t>(),
        r["unreachable_samples"].get<std::int64_t>(), 100.0 * r["reachable_fraction"].get<double>(),
        r["outside_limits_samples"].get<std::int64_t>(), deg(r["min_yaw"]),
        r["singular_samples"].get<std::int64_t>(), deg(rg["m6"]), deg(r["needed_ranges"]["m6"]),
        deg(rg["t6"]), deg(r["needed_ranges"]["t6"]), deg(rg["m5"]),
        r["winding_turns"].get<std::int64_t>(), mm(rg["l1"]), mm(rg["l2"]), mm(rg["l3"]), hits);
  }
  return out;
}

json BuildReport(const ReportSettings& s, const std::vector<json>& trials) {
  json r;
  r["schema"] = kReportSchema;
  r["rtwin"] = "0.1.0";
  r["limits"] = LimitSetWord(s.limits);
  r["geometry"] = GeometryToJson(s.geometry);
  r["joint_limits"] = JointLimitsJson(s.geometry);
  r["options"] = OptionsToJson(s.options);
  r["placement"] = s.placement_source;
  r["shard"] = {{"index", s.shard.index}, {"count", s.shard.count}};
  r["trials_total"] = s.trials_total;
  r["arms"] = AggregateArms(trials, "report");
  r["per_trial"] = PerTrialRows(trials, "report");
  r["trials"] = trials;
  r["units"] = ReportUnits();
  // Values without data are null by intent (Finite()); any other NaN or inf
  // is a defect, never written as null.
  RequireFiniteJson(r, "replay: report.json");
  return r;
}

void WriteJointsCsv(const std::vector<TrialResult>& trials, Arm arm, std::ostream& out) {
  out << "# rtwin replay joints of the " << ArmName(arm)
      << " arm: m, rad; t6 and m6 unwrapped (multi-turn)\n";
  out << "t,status,l1,l2,l3,t1,t2,t3,t4,t5,t6,m4,m5,m6\n";
  for (const TrialResult& t : trials) {
    const TrialArmResult& r = t.arms[static_cast<int>(arm)];
    if (!r.placement.active) continue;
    out << "# trial: " << t.name << '\n';
    const ArmReplay& a = r.replay;
    for (std::size_t i = 0; i < a.t.size(); ++i) {
      const SlaveJoints<double>& q = a.q[i];
      out << Num(a.t[i]) << ',' << StatusWord(a.status[i]);
      for (double x : {q.l[0], q.l[1], q.l[2], q.t[0], q.t[1], q.t[2], q.t[3], q.t[4], q.t[5],
                       q.m4, q.m5, q.m6}) {
        out << ',' << Num(x);
      }
      out << '\n';
    }
  }
}

std::string SummaryTable(const json& report) {
  const json& arms = report["arms"];
  std::string out;
  out += fmt::format("Joint ranges needed by the motion ({} trial(s), {} limits; deg, mm)\n",
                     report["trials"].size(), report["limits"].get<std::string>());
  out += fmt::format("{:<6}{:>10}{:>10}{:>10}{:>11}{:>11}{:>11}{:>11}{:>17}\n", "joint",
                     "left min", "left max", "left rng", "right min", "right max", "right rng",
                     "total rng", "limits");
  // One row's min, max and range per arm and the range over both, from
  // ranges.<joint> or needed_ranges.<joint> of each arm.
  auto range_cells = [&arms](const char* block, const char* joint, double scale) {
    std::string cells;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    int width = 10;
    for (const char* arm : {"left", "right"}) {
      const json& r = arms[arm][block][joint];
      if (r["count"].get<std::int64_t>() == 0) {
        cells += fmt::format("{:>{}}{:>{}}{:>{}}", "-", width, "-", width, "-", width);
      } else {
        const double a = r["min"].get<double>(), b = r["max"].get<double>();
        lo = std::min(lo, a);
        hi = std::max(hi, b);
        cells += fmt::format("{:>{}.0f}{:>{}.0f}{:>{}.0f}", a * scale, width, b * scale, width,
                             (b - a) * scale, width);
      }
      width = 11;
    }
    return cells + (hi >= lo ? fmt::format("{:>11.0f}", (hi - lo) * scale) : fmt::format("{:>11}", "-"));
  };
  const char* order[] = {"m6", "m5", "t6", "l3", "l2", "l1", "m4"};
  for (const char* joint : order) {
    const int j = JointFromName(joint);
    const double scale = IsLengthJoint(j) ? 1e3 : kDegPerRad;
    std::string row = fmt::format("{:<6}", joint) + range_cells("ranges", joint, scale);
    const json& lim = report["joint_limits"][joint];
    row += lim.is_null() ? fmt::format("{:>17}", "none")
                         : fmt::format("{:>17}", fmt::format("[{:.0f}, {:.0f}]",
                                                             lim[0].get<double>() * scale,
                                                             lim[1].get<double>() * scale));
    out += row + "\n";
  }
  // The roll and gross rotation apart from the winding at the singularity.
  for (const char* joint : {"m6", "t6"}) {
    out += fmt::format("{:<6}", std::string(joint) + "*") + range_cells("needed_ranges", joint, kDegPerRad) + "\n";
  }
  out += fmt::format(
      "*: needed apart from the winding at the wrist singularity (whole turns of t6 and m6 "
      "together shed: left {}, right {}; docs/replay.md)\n",
      arms["left"]["winding"]["turns"].get<std::int64_t>(),
      arms["right"]["winding"]["turns"].get<std::int64_t>());
  for (const char* arm : {"left", "right"}) {
    const json& a = arms[arm];
    if (a["trials"].get<int>() == 0) {
      out += fmt::format("{:<6} not replayed (no stream)\n", arm);
      continue;
    }
    out += fmt::format(
        "{:<6} {} samples ({} idle removed): IK solved {:.1f}%, within limits {:.1f}%, "
        "near-singular {:.1f}%; {} violation, {} singular, {} unreachable, {} discontinuity "
        "segment(s)\n",
        arm, a["samples"].get<std::int64_t>(), a["idle_samples"].get<std::int64_t>(),
        100.0 * a["solved_fraction"].get<double>(), 100.0 * a["reachable_fraction"].get<double>(),
        a["samples"].get<std::int64_t>() > 0
            ? 100.0 * a["singular_samples"].get<double>() / a["samples"].get<double>()
            : 0.0,
        a["violations"].size(), a["singular_segments"].size(), a["unreachable_segments"].size(),
        a["discontinuities"].size());
  }
  return out;
}

void WriteReplayOutputs(const json& report, const std::vector<TrialResult>& trials,
                        const std::string& out_dir, const BeforeCommit& before_commit,
                        const Provenance* provenance) {
  OutputFolder folder(out_dir, "rtwin replay", provenance);
  WriteFile(folder.File("report.json"), Dump(report) + "\n");
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    bool any = false;
    for (const TrialResult& t : trials) any |= t.arms[static_cast<int>(arm)].placement.active;
    if (!any) continue;  // the whole folder is replaced: no stale file stays
    std::ostringstream text;
    WriteJointsCsv(trials, arm, text);
    WriteFile(folder.File(fmt::format("joints_{}.csv", ArmName(arm))), text.str());
  }
  if (before_commit) before_commit(folder.temporary_path());
  folder.Commit();
}

namespace {

// Writes the joints files `inputs` (shards in order) into `output` as one:
// the first file's leading comments and header, then every file's rows. A
// file with no header holds no rows and is skipped.
void ConcatenateJoints(const std::vector<std::string>& inputs, const std::string& output) {
  std::ofstream out(output, std::ios::binary | std::ios::trunc);
  std::vector<char> buffer(1 << 20);
  bool header_done = false;
  char last = '\n';
  for (const std::string& path : inputs) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, 0, 0, "cannot open the joints file");
    // The header: the first line that is neither empty nor a comment.
    std::string line;
    std::streamoff rows = -1;
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] != '#' && line != "\r") {
        rows = in.tellg();
        break;
      }
    }
    if (rows < 0) continue;  // comments only
    in.clear();
    in.seekg(header_done ? rows : 0);
    if (!in) throw InputError(path, 0, 0, "cannot seek in the joints file");
    header_done = true;
    while (in) {
      in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
      const std::streamsize n = in.gcount();
      if (n <= 0) break;
      out.write(buffer.data(), n);
      last = buffer[static_cast<std::size_t>(n) - 1];
    }
    if (in.bad()) throw InputError(path, 0, 0, "read error in the joints file");
    if (last != '\n') {
      out.put('\n');
      last = '\n';
    }
  }
  out.close();
  if (!out) throw std::runtime_error(fmt::format("{}: write failed", output));
  if (!header_done) std::remove(output.c_str());  // no rows in any shard: no file, as before
}

}  // namespace

json MergeShards(const std::vector<std::string>& dirs, const std::string& out_dir, const BeforeCommit& before_commit,
                 const Provenance* provenance) {
  if (dirs.empty()) throw std::invalid_argument("replay-merge: give the shard folders");
  struct Input {
    std::string dir, path;
    json report;
  };
  std::vector<Input> inputs;
  for (const std::string& d : dirs) {
    const std::string path = (fs::path(d) / "report.json").string();
    inputs.push_back({d, path, ReadShardReport(path)});
  }
  // One batch: the same settings and shard count, every index once.
  const json& first = inputs.front().report;
  const int count = first["shard"]["count"].get<int>();
  // By index; a map, so that a count of 1e6 in an edited report costs nothing.
  std::map<int, int> owner;
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    const json& r = inputs[k].report;
    for (const char* key : {"limits", "geometry", "options", "placement", "trials_total"}) {
      if (!r.contains(key) || !first.contains(key) || r[key] != first[key]) {
        throw std::invalid_argument(fmt::format(
            "replay-merge: {} has a different '{}' from {}: not shards of one batch",
            inputs[k].dir, key, inputs.front().dir));
      }
    }
    const int n = r["shard"]["count"].get<int>(), i = r["shard"]["index"].get<int>();
    if (n != count) {
      throw std::invalid_argument(fmt::format("replay-merge: {} is shard {}/{}, but {} is of {}",
                                              inputs[k].dir, i, n, inputs.front().dir, count));
    }
    if (owner.count(i)) {
      throw std::invalid_argument(fmt::format("replay-merge: shard {}/{} given twice ({} and {})",
                                              i, n, inputs[owner[i]].dir, inputs[k].dir));
    }
    owner[i] = static_cast<int>(k);
  }
  for (int i = 0; i < count; ++i) {
    if (!owner.count(i)) {
      throw std::invalid_argument(fmt::format("replay-merge: shard {}/{} is missing", i, count));
    }
  }
  std::vector<json> trials;
  for (int i = 0; i < count; ++i) {
    for (const json& t : inputs[owner[i]].report["trials"]) trials.push_back(t);
  }
  const int total = first["trials_total"].get<int>();
  if (static_cast<int>(trials.size()) != total) {
    throw std::invalid_argument(fmt::format("replay-merge: the shards hold {} trials, expected {}",
                                            trials.size(), total));
  }
  json merged = first;
  merged.erase("provenance");  // the shard's: the merge gets its own (src/base/provenance.h)
  merged["shard"] = {{"index", 0}, {"count", 1}, {"merged_from", count}};
  merged["units"] = ReportUnits();
  merged["arms"] = AggregateArms(trials, "replay-merge");
  merged["per_trial"] = PerTrialRows(trials, "replay-merge");
  merged["trials"] = trials;

  // Joints files: concatenated in shard order, one header, streamed from
  // file to file in blocks: a batch's joints run to hundreds of MB, and this
  // merge is the serial part of every sharded run. The two arms' files are
  // independent: one thread each.
  OutputFolder folder(out_dir, "rtwin replay-merge", provenance);
  std::vector<std::pair<std::vector<std::string>, std::string>> arms;  // inputs, output
  for (const char* arm : {"left", "right"}) {
    std::vector<std::string> paths;
    for (int i = 0; i < count; ++i) {
      const fs::path path = fs::path(inputs[owner[i]].dir) / fmt::format("joints_{}.csv", arm);
      if (!fs::exists(path)) continue;
      if (!fs::is_regular_file(path)) {
        throw InputError(path.string(), 0, 0, "is not a regular file, expected a joints file");
      }
      paths.push_back(path.string());
    }
    if (!paths.empty()) arms.emplace_back(paths, folder.File(fmt::format("joints_{}.csv", arm)));
  }
  std::vector<std::future<void>> copies;
  for (std::size_t k = 1; k < arms.size(); ++k) {
    copies.push_back(std::async(std::launch::async, ConcatenateJoints, arms[k].first,
                                arms[k].second));
  }
  if (!arms.empty()) ConcatenateJoints(arms[0].first, arms[0].second);
  for (std::future<void>& c : copies) c.get();
  RequireFiniteJson(merged, "replay-merge: report.json");
  WriteFile(folder.File("report.json"), Dump(merged) + "\n");
  if (before_commit) before_commit(folder.temporary_path());
  folder.Commit();
  return merged;
}

std::vector<ReplayJointsSample> ReadReplayJoints(const std::string& path) {
  const CsvTable table = ReadCsv(path);
  const char* names[] = {"t",  "status", "l1", "l2", "l3", "t1", "t2",
                         "t3", "t4",     "t5", "t6", "m4", "m5", "m6"};
  int col[14];
  for (int k = 0; k < 14; ++k) col[k] = table.RequireColumn(names[k]);
  std::vector<ReplayJointsSample> out;
  std::size_t next_comment = 0;
  std::string trial;
  for (const CsvRow& row : table.rows) {
    bool new_trial = false;
    for (; next_comment < table.comments.size() && table.comments[next_comment].first < row.line;
         ++next_comment) {
      const std::string& c = table.comments[next_comment].second;
      if (c.rfind(" trial: ", 0) == 0) {
        trial = c.substr(8);
        new_trial = true;
      }
    }
    ReplayJointsSample s;
    s.trial = trial;
    s.t = table.Number(row, col[0]);
    s.status = row.fields[col[1]];
    if (!new_trial && !out.empty() && !(s.t > out.back().t)) {
      table.Fail(row, col[0], fmt::format("time {} s does not increase", s.t));
    }
    // "nan": no solution at this sample (WriteJointsCsv's Num).
    const auto num = [&](int k) {
      return row.fields[col[k]] == "nan" ? std::nan("") : table.Number(row, col[k]);
    };
    for (int i = 0; i < 3; ++i) s.q.l[i] = num(2 + i);
    for (int i = 0; i < 6; ++i) s.q.t[i] = num(5 + i);
    s.q.m4 = num(11);
    s.q.m5 = num(12);
    s.q.m6 = num(13);
    out.push_back(s);
  }
  if (out.empty()) throw InputError(path, 0, 0, "no samples");
  return out;
}

}  // namespace rtw::replay
