#include "rtwin/teleop/design.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "rtwin/src/base/json_file.h"
#include "rtwin/control/norms.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/parallel.h"
#include "rtwin/teleop/design_scale.h"

namespace rtw::teleop {
namespace {

// The search keeps this margin below 1 on its estimated norms, so that the
// exact norms of its answer are <= 1.
constexpr double kLimit = 1.0 - 1e-6;

double LogLerp(double lo, double hi, int i, int n) {
  return n <= 1 ? std::sqrt(lo * hi) : lo * std::pow(hi / lo, static_cast<double>(i) / (n - 1));
}

// Everything the search knows about one (kp, kd).
struct Candidate {
  double kp = 0, kd = 0, kf = 0;
  double tracking = 0;
  double fid_per_kf = 0;  // worst-case fidelity at kf = 1
  double objective = 0;   // to minimise: -fidelity if feasible, else 1e3 + violation
  double violation = 0;
  bool feasible = false;
};

// The search runs on the core's scale (design_scale.h): `m_` and every kp,
// kd here are N/mm, N s/mm.
class Searcher {
 public:
  Searcher(const Model& m, double alpha) : m_(m), alpha_(alpha), peaks_(m) {}

  double RobustNorm(double kp, double kd, double kf) {
    ++evaluations_;
    return peaks_.RobustStability(Gains{kp, kd, kf, alpha_});
  }

  Candidate At(double kp, double kd) {
    Candidate c;
    c.kp = kp;
    c.kd = kd;
    ++evaluations_;
    c.tracking = peaks_.Tracking(Gains{kp, kd, 1.0, alpha_});
    const double track_excess = std::max(0.0, c.tracking - kLimit);
    // The largest kf in [kf_min, kf_max] with ||W_u T|| <= 1 (bisection in log kf).
    double lo = m_.kf_min, hi = m_.kf_max;
    const double r_lo = RobustNorm(kp, kd, lo);
    double stab_excess = 0.0;
    if (!(r_lo <= kLimit)) {
      c.kf = lo;
      stab_excess = std::isfinite(r_lo) ? r_lo - kLimit : 10.0;
    } else if (RobustNorm(kp, kd, hi) <= kLimit) {
      c.kf = hi;
    } else {
      while (std::log(hi / lo) > 2e-3) {
        const double mid = std::sqrt(lo * hi);
        (RobustNorm(kp, kd, mid) <= kLimit ? lo : hi) = mid;
      }
      c.kf = lo;
    }
    double worst = std::numeric_limits<double>::infinity();
    for (double k : core::FidelitySetStiffnesses(m_)) {
      worst = std::min(worst, core::Fidelity(m_, Gains{kp, kd, 1.0, alpha_}, Impedance{k, m_.fid_tau}));
    }
    c.fid_per_kf = worst;
    c.violation = track_excess + stab_excess;
    c.feasible = c.violation == 0.0;
    c.objective = c.feasible ? -c.kf * worst : 1e3 + c.violation;
    return c;
  }

