// Gain optimisation (thesis 4.19), the alpha-curve (4.20) and the fidelity
// surfaces of Fig. 4.11 (rtw::teleop). See docs/teleop.md for the search.
// Inputs and results SI (gains kp N/m, kd N s/m); the search itself runs on
// the thesis's N/mm scale (teleop/design_scale.h), which keeps its grids and
// tolerances.
#ifndef RTW_TELEOP_DESIGN_H_
#define RTW_TELEOP_DESIGN_H_

#include <atomic>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtwin/teleop/two_port.h"

namespace rtw::teleop {

struct DesignOptions {
  int kp_points = 14;  // global grid over log kp
  int kd_points = 10;  // and log kd
  int starts = 3;      // local refinements from the best grid points
  int local_iterations = 60;
};

struct DesignResult {
  Architecture arch = Architecture::kPerr;
  double alpha = 0.0;
  Gains gains;        // N/m, N s/m, -, -
  Measures measures;  // exact, at `gains`
  bool feasible = false;  // false: `gains` is the least-violating point found
  long evaluations = 0;   // evaluations of the constraint norms
  double seconds = 0.0;
};

// maximise min_{Ze in set} ||W_s dZt/dZe||_2 subject to nominal stability,
// ||W_u T||inf <= 1, ||S W_p||inf <= 1. The fidelity is proportional to kf,
// so for each (kp, kd) the best kf is the largest stable one: found by
// bisection in log kf. Global: a log grid over (kp, kd); local: Nelder-Mead in
// (log kp, log kd) from the best grid points. alpha is used for kPff only
// (PERR: 0, KFF: 1).
DesignResult Design(const Model& m, Architecture arch, double alpha, const DesignOptions& opt = {});
// The design object of design.json: MeasuresJson, arch, alpha, gains
// {kp, kd, kf} (SI), "units": "SI", evaluations, seconds, a note if infeasible.
nlohmann::json DesignJson(const DesignResult& r);
// The unit of each number of DesignJson by its path in the design object
// (MeasuresUnitsJson, alpha "1", gains.kp "N/m", gains.kd "N s/m", gains.kf
// "1", seconds "s"): design.json's "designs_units" with "*." before each.
nlohmann::json DesignUnitsJson();

struct AlphaPoint {
  double alpha = 0;
  DesignResult design;
};
struct AlphaCurve {
  std::vector<AlphaPoint> points;
  double max_alpha = 0, max_fidelity = 0;
  std::string case_name;  // "perr_end", "kff_end" or "interior" (Fig. 4.7)
};
// `points` values of alpha evenly on [0, 1], run on `threads` threads;
// `progress` (optional) counts finished points.
AlphaCurve ComputeAlphaCurve(const Model& m, int points, int threads,
                             std::atomic<int>* progress = nullptr, const DesignOptions& opt = {});
// alpha_curve.json without its timing fields: "units" (the map of every
// number's unit, docs/formats.md "Units"), points, maximum, case.
nlohmann::json AlphaCurveJson(const AlphaCurve& c);

// f(kp, kf) and ||W_u T||inf (estimated) on log grids over the model's kp and
// kf ranges (Fig. 4.11), kd at its optimum for each point: the most faithful
// robustly stable kd of a 24-point log grid, else the least unstable one.
struct FidelitySurface {
  std::vector<double> kp, kf;  // N/m, -
  std::vector<std::vector<double>> fidelity, stability, kd;  // [i_kf][i_kp]; kd N s/m
};
FidelitySurface ComputeFidelitySurface(const Model& m, Architecture arch, double alpha, int n_kp,
                                       int n_kf, int threads);

}  // namespace rtw::teleop

#endif  // RTW_TELEOP_DESIGN_H_
