// The palpation experiment's commands as library calls (palpation_run.h).
#include "rtwin/experiments/palpation_run.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <tuple>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "rtwin/src/base/cpu_clock.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/json_file.h"
#include "rtwin/src/base/parallel.h"
#include "rtwin/teleop/design.h"
#include "rtwin/teleop/model.h"
#include "rtwin/teleop/two_port.h"

namespace rtw::experiments {
namespace {

constexpr int kDepths[] = {8, 10, 12, 14};

}  // namespace

teleop::ControllerKind ParseControllerOption(const std::string& s, const char* option) {
  const auto k = teleop::ParseController(s);
  if (!k) throw std::invalid_argument(fmt::format("{}: unknown controller '{}' (perr, kff, pff, probe)", option, s));
  return *k;
}

int ParseSampleDepth(const std::string& s, const char* option) {
  for (int d : kDepths) {
    if (s == std::to_string(d)) return d;
  }
  throw std::invalid_argument(fmt::format("{}: unknown sample '{}' (8, 10, 12, 14: rod depth in mm)", option, s));
}

// Gains of `kind` from a design.json of `rtwin teleop design` (designs.<arch>)
// or one design object (with "arch"). A file without the controller's
// architecture is an input error.
teleop::Gains LoadPalpationGains(const std::string& path, teleop::ControllerKind kind) {
  const std::string name = teleop::ControllerName(kind);
  const nlohmann::json j = ReadJsonFile(path, "gains");
  if (!j.is_object()) throw InputError(path, 0, 0, "a gains file is a JSON object (the design.json of `rtwin teleop design`)");
  const nlohmann::json* d = nullptr;
  std::string field;
  if (j.contains("designs")) {
    const nlohmann::json& ds = j["designs"];
    if (!ds.is_object()) throw InputError(path, 0, 0, "field 'designs': must be an object");
    if (!ds.contains(name)) {
      std::string have;
      for (auto it = ds.begin(); it != ds.end(); ++it) have += (have.empty() ? "" : ", ") + it.key();
      throw InputError(path, 0, 0,
                       fmt::format("field 'designs': no '{}' design (the file holds: {}): gains of the wrong "
                                   "architecture for the controller {}",
                                   name, have.empty() ? "none" : have, name));
    }
    d = &ds[name];
    field = "designs." + name;
  } else {
    d = &j;
  }
  if (!d->is_object()) throw InputError(path, 0, 0, fmt::format("field '{}': must be an object", field));
  if (d->contains("arch")) {
    const auto& a = (*d)["arch"];
    if (!a.is_string() || a.get<std::string>() != name) {
      throw InputError(path, 0, 0,
                       fmt::format("field '{}': architecture {} does not match the controller {}",
                                   JsonFieldPath(field, "arch"), JsonPreview(a), name));
    }
  } else if (field.empty()) {
    throw InputError(path, 0, 0, "field 'arch': missing (or give the design.json with 'designs')");
  }
  // "units": "SI" (design.json since the SI change, on the design object or
  // the file); none or "N, mm, s": the thesis's N/mm, N s/mm of earlier files.
  double per_length = teleop::kMm;
  for (const auto& [obj, at] : {std::pair{d, field}, std::pair{&j, std::string()}}) {
    if (!obj->contains("units")) continue;
    const auto& u = (*obj)["units"];
    if (!u.is_string() || (u.get<std::string>() != "SI" && u.get<std::string>() != "N, mm, s")) {
      throw InputError(path, 0, 0,
                       fmt::format("field '{}': must be \"SI\" or \"N, mm, s\" (got {})", JsonFieldPath(at, "units"),
                                   JsonPreview(u)));
    }
    per_length = u.get<std::string>() == "SI" ? 1.0 : teleop::kMm;
    break;
  }
  const std::string gf = JsonFieldPath(field, "gains");
  const nlohmann::json& g = JsonMember(*d, "gains", path, field);
  teleop::Gains out;
  out.kp = JsonNumber(JsonMember(g, "kp", path, gf), path, JsonFieldPath(gf, "kp"));
  out.kd = JsonNumber(JsonMember(g, "kd", path, gf), path, JsonFieldPath(gf, "kd"));
  out.kf = JsonNumber(JsonMember(g, "kf", path, gf), path, JsonFieldPath(gf, "kf"));
  out.alpha = kind == teleop::ControllerKind::kKff ? 1.0 : 0.0;
  if (d->contains("alpha")) {
    out.alpha = JsonNumber((*d)["alpha"], path, JsonFieldPath(field, "alpha"));
  } else if (kind == teleop::ControllerKind::kPff) {
    throw InputError(path, 0, 0, fmt::format("field '{}': missing", JsonFieldPath(field, "alpha")));
  }
  if ((kind == teleop::ControllerKind::kPerr && out.alpha != 0.0) || (kind == teleop::ControllerKind::kKff && out.alpha != 1.0) ||
      (kind == teleop::ControllerKind::kPff && !(out.alpha > 0.0 && out.alpha < 1.0))) {
    throw InputError(path, 0, 0,
                     fmt::format("field '{}': alpha {} is not a {} design", JsonFieldPath(field, "alpha"), out.alpha, name));
  }
  try {
    teleop::ValidateGains(out);
  } catch (const std::invalid_argument& e) {
    throw InputError(path, 0, 0, fmt::format("field '{}': {}", gf, e.what()));
  }
  out.kp *= per_length;  // to SI
  out.kd *= per_length;
  // The bound of `teleop evaluate --kp/--kd/--kf`: a gain beyond it is a
  // typo (1e308 ran, and diverged at once), not a design.
  constexpr double kMaxGain = 1e9;
  for (const auto& [v, name] : {std::pair{out.kp, "kp"}, std::pair{out.kd, "kd"}, std::pair{out.kf, "kf"}}) {
    if (v > kMaxGain) {
      throw InputError(path, 0, 0,
                       fmt::format("field '{}': {} (SI) is beyond {:g}", JsonFieldPath(gf, name), v, kMaxGain));
    }
  }
  return out;
}

// The design tools' optimum for the controller's architecture (P+FF at
// alpha 0.5, the design default).
teleop::Gains DesignedPalpationGains(teleop::ControllerKind kind) {
  if (kind == teleop::ControllerKind::kProbe) return {};
  // Deterministic and about 0.5 s each: kept for the process (a batch
  // worker prepares a study per task).
  static std::mutex mutex;
  static std::map<teleop::ControllerKind, teleop::Gains> designed;
  std::lock_guard<std::mutex> lock(mutex);
  if (const auto it = designed.find(kind); it != designed.end()) return it->second;
  const teleop::Model m = teleop::PhantomModel();
  const teleop::DesignResult r = teleop::Design(m, teleop::ControllerArchitecture(kind), 0.5);
  designed.emplace(kind, r.gains);
  return r.gains;
}

nlohmann::json PalpationGainsJson(teleop::ControllerKind kind, const teleop::Gains& g) {
  if (kind == teleop::ControllerKind::kProbe) return nullptr;
  return {{"kp_N_per_mm", g.kp / teleop::kMm}, {"kd_N_s_per_mm", g.kd / teleop::kMm}, {"kf", g.kf}, {"alpha", g.alpha}};
}

void CheckPalpationCommon(const PalpationCommonOptions& c) {
  auto finite_nonneg = [](double v, const char* field) {
    if (!std::isfinite(v) || v < 0.0) throw OptionError(field, fmt::format("must be a number >= 0 (got {})", v));
  };
  finite_nonneg(c.delay_ms, "delay_ms");
  finite_nonneg(c.jitter_ms, "jitter_ms");
  if (c.delay_ms > 1000.0) throw OptionError("delay_ms", "must be <= 1000");
  // As the delay: the channel keeps and scans every packet in flight, (delay +
  // jitter) x the loop rate of them.
  if (c.jitter_ms > 1000.0) throw OptionError("jitter_ms", "must be <= 1000");
  if (!std::isfinite(c.loss) || c.loss < 0.0 || c.loss >= 1.0) {
    throw OptionError("loss", fmt::format("must be in [0, 1) (got {})", c.loss));
  }
  if (!std::isfinite(c.k_hop) || c.k_hop < 0.2 || c.k_hop > 2.0) {
    throw OptionError("k_hop", fmt::format("must be in [0.2, 2] N/mm, the operator set of 4.49 (got {})", c.k_hop));
  }
  if (!std::isfinite(c.target_force) || c.target_force <= 0.0 || c.target_force > 5.0) {
    throw OptionError("target_force", fmt::format("must be in (0, 5] N (got {})", c.target_force));
  }
  if (!std::isfinite(c.weber) || c.weber < 0.0 || c.weber > 2.0) {
    throw OptionError("weber", fmt::format("must be in [0, 2] (got {})", c.weber));
  }
  if (!std::isfinite(c.duration) || c.duration < 1.0 || c.duration > 60.0) {
    throw OptionError("duration", fmt::format("must be in [1, 60] s (got {})", c.duration));
  }
  if (!std::isfinite(c.scale) || c.scale < 0.1 || c.scale > 10.0) {
    throw OptionError("scale", fmt::format("must be in [0.1, 10] (got {})", c.scale));
  }
}

TrialOptions MakePalpationTrialOptions(const PalpationCommonOptions& c, teleop::ControllerKind kind, const teleop::Gains& g,
                                      std::uint64_t seed) {
  TrialOptions o;
  o.controller = kind;
  o.gains = g;
  o.seed = seed;
  o.scale = c.scale;
  o.bilateral.channel = {c.delay_ms * 1e-3, c.jitter_ms * 1e-3, c.loss};
  o.bilateral.k_hop = c.k_hop * teleop::kMm;  // N/mm -> N/m
  o.op.k_hop = c.k_hop * teleop::kMm;
  o.op.target_force = c.target_force;
  o.observer.weber = c.weber;
  const double f = c.duration / o.op.duration;
  o.op.t_free *= f;
  o.op.t_scan *= f;
  o.op.t_lift *= f;
  o.op.duration = c.duration;
  return o;
}

void WriteTrialCsv(const std::string& path, const PalpationTrialResult& r, const std::string& what) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  f << "# rtwin teleop run: " << what << "\n"
    << "# units: t s; positions m (world frame W, z up): master = master position mapped to the slave "
       "(clutch and scaling), command = probe-tip command, tip = measured probe tip; forces N (world axes): "
       "hand = F_h on the master (the hand's push is -hand_z), env = F_e on the probe (MuJoCo force sensor), "
       "sensed = the sensor model's reading; contact 0/1\n";
  f << "t,phase,master_x,master_y,master_z,command_x,command_y,command_z,tip_x,tip_y,tip_z,hand_fx,hand_fy,hand_fz,"
       "env_fx,env_fy,env_fz,sensed_fx,sensed_fy,sensed_fz,contact\n";
  for (const auto& s : r.samples) {
    f << fmt::format("{:.4f},{},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.7g},{:.6g},{:.6g},{:.6g},"
                     "{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{}\n",
                     s.t, teleop::PhaseName(s.phase), s.master.x(), s.master.y(), s.master.z(), s.command.x(),
                     s.command.y(), s.command.z(), s.tip.x(), s.tip.y(), s.tip.z(), s.hand_force.x(),
                     s.hand_force.y(), s.hand_force.z(), s.env_force.x(), s.env_force.y(), s.env_force.z(),
                     s.sensed_force.x(), s.sensed_force.y(), s.sensed_force.z(), s.contact ? 1 : 0);
  }
  if (!f.good()) throw std::runtime_error("cannot write " + path);
}

