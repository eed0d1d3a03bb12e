// `rtwin teleop run` and `rtwin teleop compare`: the palpation experiment of
// thesis 4.6 in the twin (docs/teleop.md, "Teleoperation in the twin").
#include "cli/teleop_run_commands.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/common.h"
#include "cli/progress.h"
#include "cli/teleop_video.h"
#include "src/errors.h"
#include "src/json_file.h"
#include "src/output.h"
#include "teleop/bilateral.h"
#include "teleop/design.h"
#include "teleop/model.h"
#include "teleop/palpation_trial.h"
#include "twin/palpation.h"

namespace rtw::cli {
namespace {

using teleop::ControllerKind;

constexpr int kDepths[] = {8, 10, 12, 14};

ControllerKind ParseControllerOption(const std::string& s, const char* option) {
  const auto k = teleop::ParseController(s);
  if (!k) throw std::invalid_argument(fmt::format("{}: unknown controller '{}' (perr, kff, pff, probe)", option, s));
  return *k;
}

int ParseDepth(const std::string& s, const char* option) {
  for (int d : kDepths) {
    if (s == std::to_string(d)) return d;
  }
  throw std::invalid_argument(fmt::format("{}: unknown sample '{}' (8, 10, 12, 14: rod depth in mm)", option, s));
}

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    out.push_back(item);
  }
  return out;
}

// Gains of `kind` from a design.json of `rtwin teleop design` (designs.<arch>)
// or one design object (with "arch"). A file without the controller's
// architecture is an input error.
teleop::Gains LoadGains(const std::string& path, ControllerKind kind) {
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
                                   "architecture for --controller {}",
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
                       fmt::format("field '{}': architecture {} does not match --controller {}",
                                   JsonFieldPath(field, "arch"), JsonPreview(a), name));
    }
  } else if (field.empty()) {
    throw InputError(path, 0, 0, "field 'arch': missing (or give the design.json with 'designs')");
  }
  const std::string gf = JsonFieldPath(field, "gains");
  const nlohmann::json& g = JsonMember(*d, "gains", path, field);
  teleop::Gains out;
  out.kp = JsonNumber(JsonMember(g, "kp", path, gf), path, JsonFieldPath(gf, "kp"));
  out.kd = JsonNumber(JsonMember(g, "kd", path, gf), path, JsonFieldPath(gf, "kd"));
  out.kf = JsonNumber(JsonMember(g, "kf", path, gf), path, JsonFieldPath(gf, "kf"));
  out.alpha = kind == ControllerKind::kKff ? 1.0 : 0.0;
  if (d->contains("alpha")) {
    out.alpha = JsonNumber((*d)["alpha"], path, JsonFieldPath(field, "alpha"));
  } else if (kind == ControllerKind::kPff) {
    throw InputError(path, 0, 0, fmt::format("field '{}': missing", JsonFieldPath(field, "alpha")));
  }
  if ((kind == ControllerKind::kPerr && out.alpha != 0.0) || (kind == ControllerKind::kKff && out.alpha != 1.0) ||
      (kind == ControllerKind::kPff && !(out.alpha > 0.0 && out.alpha < 1.0))) {
    throw InputError(path, 0, 0,
                     fmt::format("field '{}': alpha {} is not a {} design", JsonFieldPath(field, "alpha"), out.alpha, name));
  }
  try {
    teleop::ValidateGains(out);
  } catch (const std::invalid_argument& e) {
    throw InputError(path, 0, 0, fmt::format("field '{}': {}", gf, e.what()));
  }
  return out;
}

// The design tools' optimum for the controller's architecture (P+FF at
// alpha 0.5, the design default).
teleop::Gains DesignedGains(ControllerKind kind) {
  if (kind == ControllerKind::kProbe) return {};
  const teleop::Model m = teleop::PhantomModel();
  const teleop::DesignResult r = teleop::Design(m, teleop::ControllerArchitecture(kind), 0.5);
  return r.gains;
}

nlohmann::json GainsJson(ControllerKind kind, const teleop::Gains& g) {
  if (kind == ControllerKind::kProbe) return nullptr;
  return {{"kp_N_per_mm", g.kp}, {"kd_N_s_per_mm", g.kd}, {"kf", g.kf}, {"alpha", g.alpha}};
}