  // Nelder-Mead in (log kp, log kd), clamped to the box.
  Candidate Refine(const Candidate& start, double step_kp, double step_kd, int iterations) {
    auto eval = [&](const Eigen::Vector2d& x) {
      const double kp = std::clamp(std::exp(x[0]), m_.kp_min, m_.kp_max);
      const double kd = std::clamp(std::exp(x[1]), m_.kd_min, m_.kd_max);
      return At(kp, kd);
    };
    std::vector<Eigen::Vector2d> xs = {{std::log(start.kp), std::log(start.kd)}};
    xs.push_back(xs[0] + Eigen::Vector2d(step_kp, 0));
    xs.push_back(xs[0] + Eigen::Vector2d(0, step_kd));
    std::vector<Candidate> cs = {start, eval(xs[1]), eval(xs[2])};
    for (int it = 0; it < iterations; ++it) {
      std::vector<int> idx = {0, 1, 2};
      std::sort(idx.begin(), idx.end(), [&](int a, int b) { return cs[a].objective < cs[b].objective; });
      std::vector<Eigen::Vector2d> x2 = {xs[idx[0]], xs[idx[1]], xs[idx[2]]};
      std::vector<Candidate> c2 = {cs[idx[0]], cs[idx[1]], cs[idx[2]]};
      xs = x2;
      cs = c2;
      if ((xs[2] - xs[0]).norm() < 1e-3 && (xs[1] - xs[0]).norm() < 1e-3) break;
      const Eigen::Vector2d centroid = 0.5 * (xs[0] + xs[1]);
      const Eigen::Vector2d xr = centroid + (centroid - xs[2]);
      const Candidate cr = eval(xr);
      if (cr.objective < cs[0].objective) {
        const Eigen::Vector2d xe = centroid + 2.0 * (centroid - xs[2]);
        const Candidate ce = eval(xe);
        if (ce.objective < cr.objective) {
          xs[2] = xe;
          cs[2] = ce;
        } else {
          xs[2] = xr;
          cs[2] = cr;
        }
      } else if (cr.objective < cs[1].objective) {
        xs[2] = xr;
        cs[2] = cr;
      } else {
        const Eigen::Vector2d xc = centroid + 0.5 * (xs[2] - centroid);
        const Candidate cc = eval(xc);
        if (cc.objective < cs[2].objective) {
          xs[2] = xc;
          cs[2] = cc;
        } else {
          for (int k = 1; k < 3; ++k) {
            xs[k] = xs[0] + 0.5 * (xs[k] - xs[0]);
            cs[k] = eval(xs[k]);
          }
        }
      }
    }
    int best = 0;
    for (int k = 1; k < 3; ++k) {
      if (cs[k].objective < cs[best].objective) best = k;
    }
    return cs[best];
  }

  long evaluations() const { return evaluations_; }