const char* PalpationTaskName(PalpationTask t) { return t == PalpationTask::kTap ? "tap" : "scan"; }

PalpationTask ParsePalpationTask(const std::string& s, const char* option) {
  if (s == "scan") return PalpationTask::kScan;
  if (s == "tap") return PalpationTask::kTap;
  throw std::invalid_argument(fmt::format("{}: unknown task '{}' (scan, tap)", option, s));
}

const SubjectProfile& Subject(int index) {
  // s1 the nominal operator of the experiment; s2 firm, fast and precise;
  // s3 light, slow, deep palpation and a coarser Weber fraction.
  static constexpr SubjectProfile kSubjects[kSubjectCount] = {
      {"s1", 1.0, 1.0, 1.0, 1.0, 1.0, 0.045},
      {"s2", 1.5, 0.8, 1.5, 0.65, 1.7, 0.048},
      {"s3", 0.7, 1.3, 0.75, 1.4, 0.7, 0.042},
  };
  if (index < 0 || index >= kSubjectCount) throw std::out_of_range("Subject: index out of range");
  return kSubjects[index];
}

TrialOptions MakeSubjectTrialOptions(const PalpationCommonOptions& c, teleop::ControllerKind kind,
                                     const teleop::Gains& g, std::uint64_t seed, int subject, PalpationTask task) {
  const SubjectProfile& p = Subject(subject);
  PalpationCommonOptions cs = c;
  cs.target_force = c.target_force * p.force_factor;
  cs.weber = c.weber * p.weber_factor;
  TrialOptions o = MakePalpationTrialOptions(cs, kind, g, seed);
  o.op.palpation_hz *= p.palpation_rate_factor;
  o.op.palpation_amplitude *= p.palpation_amplitude_factor;
  o.op.tremor_amplitude *= p.tremor_factor;
  o.scan_half_length = p.scan_half_length;
  if (task == PalpationTask::kTap) {
    o.op.palpation_hz = 20.0;
    o.op.palpation_amplitude = 0.0003 * p.palpation_amplitude_factor;
  }
  return o;
}

