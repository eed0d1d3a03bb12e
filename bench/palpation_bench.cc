// Speed of the palpation experiment's runs (the controller study, `rtwin
// teleop compare`): per-run CPU seconds and simulated seconds per CPU second
// of today's trial, against the same runs with a change of the MuJoCo
// options (a variant), in the same process, run by run, single thread. For
// each variant it prints the ratio of the CPU time and whether the run's
// metrics (MetricsJson: everything a report holds per run) stay byte-equal,
// and when not, how far the felt stiffness and the answers move.
//
//   build/bench/palpation_bench [--trials N] [--controllers perr,kff,pff,probe]
//       [--samples 10] [--task scan|tap] [--duration S] [--variants LIST]
//
// Variants (comma-separated; "none" runs today's trial only):
//   no_island    mjDSBL_ISLAND: one constraint problem instead of islands
//   tol1e-6      solver tolerance 1e-6 (today 1e-8)
//   ls10         line-search iterations 10 (today 50)
//   iter10       solver iterations at most 10 (today 100)
//   iter4        solver iterations at most 4
//   no_eulerdamp mjDSBL_EULERDAMP: joint damping explicit under Euler
//   no_rod_equality  the rod's three tendon equalities off (not a model:
//                the gel's share of the constraint solver while it is
//                untouched, the most a rod pinned without constraints saves)
// (MuJoCo 4.0.1 refuses sleeping with the rod's tendon equalities, and
// implicit/implicitfast with the flex's elasticity.) The ratio is the
// geometric mean of the run-by-run CPU-time ratios with its 95 % interval
// (t over the log ratios): the machine is shared, so the runs alternate.
// The runs are those of the study: subject s1, the study's seeds
// (CompareTrialSeed of seed 1), the designed gains.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "rtwin/experiments/palpation_run.h"
#include "rtwin/experiments/palpation_trial.h"
#include "rtwin/src/base/cpu_clock.h"
#include "rtwin/teleop/model.h"
#include "rtwin/twin/palpation.h"

namespace rtw::experiments {
namespace {

struct Variant {
  const char* name;
  std::function<void(mjModel*)> apply;
};

const std::vector<Variant>& Variants() {
  static const std::vector<Variant> v = {
      {"no_island", [](mjModel* m) { m->opt.disableflags |= mjDSBL_ISLAND; }},
      {"tol1e-6", [](mjModel* m) { m->opt.tolerance = 1e-6; }},
      {"ls10", [](mjModel* m) { m->opt.ls_iterations = 10; }},
      {"iter10", [](mjModel* m) { m->opt.iterations = 10; }},
      {"iter4", [](mjModel* m) { m->opt.iterations = 4; }},
      {"no_eulerdamp", [](mjModel* m) { m->opt.disableflags |= mjDSBL_EULERDAMP; }},
      {"no_rod_equality",
       [](mjModel* m) {
         for (const char* name : {"rod_top_x", "rod_top_y", "rod_top_z"}) {
           const int id = mj_name2id(m, mjOBJ_EQUALITY, name);
           if (id < 0) throw std::invalid_argument(std::string("no equality ") + name);
           m->eq_active0[id] = 0;
         }
       }},
  };
  return v;
}

struct Args {
  int trials = 2;
  std::vector<teleop::ControllerKind> controllers = {teleop::ControllerKind::kPerr, teleop::ControllerKind::kKff,
                                                     teleop::ControllerKind::kPff, teleop::ControllerKind::kProbe};
  std::vector<int> samples = {10};
  PalpationTask task = PalpationTask::kScan;
  double duration = 10.0;
  std::vector<std::string> variants = {"no_island", "tol1e-6", "iter4"};
};

[[noreturn]] void Usage(const std::string& why) {
  std::fprintf(stderr,
               "palpation_bench: %s\nusage: palpation_bench [--trials N (1..100)] [--controllers LIST] "
               "[--samples LIST] [--task scan|tap] [--duration S (1..60)] [--variants LIST|none]\n",
               why.c_str());
  std::exit(2);
}

// The whole word as a number, or a usage error naming the flag ("5x", "" and
// out-of-range values are refused, not cut or wrapped).
double ParseNumber(const std::string& flag, const std::string& v) {
  std::size_t used = 0;
  double x = 0;
  try {
    x = std::stod(v, &used);
  } catch (const std::exception&) {
    Usage(flag + ": not a number (got '" + v + "')");
  }
  if (used != v.size() || !std::isfinite(x)) Usage(flag + ": not a number (got '" + v + "')");
  return x;
}

Args ParseArgs(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) Usage(flag + ": needs a value");
    const std::string v = argv[++i];
    try {
      if (flag == "--trials") {
        const double n = ParseNumber(flag, v);
        if (!(n >= 1 && n <= 100) || n != std::floor(n)) Usage("--trials: must be an integer in [1, 100] (got " + v + ")");
        a.trials = static_cast<int>(n);
      } else if (flag == "--controllers") {
        a.controllers = ParseControllerList(SplitWordList(v), "--controllers");
      } else if (flag == "--samples") {
        a.samples = ParseSampleList(SplitWordList(v), "--samples");
      } else if (flag == "--task") {
        a.task = ParsePalpationTask(v, "--task");
      } else if (flag == "--duration") {
        a.duration = ParseNumber(flag, v);
        if (!(a.duration >= 1 && a.duration <= 60)) Usage("--duration: must be in [1, 60] s (got " + v + ")");
      } else if (flag == "--variants") {
        a.variants.clear();
        if (v != "none") a.variants = SplitWordList(v);
        for (const std::string& name : a.variants) {
          if (std::none_of(Variants().begin(), Variants().end(), [&](const Variant& x) { return name == x.name; })) {
            Usage("--variants: unknown variant '" + name + "'");
          }
          if (std::count(a.variants.begin(), a.variants.end(), name) > 1) Usage("--variants: '" + name + "' given twice");
        }
      } else {
        Usage("unknown option " + flag);
      }
    } catch (const std::invalid_argument& e) {
      Usage(e.what());
    }
  }
  return a;
}