 private:
  const Model& m_;
  double alpha_;
  core::PeakEstimator peaks_;
  long evaluations_ = 0;
};

}  // namespace

DesignResult Design(const Model& m_si, Architecture arch, double alpha, const DesignOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  // The search and the exact evaluation on the core's scale; the result back in SI.
  const Model m = core::ToCore(m_si);
  DesignResult r;
  r.arch = arch;
  r.alpha = arch == Architecture::kPerr ? 0.0 : arch == Architecture::kKff ? 1.0 : alpha;
  if (!(r.alpha >= 0.0 && r.alpha <= 1.0)) throw std::invalid_argument("alpha must be in [0, 1]");
  Searcher s(m, r.alpha);
  std::vector<Candidate> grid;
  for (int i = 0; i < opt.kp_points; ++i) {
    for (int j = 0; j < opt.kd_points; ++j) {
      grid.push_back(s.At(LogLerp(m.kp_min, m.kp_max, i, opt.kp_points), LogLerp(m.kd_min, m.kd_max, j, opt.kd_points)));
    }
  }
  std::sort(grid.begin(), grid.end(), [](const Candidate& a, const Candidate& b) { return a.objective < b.objective; });
  const double step_kp = std::log(m.kp_max / m.kp_min) / std::max(1, opt.kp_points - 1);
  const double step_kd = std::log(m.kd_max / m.kd_min) / std::max(1, opt.kd_points - 1);
  Candidate best = grid.front();
  for (int k = 0; k < std::min<int>(opt.starts, static_cast<int>(grid.size())); ++k) {
    const Candidate c = s.Refine(grid[k], 0.5 * step_kp, 0.5 * step_kd, opt.local_iterations);
    if (c.objective < best.objective) best = c;
  }
  Gains gains{best.kp, best.kd, best.kf, r.alpha};
  Measures measures = core::Evaluate(m, gains);
  // The search used grid estimates (lower bounds): if the exact robust norm
  // is above 1, back kf off along the ray by bisection on the exact norm.
  if (best.feasible && !measures.feasible && measures.tracking <= 1.0) {
    double lo = best.kf * 0.5, hi = best.kf;
    for (int k = 0; k < 20 && !core::Evaluate(m, Gains{best.kp, best.kd, lo, r.alpha}).feasible; ++k) lo *= 0.5;
    for (int k = 0; k < 12; ++k) {
      const double mid = std::sqrt(lo * hi);
      (core::Evaluate(m, Gains{best.kp, best.kd, mid, r.alpha}).feasible ? lo : hi) = mid;
    }
    gains.kf = lo;
    measures = core::Evaluate(m, gains);
  }
  r.gains = core::FromCore(gains);
  r.measures = core::FromCore(measures);
  r.feasible = r.measures.feasible;
  r.evaluations = s.evaluations();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

nlohmann::json DesignJson(const DesignResult& r) {
  nlohmann::json j = MeasuresJson(r.measures);
  j["arch"] = ArchitectureName(r.arch);
  j["alpha"] = r.alpha;
  j["gains"] = {{"kp", r.gains.kp}, {"kd", r.gains.kd}, {"kf", r.gains.kf}};
  j["units"] = "SI";
  j["evaluations"] = r.evaluations;
  j["seconds"] = r.seconds;
  if (!r.feasible) j["note"] = "no feasible gains found: these are the least-violating gains of the search";
  RequireFiniteJson(j, fmt::format("teleop design {}", ArchitectureName(r.arch)));
  return j;
}

nlohmann::json DesignUnitsJson() {
  nlohmann::json u = MeasuresUnitsJson();
  u.update(nlohmann::json{{"alpha", "1"}, {"gains.kp", "N/m"}, {"gains.kd", "N s/m"}, {"gains.kf", "1"}, {"seconds", "s"}});
  return u;
}

namespace {
// Every index of [0, n) once, from `threads` workers.
template <typename F>
void ParallelFor(int n, int threads, F&& f) {
  ParallelForEach(n, threads, [&](int /*worker*/, std::int64_t i) { f(static_cast<int>(i)); });
}
}  // namespace

AlphaCurve ComputeAlphaCurve(const Model& m, int points, int threads, std::atomic<int>* progress,
                             const DesignOptions& opt) {
  if (points < 2 || points > 1001) throw OptionError("points", fmt::format("must be in [2, 1001] (got {})", points));
  if (threads < 1 || threads > 256) throw OptionError("threads", fmt::format("must be in [1, 256] (got {})", threads));
  AlphaCurve c;
  c.points.resize(points);
  ParallelFor(points, threads, [&](int i) {
    const double a = static_cast<double>(i) / (points - 1);
    c.points[i].alpha = a;
    c.points[i].design = Design(m, Architecture::kPff, a, opt);
    if (progress) progress->fetch_add(1);
  });
  int best = -1;
  for (int i = 0; i < points; ++i) {
    const auto& d = c.points[i].design;
    if (!d.feasible) continue;
    if (best < 0 || d.measures.fidelity_worst > c.points[best].design.measures.fidelity_worst) best = i;
  }
  if (best < 0) {
    c.case_name = "infeasible";
    return c;
  }
  c.max_alpha = c.points[best].alpha;
  c.max_fidelity = c.points[best].design.measures.fidelity_worst;
  c.case_name = best == 0 ? "perr_end" : best == points - 1 ? "kff_end" : "interior";
  return c;
}

nlohmann::json AlphaCurveJson(const AlphaCurve& c) {
  nlohmann::json pts = nlohmann::json::array();
  for (const auto& p : c.points) {
    const auto& d = p.design;
    pts.push_back({{"alpha", p.alpha},
                   {"fidelity_worst", d.measures.fidelity_worst},
                   {"gains", {{"kp", d.gains.kp}, {"kd", d.gains.kd}, {"kf", d.gains.kf}}},
                   {"feasible", d.feasible},
                   {"robust_stability", std::isfinite(d.measures.robust_stability) ? nlohmann::json(d.measures.robust_stability) : nlohmann::json(nullptr)},
                   {"tracking", d.measures.tracking},
                   {"seconds", d.seconds}});
  }
  const nlohmann::json m = MeasuresUnitsJson();
  const nlohmann::json units = {{"points.alpha", "1"},
                                {"points.fidelity_worst", m["fidelity_worst"]},
                                {"points.gains.kp", "N/m"},
                                {"points.gains.kd", "N s/m"},
                                {"points.gains.kf", "1"},
                                {"points.robust_stability", m["robust_stability"]},
                                {"points.tracking", m["tracking"]},
                                {"points.seconds", "s"},
                                {"maximum.alpha", "1"},
                                {"maximum.fidelity_worst", m["fidelity_worst"]},
                                {"seconds", "s"}};
  nlohmann::json j = {{"units", units},
                      {"points", pts},
                      {"maximum", {{"alpha", c.max_alpha}, {"fidelity_worst", c.max_fidelity}}},
                      {"case", c.case_name}};
  RequireFiniteJson(j, "teleop alpha-curve");
  return j;
}

FidelitySurface ComputeFidelitySurface(const Model& m_si, Architecture arch, double alpha, int n_kp,
                                       int n_kf, int threads) {
  // On the core's scale; kp and kd back to SI at the end.
  const Model m = core::ToCore(m_si);
  const double a = arch == Architecture::kPerr ? 0.0 : arch == Architecture::kKff ? 1.0 : alpha;
  FidelitySurface fs;
  for (int i = 0; i < n_kp; ++i) fs.kp.push_back(LogLerp(m.kp_min, m.kp_max, i, n_kp));
  for (int i = 0; i < n_kf; ++i) fs.kf.push_back(LogLerp(m.kf_min, m.kf_max, i, n_kf));
  fs.fidelity.assign(n_kf, std::vector<double>(n_kp));
  fs.stability = fs.kd = fs.fidelity;
  // The fidelity is kf * f1(kp, kd). For each (kp, kf) kd is chosen on a log
  // grid: the largest fidelity among the robustly stable kd, or, if none is,
  // the kd with the smallest ||W_u T||inf (then the point is unstable).
  const int n_kd = 24;
  std::vector<double> kds;
  for (int k = 0; k < n_kd; ++k) kds.push_back(LogLerp(m.kd_min, m.kd_max, k, n_kd));
  std::vector<std::vector<double>> f1(n_kp, std::vector<double>(n_kd));
  ParallelFor(n_kp * n_kd, threads, [&](int idx) {
    const int i = idx / n_kd, k = idx % n_kd;
    double worst = std::numeric_limits<double>::infinity();
    for (double ke : core::FidelitySetStiffnesses(m)) {
      worst = std::min(worst, core::Fidelity(m, Gains{fs.kp[i], kds[k], 1.0, a}, Impedance{ke, m.fid_tau}));
    }
    f1[i][k] = worst;
  });
  const core::PeakEstimator peaks(m);
  ParallelFor(n_kp * n_kf, threads, [&](int idx) {
    const int i = idx % n_kp, j = idx / n_kp;
    int best = -1, least = 0;
    double best_f = -1.0, least_rs = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n_kd; ++k) {
      const double rs = peaks.RobustStability(Gains{fs.kp[i], kds[k], fs.kf[j], a});
      if (rs <= 1.0 && fs.kf[j] * f1[i][k] > best_f) {
        best_f = fs.kf[j] * f1[i][k];
        best = k;
      }
      if (rs < least_rs) {
        least_rs = rs;
        least = k;
      }
    }
    const int k = best >= 0 ? best : least;
    fs.kd[j][i] = kds[k];
    fs.fidelity[j][i] = fs.kf[j] * f1[i][k];
    fs.stability[j][i] = peaks.RobustStability(Gains{fs.kp[i], kds[k], fs.kf[j], a});
  });
  for (double& v : fs.kp) v = core::PerLengthFromCore(v);
  for (auto& row : fs.kd) {
    for (double& v : row) v = core::PerLengthFromCore(v);
  }
  return fs;
}

}  // namespace rtw::teleop