std::uint64_t CompareTrialSeed(std::uint64_t base, int subject, int depth, int trial) {
  std::uint64_t z = base * 0x100000001b3ULL + static_cast<std::uint64_t>(subject) * 1000003ULL +
                    static_cast<std::uint64_t>(depth) * 10007ULL + static_cast<std::uint64_t>(trial) + 1;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::vector<std::string> SplitWordList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    out.push_back(item);
  }
  return out;
}

std::vector<teleop::ControllerKind> ParseControllerList(const std::vector<std::string>& words, const char* option) {
  std::vector<teleop::ControllerKind> out;
  for (const auto& s : words) {
    const teleop::ControllerKind k = ParseControllerOption(s, option);
    if (std::find(out.begin(), out.end(), k) != out.end()) {
      throw std::invalid_argument(fmt::format("{}: '{}' given twice", option, s));
    }
    out.push_back(k);
  }
  if (out.empty()) throw std::invalid_argument(fmt::format("{}: empty", option));
  return out;
}

std::vector<int> ParseSampleList(const std::vector<std::string>& words, const char* option) {
  std::vector<int> out;
  for (const auto& s : words) {
    const int d = ParseSampleDepth(s, option);
    if (std::find(out.begin(), out.end(), d) != out.end()) {
      throw std::invalid_argument(fmt::format("{}: '{}' given twice", option, s));
    }
    out.push_back(d);
  }
  if (out.empty()) throw std::invalid_argument(fmt::format("{}: empty", option));
  return out;
}