// The numbers of a metrics JSON, flattened ("a.b.c" -> value; null NaN).
void Flatten(const nlohmann::json& j, const std::string& at, std::map<std::string, double>* out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) Flatten(it.value(), at.empty() ? it.key() : at + "." + it.key(), out);
  } else if (j.is_number()) {
    (*out)[at] = j.get<double>();
  } else if (j.is_boolean()) {
    (*out)[at] = j.get<bool>() ? 1.0 : 0.0;
  } else if (j.is_null()) {
    (*out)[at] = NAN;
  }
}

struct Run {
  double cpu_s = 0, simulated_s = 0;
  nlohmann::json metrics;
  // Newton iterations per step, summed over the islands: mean and max.
  double iterations_mean = 0;
  int iterations_max = 0;
};

// The observer (outside the run's CPU time) counts the solver's iterations.
Run RunOne(const twin::PalpationScene& scene, const TrialOptions& o) {
  long total = 0, steps = 0;
  int most = 0;
  const TrialObserver count = [&](const mjData* d, const PalpationTrialController&) {
    int n = 0;
    for (int i = 0; i < std::max(1, d->nisland) && i < mjNISLAND; ++i) n += d->solver_niter[i];
    total += n;
    most = std::max(most, n);
    ++steps;
  };
  const PalpationTrialResult r = RunPalpationTrial(scene, teleop::PhantomModel(), o, false, count);
  return {r.cpu_seconds, r.metrics.simulated, MetricsJson(r.metrics),
          steps ? static_cast<double>(total) / static_cast<double>(steps) : 0.0, most};
}

// Geometric mean of ratios and its 95 % interval (t over the logs).
std::string RatioInterval(const std::vector<double>& ratios) {
  const int n = static_cast<int>(ratios.size());
  double m = 0;
  for (double r : ratios) m += std::log(r);
  m /= n;
  if (n < 2) return fmt::format("{:.3f} (one run: no interval)", std::exp(m));
  double v = 0;
  for (double r : ratios) v += (std::log(r) - m) * (std::log(r) - m);
  v /= (n - 1);
  // Two-sided 97.5 % t quantiles for 1..30 degrees of freedom, then ~normal.
  static const double kT[] = {12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
                              2.201,  2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
                              2.080,  2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042};
  const double t = n - 1 <= 30 ? kT[n - 2] : 1.96;
  const double h = t * std::sqrt(v / n);
  return fmt::format("{:.3f} [{:.3f}, {:.3f}] over {} runs", std::exp(m), std::exp(m - h), std::exp(m + h), n);
}

