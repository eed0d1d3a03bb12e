#include "replay/report.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "src/csv.h"
#include "src/geometry_io.h"

namespace rtw::replay {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kDeg = 180.0 / kPi;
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

std::string Num(double x) { return std::isfinite(x) ? fmt::format("{:.9g}", x) : "nan"; }

json ReadJsonFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot open (is it a replay output folder?)");
  try {
    return json::parse(in);
  } catch (const json::parse_error& e) {
    throw std::invalid_argument(fmt::format("{}: invalid JSON: {}", path, e.what()));
  }
}

}  // namespace

std::pair<int, int> Shard::Slice(int total) const {
  const auto at = [&](int k) {
    return static_cast<int>(static_cast<long long>(total) * k / count);
  };
  return {at(index), at(index + 1)};
}

Shard ParseShard(const std::string& text) {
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
        fmt::format("--shard '{}': expected I/N with integers 0 <= I < N", text));
  }
  if (s.count < 1 || s.index < 0 || s.index >= s.count) {
    throw std::invalid_argument(
        fmt::format("--shard '{}': expected I/N with 0 <= I < N (shards count from 0)", text));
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
  json arms = json::object();
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const TrialArmResult& r = t.arms[static_cast<int>(arm)];
    json a;
    if (r.placement.active) {
      a = ToJson(r.replay.stats);
      a["placement"] = ResolvedToJson(r.placement);
      a["turns"] = {{"t6", r.replay.t6_turns}, {"m6", r.replay.m6_turns}};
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
      const std::string where = fmt::format("{}: trial '{}' arm {}", source,
                                            t.value("name", std::string("?")), ArmName(arm));
      if (!t.contains("arms") || !t["arms"].contains(ArmName(arm))) {
        throw std::invalid_argument(where + ": missing");
      }
      const json& a = t["arms"][ArmName(arm)];
      if (!a.value("active", false)) continue;
      ++active;
      stats.Merge(ArmStatsFromJson(a, where));
      for (const char* name : kSegmentLists) {
        if (!a.contains(name)) continue;
        for (const json& s : a[name]) {
          Segment seg = SegmentFromJson(s, where);
          seg.trial = t.value("name", std::string());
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
  r["trials"] = trials;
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
  const char* order[] = {"m6", "m5", "t6", "l3", "l2", "l1", "m4"};
  for (const char* joint : order) {
    const int j = JointFromName(joint);
    const double scale = IsLengthJoint(j) ? 1e3 : kDeg;
    std::string row = fmt::format("{:<6}", joint);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    int width = 10;
    for (const char* arm : {"left", "right"}) {
      const json& r = arms[arm]["ranges"][joint];
      if (r["count"].get<std::int64_t>() == 0) {
        row += fmt::format("{:>{}}{:>{}}{:>{}}", "-", width, "-", width, "-", width);
      } else {
        const double a = r["min"].get<double>(), b = r["max"].get<double>();
        lo = std::min(lo, a);
        hi = std::max(hi, b);
        row += fmt::format("{:>{}.0f}{:>{}.0f}{:>{}.0f}", a * scale, width, b * scale, width,
                           (b - a) * scale, width);
      }
      width = 11;
    }
    row += hi >= lo ? fmt::format("{:>11.0f}", (hi - lo) * scale) : fmt::format("{:>11}", "-");
    const json& lim = report["joint_limits"][joint];
    row += lim.is_null() ? fmt::format("{:>17}", "none")
                         : fmt::format("{:>17}", fmt::format("[{:.0f}, {:.0f}]",
                                                             lim[0].get<double>() * scale,
                                                             lim[1].get<double>() * scale));
    out += row + "\n";
  }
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
                        const std::string& out_dir) {
  fs::create_directories(out_dir);
  {
    AtomicFile f((fs::path(out_dir) / "report.json").string());
    f.stream() << report.dump(1) << '\n';
    f.Commit();
  }
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    bool any = false;
    for (const TrialResult& t : trials) any |= t.arms[static_cast<int>(arm)].placement.active;
    const std::string path =
        (fs::path(out_dir) / fmt::format("joints_{}.csv", ArmName(arm))).string();
    if (!any) {
      fs::remove(path);  // a stale file from an earlier run would mislead
      continue;
    }
    AtomicFile f(path);
    WriteJointsCsv(trials, arm, f.stream());
    f.Commit();
  }
}

json MergeShards(const std::vector<std::string>& dirs, const std::string& out_dir) {
  if (dirs.empty()) throw std::invalid_argument("replay-merge: give the shard folders");
  struct Input {
    std::string dir;
    json report;
  };
  std::vector<Input> inputs;
  for (const std::string& d : dirs) {
    const std::string path = (fs::path(d) / "report.json").string();
    json r = ReadJsonFile(path);
    if (!r.is_object() || r.value("schema", std::string()) != kReportSchema) {
      throw std::invalid_argument(
          fmt::format("{}: not an rtwin replay report (schema '{}')", path, kReportSchema));
    }
    inputs.push_back({d, std::move(r)});
  }
  // One batch: the same settings and shard count, every index once.
  const json& first = inputs.front().report;
  const int count = first["shard"]["count"].get<int>();
  std::vector<int> owner(count, -1);
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    const json& r = inputs[k].report;
    for (const char* key : {"limits", "geometry", "options", "placement", "trials_total"}) {
      if (r[key] != first[key]) {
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
    if (owner[i] >= 0) {
      throw std::invalid_argument(fmt::format("replay-merge: shard {}/{} given twice ({} and {})",
                                              i, n, inputs[owner[i]].dir, inputs[k].dir));
    }
    owner[i] = static_cast<int>(k);
  }
  for (int i = 0; i < count; ++i) {
    if (owner[i] < 0) {
      throw std::invalid_argument(fmt::format("replay-merge: shard {}/{} is missing", i, count));
    }
  }
  std::vector<json> trials;
  for (int i = 0; i < count; ++i) {
    for (const json& t : inputs[owner[i]].report["trials"]) trials.push_back(t);
  }
  if (static_cast<int>(trials.size()) != first["trials_total"].get<int>()) {
    throw std::invalid_argument(fmt::format("replay-merge: the shards hold {} trials, expected {}",
                                            trials.size(), first["trials_total"].get<int>()));
  }
  json merged = first;
  merged["shard"] = {{"index", 0}, {"count", 1}, {"merged_from", count}};
  merged["arms"] = AggregateArms(trials, "replay-merge");
  merged["trials"] = trials;

  // Joints files: concatenated in shard order, one header.
  std::map<std::string, std::string> joints;
  for (const char* arm : {"left", "right"}) {
    std::string text;
    bool header_done = false;
    for (int i = 0; i < count; ++i) {
      const fs::path path = fs::path(inputs[owner[i]].dir) / fmt::format("joints_{}.csv", arm);
      std::ifstream in(path);
      if (!in) continue;
      std::string line;
      bool in_body = false;
      while (std::getline(in, line)) {
        if (!in_body && !line.empty() && line[0] != '#') {  // the header
          in_body = true;
          if (header_done) continue;
          header_done = true;
        } else if (!in_body && header_done) {
          continue;  // the shard's leading comments
        }
        text += line + '\n';
      }
    }
    if (header_done) joints[arm] = text;
  }
  fs::create_directories(out_dir);
  for (const auto& [arm, text] : joints) {
    AtomicFile f((fs::path(out_dir) / fmt::format("joints_{}.csv", arm)).string());
    f.stream() << text;
    f.Commit();
  }
  AtomicFile f((fs::path(out_dir) / "report.json").string());
  f.stream() << merged.dump(1) << '\n';
  f.Commit();
  return merged;
}

}  // namespace rtw::replay