// ---- run ---------------------------------------------------------------
TeleopRun PrepareTeleopRun(const TeleopRunOptions& o) {
  TeleopRun run;
  run.kind = o.controller;
  run.depth = o.sample_depth_mm;
  CheckPalpationCommon(o.common);
  if (!o.gains.empty() && run.kind == teleop::ControllerKind::kProbe) {
    throw OptionError("gains", "the probe controller has no gains");
  }
  run.gains = !o.gains.empty() ? LoadPalpationGains(o.gains, run.kind) : DesignedPalpationGains(run.kind);
  run.scene_path = twin::PalpationScenePath(o.mjcf_dir, run.depth).string();
  run.scene = std::make_unique<twin::PalpationScene>(twin::LoadPalpationScene(run.scene_path));
  run.trial = MakePalpationTrialOptions(o.common, run.kind, run.gains, o.common.seed);
  return run;
}

std::string TeleopRunDescription(const TeleopRunOptions& o, const TeleopRun& run) {
  return fmt::format("controller {}, sample {} mm, seed {}", teleop::ControllerName(run.kind), run.depth, o.common.seed);
}

nlohmann::json TeleopRunReport(const TeleopRunOptions& o, const TeleopRun& run, const PalpationTrialResult& r) {
  nlohmann::json j = MetricsJson(r.metrics);
  j["controller"] = teleop::ControllerName(run.kind);
  j["sample_depth_mm"] = run.depth;
  j["scene"] = run.scene_path;
  j["gains"] = PalpationGainsJson(run.kind, run.gains);
  j["gains_source"] = o.gains.empty() ? "rtwin teleop design (optimum)" : o.gains;
  j["seed"] = o.common.seed;
  j["channel"] = {{"delay_ms", o.common.delay_ms}, {"jitter_ms", o.common.jitter_ms}, {"loss", o.common.loss}};
  j["wall_s"] = r.wall_seconds;
  j["cpu_s"] = r.cpu_seconds;
  j["real_time_factor"] = r.metrics.simulated / std::max(1e-9, r.wall_seconds);
  nlohmann::json units = MetricsUnitsJson();
  units.update(nlohmann::json{
      {"gains.kf", "1"}, {"gains.alpha", "1"}, {"channel.loss", "1"}, {"real_time_factor", "1"}});
  j["units"] = units;
  RequireFiniteJson(j, "teleop run: report.json");
  return j;
}

// ---- compare -----------------------------------------------------------
void CheckTeleopCompareOptions(const TeleopCompareOptions& o) {
  const auto& kinds = o.controllers;
  const auto& depths = o.sample_depths_mm;
  for (std::size_t i = 0; i < kinds.size(); ++i) {
    if (std::find(kinds.begin(), kinds.begin() + i, kinds[i]) != kinds.begin() + i) {
      throw OptionError("controllers", fmt::format("{} given twice", teleop::ControllerName(kinds[i])));
    }
  }
  for (std::size_t i = 0; i < depths.size(); ++i) {
    if (std::find(depths.begin(), depths.begin() + i, depths[i]) != depths.begin() + i) {
      throw OptionError("sample_depths_mm", fmt::format("{} given twice", depths[i]));
    }
  }
  if (kinds.empty()) throw OptionError("controllers", "empty");
  if (depths.empty()) throw OptionError("sample_depths_mm", "empty");
  if (o.trials < 1 || o.trials > 1000) throw OptionError("trials", "must be in [1, 1000]");
  if (o.jobs < 0 || o.jobs > 256) throw OptionError("jobs", "must be in [0, 256] (0: all cores)");
  if (o.subjects < 1 || o.subjects > kSubjectCount) {
    throw OptionError("subjects", fmt::format("must be in [1, {}]", kSubjectCount));
  }
  if (!std::isfinite(o.position_weber) || o.position_weber < 0.01 || o.position_weber > 2.0) {
    throw OptionError("position_weber", fmt::format("must be in [0.01, 2] (got {})", o.position_weber));
  }
  if (!std::isfinite(o.ideal_force_sd) || o.ideal_force_sd < 0.01 || o.ideal_force_sd > 10.0) {
    throw OptionError("ideal_noise", fmt::format("must be in [0.01, 10] N (got {})", o.ideal_force_sd));
  }
  CheckPalpationCommon(o.common);
}

TeleopCompare PrepareTeleopCompare(const TeleopCompareOptions& o) {
  CheckTeleopCompareOptions(o);
  TeleopCompare c;
  c.options = o;
  c.kinds = o.controllers;
  c.depths = o.sample_depths_mm;
  for (int d : c.depths) {
    c.scene_paths[d] = twin::PalpationScenePath(o.mjcf_dir, d).string();
    c.scenes[d] = std::make_unique<twin::PalpationScene>(twin::LoadPalpationScene(c.scene_paths[d]));
  }
  for (teleop::ControllerKind k : c.kinds) c.gains.push_back(DesignedPalpationGains(k));
  c.threads = o.jobs > 0 ? o.jobs : HardwareJobs();
  return c;
}