int Main(int argc, char** argv) {
  const Args a = ParseArgs(argc, argv);
  const std::string mjcf = std::string(RTW_SOURCE_DIR) + "/mjcf/rtw";
  std::map<int, twin::PalpationScene> today;
  std::map<std::string, std::map<int, twin::PalpationScene>> changed;
  for (int d : a.samples) {
    today.emplace(d, twin::LoadPalpationScene(twin::PalpationScenePath(mjcf, d)));
    for (const std::string& name : a.variants) {
      twin::PalpationScene s = twin::LoadPalpationScene(twin::PalpationScenePath(mjcf, d));
      for (const Variant& v : Variants()) {
        if (name == v.name) v.apply(s.model.get());
      }
      changed[name].emplace(d, std::move(s));
    }
  }
  PalpationCommonOptions common;
  common.duration = a.duration;
  std::map<teleop::ControllerKind, teleop::Gains> gains;
  for (teleop::ControllerKind k : a.controllers) gains[k] = DesignedPalpationGains(k);
  std::printf("palpation_bench: %d trial(s) x %zu controller(s) x %zu sample(s), task %s, %.1f s each, one thread\n",
              a.trials, a.controllers.size(), a.samples.size(), PalpationTaskName(a.task), a.duration);
  struct Sum {
    double cpu = 0, sim = 0;
    int runs = 0, identical = 0, answers_equal = 0, observers_equal = 0;
    double max_felt_rel = 0;  // max relative change of a felt stiffness
    std::vector<double> ratios;
    double iterations = 0;
    int iterations_max = 0;
  };
  Sum base;
  std::map<std::string, Sum> sums;
  std::printf("%-8s %5s %5s %10s %12s", "ctrl", "depth", "trial", "today_cpu_s", "today_x_rt/cpu");
  for (const std::string& v : a.variants) std::printf("  %s: ratio identical", v.c_str());
  std::printf("\n");
  for (int d : a.samples) {
    for (int t = 0; t < a.trials; ++t) {
      for (teleop::ControllerKind k : a.controllers) {
        const std::uint64_t seed = CompareTrialSeed(common.seed, 0, d, t);
        const TrialOptions o = MakeSubjectTrialOptions(common, k, gains.at(k), seed, 0, a.task);
        // Every other run the variants go first, so that an order effect
        // of the shared machine falls on both sides.
        std::vector<Run> rv(a.variants.size());
        auto run_variants = [&] {
          for (std::size_t i = 0; i < a.variants.size(); ++i) rv[i] = RunOne(changed.at(a.variants[i]).at(d), o);
        };
        const bool variants_first = base.runs % 2 == 1;
        if (variants_first) run_variants();
        const Run r0 = RunOne(today.at(d), o);
        if (!variants_first) run_variants();
        base.cpu += r0.cpu_s;
        base.iterations += r0.iterations_mean;
        base.iterations_max = std::max(base.iterations_max, r0.iterations_max);
        base.sim += r0.simulated_s;
        ++base.runs;
        std::printf("%-8s %5d %5d %10.3f %12.2f", teleop::ControllerName(k), d, t, r0.cpu_s, r0.simulated_s / r0.cpu_s);
        std::map<std::string, double> f0;
        Flatten(r0.metrics, "", &f0);
        for (std::size_t i = 0; i < a.variants.size(); ++i) {
          const std::string& name = a.variants[i];
          const Run& r1 = rv[i];
          Sum& s = sums[name];
          s.cpu += r1.cpu_s;
          s.ratios.push_back(r1.cpu_s / r0.cpu_s);
          s.iterations += r1.iterations_mean;
          s.iterations_max = std::max(s.iterations_max, r1.iterations_max);
          s.sim += r1.simulated_s;
          ++s.runs;
          const bool same = r1.metrics.dump() == r0.metrics.dump();
          s.identical += same;
          s.answers_equal += r1.metrics["answer"] == r0.metrics["answer"];
          s.observers_equal += r1.metrics["observers"] == r0.metrics["observers"];
          std::map<std::string, double> f1;
          Flatten(r1.metrics, "", &f1);
          for (const char* key : {"stiffness_N_per_mm.felt.minus", "stiffness_N_per_mm.felt.plus"}) {
            const double x0 = f0[key], x1 = f1[key];
            if (std::isfinite(x0) && std::isfinite(x1) && x0 != 0) {
              s.max_felt_rel = std::max(s.max_felt_rel, std::abs(x1 - x0) / std::abs(x0));
            } else if (std::isfinite(x0) != std::isfinite(x1)) {
              s.max_felt_rel = INFINITY;
            }
          }
          std::printf("  %s: %5.3f %s", name.c_str(), r1.cpu_s / r0.cpu_s, same ? "yes" : "NO");
        }
        std::printf("\n");
        std::fflush(stdout);
      }
    }
  }
  std::printf(
      "\ntoday: %d runs, %.3f CPU-s per run, %.2f x real time per CPU second; solver iterations per step %.2f "
      "(max %d)\n",
      base.runs, base.cpu / base.runs, base.sim / base.cpu, base.iterations / base.runs, base.iterations_max);
  for (const std::string& name : a.variants) {
    const Sum& s = sums[name];
    std::printf(
        "%-12s %.3f CPU-s per run, %.2f x real time per CPU s, CPU ratio to today %s; solver iterations per "
        "step %.2f (max %d); metrics byte-equal %d/%d, half-mean answers equal %d/%d, all observers equal %d/%d, "
        "max |felt stiffness change| %.3g %%\n",
        name.c_str(), s.cpu / s.runs, s.sim / s.cpu, RatioInterval(s.ratios).c_str(), s.iterations / s.runs,
        s.iterations_max, s.identical, s.runs, s.answers_equal, s.runs, s.observers_equal, s.runs,
        100.0 * s.max_felt_rel);
  }
  // The study (3 subjects x 4 controllers x 4 samples x 20 trials) on 2
  // cores from today's per-run CPU time.
  const double study_min = 960.0 * (base.cpu / base.runs) / 2.0 / 60.0;
  std::printf("full study estimate (960 runs of %.1f s on 2 cores, today's per-run CPU time): %.1f min\n", a.duration,
              study_min);
  return 0;
}

}  // namespace
}  // namespace rtw::experiments

int main(int argc, char** argv) {
  try {
    return rtw::experiments::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "palpation_bench: %s\n", e.what());
    return 1;
  }
}