struct Common {
  double delay_ms = 0.0, jitter_ms = 0.0, loss = 0.0;
  std::uint64_t seed = 1;
  std::string python;
  bool no_plots = false;
  double weber = teleop::ObserverOptions{}.weber;
  double target_force = teleop::OperatorOptions{}.target_force;
  double k_hop = teleop::OperatorOptions{}.k_hop;
  double scale = 1.0;
  double duration = 10.0;
};

void AddCommon(CLI::App* c, Common* o) {
  c->add_option("--delay-ms", o->delay_ms, "One-way channel delay master <-> slave, ms")->capture_default_str();
  c->add_option("--jitter-ms", o->jitter_ms, "Channel jitter (uniform, added to the delay), ms")->capture_default_str();
  c->add_option("--loss", o->loss, "Channel packet-loss probability in [0, 1)")->capture_default_str();
  c->add_option("--seed", o->seed, "Seed of every random draw of the run")->capture_default_str();
  c->add_option("--k-hop", o->k_hop, "Operator arm stiffness K_hop (4.49), N/mm, in [0.2, 2]")->capture_default_str();
  c->add_option("--target-force", o->target_force, "Operator's normal push during the scan, N")->capture_default_str();
  c->add_option("--weber", o->weber, "Model observer's stiffness Weber fraction")->capture_default_str();
  c->add_option("--scale", o->scale, "Motion scaling, slave mm per master mm")->capture_default_str();
  c->add_option("--duration", o->duration,
                 "Trial length, s (the operator's timeline scales with it; the experiment is 10 s)")
      ->capture_default_str();
  c->add_option("--python", o->python, "Python with matplotlib for the plots (default: the project's .venv)");
  c->add_flag("--no-plots", o->no_plots, "Do not run scripts/plot_teleop_trial.py");
}

void CheckCommon(const Common& c) {
  auto finite_nonneg = [](double v, const char* name) {
    if (!std::isfinite(v) || v < 0.0) throw std::invalid_argument(fmt::format("{}: must be a number >= 0 (got {})", name, v));
  };
  finite_nonneg(c.delay_ms, "--delay-ms");
  finite_nonneg(c.jitter_ms, "--jitter-ms");
  if (c.delay_ms > 1000.0) throw std::invalid_argument("--delay-ms: must be <= 1000");
  if (!std::isfinite(c.loss) || c.loss < 0.0 || c.loss >= 1.0) {
    throw std::invalid_argument(fmt::format("--loss: must be in [0, 1) (got {})", c.loss));
  }
  if (!std::isfinite(c.k_hop) || c.k_hop < 0.2 || c.k_hop > 2.0) {
    throw std::invalid_argument(fmt::format("--k-hop: must be in [0.2, 2] N/mm, the operator set of 4.49 (got {})", c.k_hop));
  }
  if (!std::isfinite(c.target_force) || c.target_force <= 0.0 || c.target_force > 5.0) {
    throw std::invalid_argument(fmt::format("--target-force: must be in (0, 5] N (got {})", c.target_force));
  }
  if (!std::isfinite(c.weber) || c.weber < 0.0 || c.weber > 2.0) {
    throw std::invalid_argument(fmt::format("--weber: must be in [0, 2] (got {})", c.weber));
  }
  if (!std::isfinite(c.duration) || c.duration < 1.0 || c.duration > 60.0) {
    throw std::invalid_argument(fmt::format("--duration: must be in [1, 60] s (got {})", c.duration));
  }
  if (!std::isfinite(c.scale) || c.scale < 0.1 || c.scale > 10.0) {
    throw std::invalid_argument(fmt::format("--scale: must be in [0.1, 10] (got {})", c.scale));
  }
}

teleop::TrialOptions MakeTrialOptions(const Common& c, ControllerKind kind, const teleop::Gains& g,
                                      std::uint64_t seed) {
  teleop::TrialOptions o;
  o.controller = kind;
  o.gains = g;
  o.seed = seed;
  o.scale = c.scale;
  o.bilateral.channel = {c.delay_ms * 1e-3, c.jitter_ms * 1e-3, c.loss};
  o.bilateral.k_hop = c.k_hop;
  o.op.k_hop = c.k_hop;
  o.op.target_force = c.target_force;
  o.observer.weber = c.weber;
  const double f = c.duration / o.op.duration;
  o.op.t_free *= f;
  o.op.t_scan *= f;
  o.op.t_lift *= f;
  o.op.duration = c.duration;
  return o;
}

double ProcessCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

void RunPlot(const Common& c, const std::vector<std::string>& args) {
  if (c.no_plots) return;
  std::string why;
  if (!RunPlotScript(PlotPython(c.python), ScriptPath("plot_teleop_trial.py"), args, &why)) {
    std::fprintf(stderr, "rtwin: warning: plots skipped: %s\n", why.c_str());
  }
}

void WriteTrialCsv(const std::string& path, const teleop::TrialResult& r, const std::string& what) {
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

// ---- run ---------------------------------------------------------------
struct RunArgs {
  Common common;
  std::string controller, sample = "10", gains, out;
  bool video = false;
  TrialVideoOptions video_options;
  std::string quality = "fast";
};

void RunTrial(const RunArgs& a) {
  const ControllerKind kind = ParseControllerOption(a.controller, "--controller");
  const int depth = ParseDepth(a.sample, "--sample");
  CheckCommon(a.common);
  if (a.out.empty()) throw std::invalid_argument("--out: required");
  if (!a.gains.empty() && kind == ControllerKind::kProbe) {
    throw std::invalid_argument("--gains: the probe controller has no gains");
  }
  if (a.video && (a.video_options.width % 2 != 0 || a.video_options.height % 2 != 0)) {
    throw std::invalid_argument(fmt::format("--width/--height: the video needs even sizes (got {} x {})",
                                            a.video_options.width, a.video_options.height));
  }
  const teleop::Gains g = !a.gains.empty() ? LoadGains(a.gains, kind) : DesignedGains(kind);
  const std::string scene_path = twin::PalpationScenePath(MjcfDir(), depth).string();
  const twin::PalpationScene scene = twin::LoadPalpationScene(scene_path);
  OutputFolder out(a.out, "teleop run");
  const teleop::TrialOptions o = MakeTrialOptions(a.common, kind, g, a.common.seed);
  // The video samples the running trial (an observer: the trial's results
  // are the same without it); a renderer or ffmpeg that cannot start fails
  // the run before it simulates, and nothing is written.
  std::unique_ptr<TrialVideo> video;
  if (a.video) {
    TrialVideoOptions vo = a.video_options;
    vo.quality = a.quality == "full" ? media::Quality::kFull : media::Quality::kFast;
    vo.title = fmt::format("{}, {} mm, seed {}", teleop::ControllerName(kind), depth, a.common.seed);
    video = std::make_unique<TrialVideo>(scene, out.File("video.mp4"), vo);
  }
  std::fprintf(stderr, "[teleop run] %s on the %d mm sample, %g s ...\n", teleop::ControllerName(kind), depth,
               a.common.duration);
  teleop::TrialObserver observer;
  if (video) {
    observer = [&video](const mjData* d, const teleop::PalpationTrialController& c) { video->Observe(d, c); };
  }
  const teleop::TrialResult r = teleop::RunPalpationTrial(scene, teleop::PhantomModel(), o, true, observer);
  if (video) video->Finish();
  nlohmann::json j = teleop::MetricsJson(r.metrics);
  j["controller"] = teleop::ControllerName(kind);
  j["sample_depth_mm"] = depth;
  j["scene"] = scene_path;
  j["gains"] = GainsJson(kind, g);
  j["gains_source"] = a.gains.empty() ? "rtwin teleop design (optimum)" : a.gains;
  j["seed"] = a.common.seed;
  j["channel"] = {{"delay_ms", a.common.delay_ms}, {"jitter_ms", a.common.jitter_ms}, {"loss", a.common.loss}};
  j["wall_s"] = r.wall_seconds;
  j["cpu_s"] = r.cpu_seconds;
  j["real_time_factor"] = r.metrics.simulated / std::max(1e-9, r.wall_seconds);
  j["units"] = "lengths mm, forces N, stiffness N/mm, time s";
  if (video) {
    j["video"] = {{"file", "video.mp4"},
                  {"frames", video->frames()},
                  {"width", a.video_options.width},
                  {"height", a.video_options.height},
                  {"fps", a.video_options.fps},
                  {"camera", video->camera()},
                  {"arrow_mm_per_N", a.video_options.arrow_mm_per_newton},
                  {"render_s", video->render_seconds()},
                  {"encode_s", video->encode_seconds()},
                  {"wall_s", r.observer_wall_seconds}};
  }
  WriteTrialCsv(out.File("trial.csv"), r,
                fmt::format("controller {}, sample {} mm, seed {}", teleop::ControllerName(kind), depth, a.common.seed));
  {
    std::ofstream f(out.File("report.json"));
    f << j.dump(2) << "\n";
  }
  RunPlot(a.common, {"trial", out.File("trial.csv"), out.File("trial.png")});
  out.Commit();
  const auto& m = r.metrics;
  std::cout << fmt::format(
      "{} on the {} mm sample: {}{}\n  free-space tracking rms {:.3f} mm, max {:.3f} mm\n"
      "  force: push felt - environment rms {:.3f} N, felt/environment {:.3f}, mean push {:.3f} N\n"
      "  stiffness felt  - half {:.4f}  + half {:.4f} N/mm\n  stiffness true  - half {:.4f}  + half {:.4f} N/mm\n"
      "  rod on the {} half; observer answered {} ({})\n  {:.2f} s simulated in {:.2f} s wall, {:.2f} s CPU\n",
      teleop::ControllerName(kind), depth, m.stable ? "stable" : "UNSTABLE", m.complete ? "" : " (incomplete: " + m.stop_reason + ")",
      m.free_rms_mm, m.free_max_mm, m.force_rms_error, m.force_ratio, m.mean_push, m.felt_stiffness[0],
      m.felt_stiffness[1], m.true_stiffness[0], m.true_stiffness[1], m.rod_side > 0 ? "+" : "-",
      m.answer == 0 ? "nothing" : (m.answer > 0 ? "+" : "-"), m.correct ? "correct" : "wrong", m.simulated,
      r.wall_seconds, r.cpu_seconds);
}

// ---- compare -----------------------------------------------------------
struct CompareArgs {
  Common common;
  std::string controllers = "perr,kff,pff,probe", samples = "8,10,12,14";
  int trials = 20, jobs = 0;
  std::string out;
  bool progress = false;
};

std::uint64_t RunSeed(std::uint64_t base, int controller, int depth, int trial) {
  std::uint64_t z = base * 0x100000001b3ULL + static_cast<std::uint64_t>(controller) * 1000003ULL +
                    static_cast<std::uint64_t>(depth) * 10007ULL + static_cast<std::uint64_t>(trial) + 1;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

void RunCompare(const CompareArgs& a) {
  std::vector<ControllerKind> kinds;
  for (const auto& s : SplitList(a.controllers)) {
    const ControllerKind k = ParseControllerOption(s, "--controllers");
    if (std::find(kinds.begin(), kinds.end(), k) != kinds.end()) {
      throw std::invalid_argument(fmt::format("--controllers: '{}' given twice", s));
    }
    kinds.push_back(k);
  }
  std::vector<int> depths;
  for (const auto& s : SplitList(a.samples)) {
    const int d = ParseDepth(s, "--samples");
    if (std::find(depths.begin(), depths.end(), d) != depths.end()) {
      throw std::invalid_argument(fmt::format("--samples: '{}' given twice", s));
    }
    depths.push_back(d);
  }
  if (kinds.empty()) throw std::invalid_argument("--controllers: empty");
  if (depths.empty()) throw std::invalid_argument("--samples: empty");
  if (a.trials < 1 || a.trials > 1000) throw std::invalid_argument("--trials: must be in [1, 1000]");
  if (a.jobs < 0 || a.jobs > 256) throw std::invalid_argument("--jobs: must be in [0, 256] (0: all cores)");
  CheckCommon(a.common);
  if (a.out.empty()) throw std::invalid_argument("--out: required");
  std::map<int, std::unique_ptr<twin::PalpationScene>> scenes;
  std::map<int, std::string> scene_paths;
  for (int d : depths) {
    scene_paths[d] = twin::PalpationScenePath(MjcfDir(), d).string();
    scenes[d] = std::make_unique<twin::PalpationScene>(twin::LoadPalpationScene(scene_paths[d]));
  }
  OutputFolder out(a.out, "teleop compare");
  std::vector<teleop::Gains> gains;
  for (ControllerKind k : kinds) gains.push_back(DesignedGains(k));

  struct Job {
    int c, d, trial;
    std::uint64_t seed;
  };
  std::vector<Job> jobs;
  for (std::size_t c = 0; c < kinds.size(); ++c) {
    for (int d : depths) {
      for (int t = 0; t < a.trials; ++t) {
        jobs.push_back({static_cast<int>(c), d, t, RunSeed(a.common.seed, static_cast<int>(kinds[c]), d, t)});
      }
    }
  }
  std::vector<teleop::TrialResult> results(jobs.size());
  const int threads = a.jobs > 0 ? a.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::fprintf(stderr, "[teleop compare] %zu trials (%zu controllers x %zu samples x %d) on %d threads\n", jobs.size(),
               kinds.size(), depths.size(), a.trials, threads);
  const auto w0 = std::chrono::steady_clock::now();
  const double c0 = ProcessCpuSeconds();
  ProgressBar bar("teleop compare", static_cast<std::int64_t>(jobs.size()), a.progress);
  std::atomic<std::size_t> next{0};
  std::mutex error_mutex;
  std::string error;
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      for (std::size_t i; (i = next.fetch_add(1)) < jobs.size();) {
        const Job& jb = jobs[i];
        try {
          const teleop::TrialOptions o = MakeTrialOptions(a.common, kinds[jb.c], gains[jb.c], jb.seed);
          results[i] = teleop::RunPalpationTrial(*scenes[jb.d], teleop::PhantomModel(), o, false);
        } catch (const std::exception& e) {
          std::lock_guard<std::mutex> lock(error_mutex);
          if (error.empty()) error = e.what();
        }
        bar.counter()->fetch_add(1);
      }
    });
  }
  for (auto& th : pool) th.join();
  bar.Finish();
  if (!error.empty()) throw std::runtime_error("teleop compare: a trial failed: " + error);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  const double cpu = ProcessCpuSeconds() - c0;

  nlohmann::json controllers = nlohmann::json::object();
  std::string table = fmt::format("percent correct (model observer, {} trials per cell)\n{:<8}", a.trials, "");
  for (int d : depths) table += fmt::format(" {:>7}", fmt::format("{} mm", d));
  table += fmt::format(" {:>9} {:>9} {:>9}\n", "free rms", "F err", "unstable");
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  for (std::size_t c = 0; c < kinds.size(); ++c) {
    const std::string name = teleop::ControllerName(kinds[c]);
    nlohmann::json samples = nlohmann::json::object(), runs = nlohmann::json::array();
    double free_sum = 0, ferr_sum = 0, ratio_sum = 0, osc_sum = 0;
    int free_n = 0, ferr_n = 0, unstable = 0;
    table += fmt::format("{:<8}", name);
    for (int d : depths) {
      int correct = 0, n = 0, stable_runs = 0;
      for (std::size_t i = 0; i < jobs.size(); ++i) {
        if (jobs[i].c != static_cast<int>(c) || jobs[i].d != d) continue;
        const auto& m = results[i].metrics;
        ++n;
        correct += m.correct;
        stable_runs += m.stable;
        unstable += !m.stable;
        if (std::isfinite(m.free_rms_mm)) {
          free_sum += m.free_rms_mm;
          ++free_n;
        }
        if (std::isfinite(m.force_rms_error) && std::isfinite(m.force_ratio)) {
          ferr_sum += m.force_rms_error;
          ratio_sum += m.force_ratio;
          osc_sum += m.oscillation_energy;
          ++ferr_n;
        }
        nlohmann::json r = teleop::MetricsJson(m);
        r["sample_depth_mm"] = d;
        r["trial"] = jobs[i].trial;
        r["seed"] = jobs[i].seed;
        r["wall_s"] = results[i].wall_seconds;
        r["cpu_s"] = results[i].cpu_seconds;
        runs.push_back(r);
      }
      const double pc = n ? 100.0 * correct / n : 0.0;
      samples[std::to_string(d)] = {{"correct", correct}, {"trials", n}, {"percent_correct", pc},
                                    {"stable_runs", stable_runs}};
      table += fmt::format(" {:>6.0f}%", pc);
    }
    const double free_mean = free_n ? free_sum / free_n : NAN, ferr_mean = ferr_n ? ferr_sum / ferr_n : NAN;
    table += fmt::format(" {:>6.3f}mm {:>7.3f}N {:>9}\n", free_mean, ferr_mean, unstable);
    controllers[name] = {{"gains", GainsJson(kinds[c], gains[c])},
                         {"samples", samples},
                         {"tracking", {{"free_space_rms_mm_mean", num(free_mean)}}},
                         {"force", {{"rms_error_N_mean", num(ferr_mean)},
                                    {"felt_over_environment_mean", num(ferr_n ? ratio_sum / ferr_n : NAN)}}},
                         {"oscillation_energy_mean", num(ferr_n ? osc_sum / ferr_n : NAN)},
                         {"unstable_runs", unstable},
                         {"runs", runs}};
  }
  nlohmann::json scenes_json = nlohmann::json::object();
  for (int d : depths) scenes_json[std::to_string(d)] = scene_paths[d];
  const nlohmann::json report = {
      {"controllers", controllers},
      {"trials", a.trials},
      {"seed", a.common.seed},
      {"scenes", scenes_json},
      {"channel", {{"delay_ms", a.common.delay_ms}, {"jitter_ms", a.common.jitter_ms}, {"loss", a.common.loss}}},
      {"observer", {{"weber", a.common.weber}, {"sigma", teleop::ObserverSigma({a.common.weber})}}},
      {"threads", threads},
      {"wall_s", wall},
      {"cpu_s", cpu},
      {"table", table},
      {"note", "an unstable or incomplete run counts as a trial without a correct answer"}};
  {
    std::ofstream f(out.File("report.json"));
    f << report.dump(2) << "\n";
  }
  RunPlot(a.common, {"psychometric", out.File("report.json"), out.File("psychometric.png")});
  out.Commit();
  std::cout << table << fmt::format("{} trials in {:.1f} s wall, {:.1f} s CPU on {} threads\n", jobs.size(), wall, cpu,
                                    threads);
}

}  // namespace