namespace {

// A run of the study: controller index, subject index, depth, trial.
struct CompareJob {
  int c, subject, d, trial;
  std::uint64_t seed;
};

// The study's runs in the report's order: run (subject, depth, trial)
// outermost, the controllers innermost (the paired runs of one seed finish
// together).
std::vector<CompareJob> CompareJobs(const TeleopCompare& c) {
  std::vector<CompareJob> jobs;
  for (int s = 0; s < c.options.subjects; ++s) {
    for (int d : c.depths) {
      for (int t = 0; t < c.options.trials; ++t) {
        for (std::size_t k = 0; k < c.kinds.size(); ++k) {
          jobs.push_back({static_cast<int>(k), s, d, t, CompareTrialSeed(c.options.common.seed, s, d, t)});
        }
      }
    }
  }
  return jobs;
}

nlohmann::json NumJson(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }
double JsonNum(const nlohmann::json& v) { return v.is_number() ? v.get<double>() : NAN; }

template <typename T>
bool Has(const std::vector<T>& v, const T& x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

std::string RunName(const TeleopCompare& c, int k, int subject, int d, int trial) {
  return fmt::format("run ({}, {}, {} mm, trial {})", teleop::ControllerName(c.kinds[k]),
                     subject >= 0 && subject < kSubjectCount ? Subject(subject).name : std::to_string(subject), d,
                     trial);
}

}  // namespace

void CheckTeleopCompareSubset(const TeleopCompareOptions& o, const TeleopCompareSubset& s) {
  auto check = [](const auto& items, const char* field, auto in_study, auto show) {
    for (std::size_t i = 0; i < items.size(); ++i) {
      if (!in_study(items[i])) throw OptionError(field, fmt::format("{} is not in the study", show(items[i])));
      if (std::find(items.begin(), items.begin() + i, items[i]) != items.begin() + i) {
        throw OptionError(field, fmt::format("{} given twice", show(items[i])));
      }
    }
  };
  auto number = [](int v) { return std::to_string(v); };
  check(s.subjects, "subset.subjects", [&](int v) { return v >= 0 && v < o.subjects; },
        [](int v) { return v >= 0 && v < kSubjectCount ? std::string(Subject(v).name) : std::to_string(v); });
  check(s.sample_depths_mm, "subset.sample_depths_mm", [&](int v) { return Has(o.sample_depths_mm, v); }, number);
  check(s.trials, "subset.trials", [&](int v) { return v >= 0 && v < o.trials; }, number);
  check(s.controllers, "subset.controllers", [&](teleop::ControllerKind k) { return Has(o.controllers, k); },
        [](teleop::ControllerKind k) { return std::string(teleop::ControllerName(k)); });
}

nlohmann::json RunTeleopCompareSubset(const TeleopCompare& c, const TeleopCompareSubset& s,
                                      std::atomic<std::int64_t>* progress) {
  CheckTeleopCompareSubset(c.options, s);
  const TeleopCompareOptions& a = c.options;
  std::vector<CompareJob> jobs;
  for (const CompareJob& jb : CompareJobs(c)) {
    if ((s.subjects.empty() || Has(s.subjects, jb.subject)) &&
        (s.sample_depths_mm.empty() || Has(s.sample_depths_mm, jb.d)) &&
        (s.trials.empty() || Has(s.trials, jb.trial)) &&
        (s.controllers.empty() || Has(s.controllers, c.kinds[jb.c]))) {
      jobs.push_back(jb);
    }
  }
  std::vector<PalpationTrialResult> results(jobs.size());
  const auto w0 = std::chrono::steady_clock::now();
  const double c0 = ProcessCpuSeconds();
  try {
    ParallelForEach(static_cast<std::int64_t>(jobs.size()), c.threads, [&](int /*worker*/, std::int64_t i) {
      const CompareJob& jb = jobs[i];
      TrialOptions o = MakeSubjectTrialOptions(a.common, c.kinds[jb.c], c.gains[jb.c], jb.seed, jb.subject, a.task);
      o.position_weber = a.position_weber;
      o.ideal_force_sd = a.ideal_force_sd;
      results[i] = RunPalpationTrial(*c.scenes.at(jb.d), teleop::PhantomModel(), o, false);
      if (progress != nullptr) progress->fetch_add(1);
    });
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("teleop compare: a trial failed: ") + e.what());
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  const double cpu = ProcessCpuSeconds() - c0;

  const teleop::Model model = teleop::PhantomModel();
  std::vector<std::optional<teleop::HybridParameters>> hybrid(c.kinds.size());
  for (std::size_t k = 0; k < c.kinds.size(); ++k) {
    if (c.kinds[k] != teleop::ControllerKind::kProbe) hybrid[k] = teleop::ComputeHybrid(model, c.gains[k]);
  }
  nlohmann::json runs = nlohmann::json::array();
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const CompareJob& jb = jobs[i];
    const auto& m = results[i].metrics;
    const bool probe = c.kinds[jb.c] == teleop::ControllerKind::kProbe;
    // The rod half and the away half (index 1 is the + half).
    const int rod = m.rod_side > 0 ? 1 : 0, away = 1 - rod;
    const double felt_contrast = m.felt_stiffness[rod] / m.felt_stiffness[away];
    const double true_contrast = m.true_stiffness[rod] / m.true_stiffness[away];
    // Z_t(0) of the two-port at the environment the probe met (its true
    // secant stiffness); the probe feels Z_e itself.
    auto zt0 = [&](double ke) -> double {
      if (!std::isfinite(ke)) return NAN;
      if (probe) return ke;
      return teleop::TransmittedImpedance(*hybrid[jb.c], ke, 0.0).real();
    };
    nlohmann::json r = MetricsJson(m);
    r["subject"] = Subject(jb.subject).name;
    r["sample_depth_mm"] = jb.d;
    r["trial"] = jb.trial;
    r["seed"] = jb.seed;
    r["contrast"] = {{"felt", NumJson(felt_contrast)}, {"true", NumJson(true_contrast)}};
    r["transmitted_N_per_mm"] = {
        {"felt",
         {{"rod", NumJson(m.felt_stiffness[rod] / teleop::kMm)}, {"away", NumJson(m.felt_stiffness[away] / teleop::kMm)}}},
        {"two_port_Zt0",
         {{"rod", NumJson(zt0(m.true_stiffness[rod]) / teleop::kMm)},
          {"away", NumJson(zt0(m.true_stiffness[away]) / teleop::kMm)}}}};
    r["wall_s"] = results[i].wall_seconds;
    r["cpu_s"] = results[i].cpu_seconds;
    nlohmann::json expected = nlohmann::json::array();
    for (int o = 0; o < kObserverCount; ++o) expected.push_back(NumJson(m.observers[o].expected_correct));
    // What the report's means are made of, unrounded (SI, fractions).
    nlohmann::json values = {{"correct", m.correct},
                             {"stable", m.stable()},
                             {"expected_correct", expected},
                             {"free_rms_m", NumJson(m.free_rms_m)},
                             {"force_rms_error_N", NumJson(m.force_rms_error)},
                             {"force_ratio", NumJson(m.force_ratio)},
                             {"oscillation_energy_m2_per_s", NumJson(m.oscillation_energy)},
                             {"felt_contrast", NumJson(felt_contrast)}};
    runs.push_back({{"controller", teleop::ControllerName(c.kinds[jb.c])},
                    {"subject", jb.subject},
                    {"sample_depth_mm", jb.d},
                    {"trial", jb.trial},
                    {"seed", jb.seed},
                    {"report", std::move(r)},
                    {"values", std::move(values)}});
  }
  return {{"kind", "teleop-compare-part"}, {"runs", std::move(runs)}, {"wall_s", wall}, {"cpu_s", cpu}};
}

nlohmann::json RunTeleopCompare(const TeleopCompare& c, std::atomic<std::int64_t>* progress) {
  nlohmann::json part = RunTeleopCompareSubset(c, {}, progress);
  const double wall = part["wall_s"].get<double>(), cpu = part["cpu_s"].get<double>();
  return MergeTeleopCompare(c, {std::move(part)}, wall, cpu);
}

namespace {
// The "units" map of the report's fields whose names give none (docs/formats.md,
// "Units"): each run's as teleop run's, the controllers' means and counts, the
// channel, observer and subjects' factors. The "statistics" block has its own.
nlohmann::json TeleopCompareUnitsJson() {
  nlohmann::json u = nlohmann::json::object();
  const nlohmann::json run_units = MetricsUnitsJson();  // named: items() does not extend a temporary
  for (const auto& [path, unit] : run_units.items()) u["controllers.*.runs." + path] = unit;
  const std::string c = "controllers.*.";
  u.update(nlohmann::json{{c + "runs.contrast.felt", "1"},  // rod half over away half, stiffness ratios
                          {c + "runs.contrast.true", "1"},
                          {c + "gains.kf", "1"},
                          {c + "gains.alpha", "1"},
                          {c + "samples.*.correct", "count"},
                          {c + "samples.*.stable_runs", "count"},
                          {c + "samples.*.percent_correct", "percent"},
                          {c + "expected_percent_correct_mean.*", "percent"},
                          {c + "felt_contrast_mean", "1"},
                          {c + "tracking.free_space_rms_mm_mean", "mm"},
                          {c + "force.rms_error_N_mean", "N"},
                          {c + "force.felt_over_environment_mean", "1"},
                          {c + "oscillation_energy_mm2_per_s_mean", "mm^2/s"},
                          {c + "unstable_runs", "count"},
                          {"channel.loss", "1"},
                          {"observer.weber", "1"},
                          {"observer.sigma", "1"},
                          {"observer.position_weber", "1"},
                          {"subjects.weber", "1"},
                          {"subjects.palpation_rate_factor", "1"},
                          {"subjects.palpation_amplitude_factor", "1"},
                          {"subjects.tremor_factor", "1"}});
  return u;
}
}  // namespace