void AddTeleopRunCommands(CLI::App* group) {
  auto ra = std::make_shared<RunArgs>();
  CLI::App* r = group->add_subcommand("run", "One 10 s palpation trial in the twin: trial.csv, report.json, trial.png (and video.mp4 with --video)");
  AddCommon(r, &ra->common);
  r->add_option("--controller", ra->controller, "perr | kff | pff | probe")->required();
  r->add_option("--sample", ra->sample, "Gel sample: rod depth 8, 10, 12 or 14 mm")->capture_default_str();
  r->add_option("--gains", ra->gains, "design.json of `rtwin teleop design` (default: its optimum, computed)");
  r->add_flag("--video", ra->video,
              "Also write video.mp4: the laparoscope's view of the trial with the force arrows (F_e green, "
              "F_h orange)");
  TrialVideoOptions& vo = ra->video_options;
  r->add_option("--width", vo.width, "Video frame width (px, even)")->check(CLI::Range(16, 4096))->capture_default_str();
  r->add_option("--height", vo.height, "Video frame height (px, even)")->check(CLI::Range(16, 4096))->capture_default_str();
  r->add_option("--fps", vo.fps, "Video frames per second of simulated time")
      ->check(CLI::Range(1.0, 240.0))
      ->capture_default_str();
  r->add_option("--quality", ra->quality,
                "Video: fast (no shadows, reflections or antialiasing) or full (the model's settings)")
      ->check(CLI::IsMember({"fast", "full"}))
      ->capture_default_str();
  r->add_option("--crf", vo.crf, "Video: x264 quality, 0 (lossless) to 51")->check(CLI::Range(0, 51))->capture_default_str();
  r->add_option("--arrow-scale", vo.arrow_mm_per_newton, "Video: force arrow length, mm per N")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  r->add_option("--out", ra->out, "Output folder")->required();
  r->callback([ra] { RunTrial(*ra); });

  auto ca = std::make_shared<CompareArgs>();
  CLI::App* c = group->add_subcommand(
      "compare", "The palpation experiment (thesis 4.6): controllers x samples x trials, report.json, psychometric.png");
  AddCommon(c, &ca->common);
  c->add_option("--controllers", ca->controllers, "Comma-separated: perr,kff,pff,probe")->capture_default_str();
  c->add_option("--samples", ca->samples, "Comma-separated rod depths (mm): 8,10,12,14")->capture_default_str();
  c->add_option("--trials", ca->trials, "Trials per controller and sample")->capture_default_str();
  c->add_option("--jobs", ca->jobs, "Worker threads (0: all cores)")->capture_default_str();
  c->add_flag("--progress", ca->progress, "Show the progress bar also when stderr is not a terminal");
  c->add_option("--out", ca->out, "Output folder")->required();
  c->callback([ca] { RunCompare(*ca); });
}

}  // namespace rtw::cli