nlohmann::json MergeTeleopCompare(const TeleopCompare& c, const std::vector<nlohmann::json>& parts, double wall,
                                  double cpu) {
  const TeleopCompareOptions& a = c.options;
  const std::vector<teleop::ControllerKind>& kinds = c.kinds;
  const std::vector<int>& depths = c.depths;
  const std::vector<CompareJob> jobs = CompareJobs(c);
  // The parts' runs by (controller, subject, depth, trial).
  std::map<std::tuple<int, int, int, int>, const nlohmann::json*> found;
  for (std::size_t p = 0; p < parts.size(); ++p) {
    const nlohmann::json& part = parts[p];
    auto bad = [&](const std::string& what) {
      return std::invalid_argument(fmt::format("teleop compare merge: part {}: {}", p, what));
    };
    if (!part.is_object() || part.value("kind", "") != "teleop-compare-part" || !part.contains("runs") ||
        !part["runs"].is_array()) {
      throw bad("not a part of teleop compare (kind \"teleop-compare-part\" with \"runs\")");
    }
    for (const nlohmann::json& run : part["runs"]) {
      int k = -1, s = -1, d = -1, t = -1;
      std::uint64_t seed = 0;
      try {
        const auto kind = teleop::ParseController(run.at("controller").get<std::string>());
        for (std::size_t i = 0; kind && i < kinds.size(); ++i) {
          if (kinds[i] == *kind) k = static_cast<int>(i);
        }
        s = run.at("subject").get<int>();
        d = run.at("sample_depth_mm").get<int>();
        t = run.at("trial").get<int>();
        seed = run.at("seed").get<std::uint64_t>();
        if (!run.at("report").is_object() || !run.at("values").is_object()) throw std::invalid_argument("");
      } catch (const std::exception&) {
        throw bad("a run without controller, subject, sample_depth_mm, trial, seed, report and values");
      }
      if (k < 0 || s < 0 || s >= a.subjects || !Has(depths, d) || t < 0 || t >= a.trials) {
        throw bad(fmt::format("run ({}, subject {}, {} mm, trial {}) is not in the study", run["controller"].dump(),
                              s, d, t));
      }
      if (seed != CompareTrialSeed(a.common.seed, s, d, t)) {
        throw bad(RunName(c, k, s, d, t) + " has another seed than the study's (another --seed?)");
      }
      if (!found.emplace(std::tuple{k, s, d, t}, &run).second) throw bad(RunName(c, k, s, d, t) + " given twice");
    }
  }
  std::vector<const nlohmann::json*> results(jobs.size());
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const CompareJob& jb = jobs[i];
    const auto it = found.find({jb.c, jb.subject, jb.d, jb.trial});
    if (it == found.end()) {
      throw std::invalid_argument("teleop compare merge: " + RunName(c, jb.c, jb.subject, jb.d, jb.trial) +
                                  " is in no part");
    }
    results[i] = it->second;
  }
  if (found.size() != jobs.size()) throw std::logic_error("MergeTeleopCompare: runs outside the study");

  nlohmann::json controllers = nlohmann::json::object();
  std::string table = fmt::format("percent correct (half-mean observer, {} subject(s) x {} trials per cell, task {})\n{:<8}",
                                  a.subjects, a.trials, PalpationTaskName(a.task), "");
  for (int d : depths) table += fmt::format(" {:>7}", fmt::format("{} mm", d));
  table += fmt::format(" {:>9} {:>9} {:>9}\n", "free rms", "F err", "unstable");
  std::string expected_table = "mean expected percent correct per observer\n" + fmt::format("{:<8}", "");
  for (ObserverKind k : kObservers) expected_table += fmt::format(" {:>11}", ObserverName(k));
  expected_table += fmt::format(" {:>13}\n", "felt contrast");
  for (std::size_t k = 0; k < kinds.size(); ++k) {
    const std::string name = teleop::ControllerName(kinds[k]);
    nlohmann::json samples = nlohmann::json::object(), runs = nlohmann::json::array();
    double free_sum = 0, ferr_sum = 0, ratio_sum = 0, osc_sum = 0, contrast_sum = 0;
    double expected_sum[kObserverCount] = {0, 0, 0, 0};
    int free_n = 0, ferr_n = 0, unstable = 0, contrast_n = 0, n_all = 0;
    table += fmt::format("{:<8}", name);
    for (int d : depths) {
      int correct = 0, n = 0, stable_runs = 0;
      for (std::size_t i = 0; i < jobs.size(); ++i) {
        if (jobs[i].c != static_cast<int>(k) || jobs[i].d != d) continue;
        const nlohmann::json& v = (*results[i])["values"];
        const bool stable = v.at("stable").get<bool>();
        ++n;
        ++n_all;
        correct += v.at("correct").get<bool>();
        stable_runs += stable;
        unstable += !stable;
        for (int o = 0; o < kObserverCount; ++o) expected_sum[o] += JsonNum(v.at("expected_correct").at(o));
        const double free_rms = JsonNum(v.at("free_rms_m")), ferr = JsonNum(v.at("force_rms_error_N"));
        const double ratio = JsonNum(v.at("force_ratio")), felt_contrast = JsonNum(v.at("felt_contrast"));
        if (std::isfinite(free_rms)) {
          free_sum += teleop::kMm * free_rms;
          ++free_n;
        }
        if (std::isfinite(ferr) && std::isfinite(ratio)) {
          ferr_sum += ferr;
          ratio_sum += ratio;
          osc_sum += teleop::kMm * teleop::kMm * JsonNum(v.at("oscillation_energy_m2_per_s"));
          ++ferr_n;
        }
        if (stable && std::isfinite(felt_contrast)) {
          contrast_sum += felt_contrast;
          ++contrast_n;
        }
        runs.push_back((*results[i])["report"]);
      }
      const double pc = n ? 100.0 * correct / n : 0.0;
      samples[std::to_string(d)] = {{"correct", correct}, {"trials", n}, {"percent_correct", pc},
                                    {"stable_runs", stable_runs}};
      table += fmt::format(" {:>6.0f}%", pc);
    }
    const double free_mean = free_n ? free_sum / free_n : NAN, ferr_mean = ferr_n ? ferr_sum / ferr_n : NAN;
    table += fmt::format(" {:>6.3f}mm {:>7.3f}N {:>9}\n", free_mean, ferr_mean, unstable);
    nlohmann::json expected = nlohmann::json::object();
    expected_table += fmt::format("{:<8}", name);
    for (ObserverKind o : kObservers) {
      const double e = n_all ? 100.0 * expected_sum[static_cast<int>(o)] / n_all : NAN;
      expected[ObserverName(o)] = NumJson(e);
      expected_table += fmt::format(" {:>10.2f}%", e);
    }
    const double contrast_mean = contrast_n ? contrast_sum / contrast_n : NAN;
    expected_table += fmt::format(" {:>13.4f}\n", contrast_mean);
    controllers[name] = {{"gains", PalpationGainsJson(kinds[k], c.gains[k])},
                         {"samples", samples},
                         {"expected_percent_correct_mean", expected},
                         {"felt_contrast_mean", NumJson(contrast_mean)},
                         {"tracking", {{"free_space_rms_mm_mean", NumJson(free_mean)}}},
                         {"force", {{"rms_error_N_mean", NumJson(ferr_mean)},
                                    {"felt_over_environment_mean", NumJson(ferr_n ? ratio_sum / ferr_n : NAN)}}},
                         {"oscillation_energy_mm2_per_s_mean", NumJson(ferr_n ? osc_sum / ferr_n : NAN)},
                         {"unstable_runs", unstable},
                         {"runs", runs}};
  }
  nlohmann::json scenes_json = nlohmann::json::object();
  for (int d : depths) scenes_json[std::to_string(d)] = c.scene_paths.at(d);
  nlohmann::json subjects = nlohmann::json::array();
  for (int s = 0; s < a.subjects; ++s) {
    const SubjectProfile& p = Subject(s);
    subjects.push_back({{"name", p.name},
                        {"target_force_N", a.common.target_force * p.force_factor},
                        {"weber", a.common.weber * p.weber_factor},
                        {"palpation_rate_factor", p.palpation_rate_factor},
                        {"palpation_amplitude_factor", p.palpation_amplitude_factor},
                        {"tremor_factor", p.tremor_factor},
                        {"scan_half_length_mm", teleop::kMm * p.scan_half_length}});
  }
  nlohmann::json report = {
      {"controllers", controllers},
      {"trials", a.trials},
      {"subjects", subjects},
      {"task", PalpationTaskName(a.task)},
      {"design", "paired: the runs of one (subject, sample, trial) share one seed across the controllers"},
      {"seed", a.common.seed},
      {"scenes", scenes_json},
      {"channel", {{"delay_ms", a.common.delay_ms}, {"jitter_ms", a.common.jitter_ms}, {"loss", a.common.loss}}},
      {"observer",
       {{"weber", a.common.weber},
        {"sigma", teleop::ObserverSigma({a.common.weber})},
        {"position_weber", a.position_weber},
        {"ideal_force_sd_N", a.ideal_force_sd},
        {"ideal_sample_period_s", 0.01}}},
      {"threads", c.threads},
      {"wall_s", wall},
      {"cpu_s", cpu},
      {"table", table + expected_table},
      {"note", "an unstable or incomplete run counts as a trial without a correct answer (expected 50 %)"},
      {"units", TeleopCompareUnitsJson()}};
  RequireFiniteJson(report, "teleop compare: report.json");
  return report;
}

}  // namespace rtw::experiments
