// The tissue fit: material parameters of the rig by least squares (Ceres) on force curves.
#include "rtwin/calibration/tissue.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "rtwin/calibration/identifiability.h"
#include "rtwin/src/base/csv.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/input_file.h"
#include "rtwin/src/base/text.h"
#include "rtwin/src/se3.h"
#include "rtwin/twin/model.h"

namespace rtw::calibration {
namespace {

using Clock = std::chrono::steady_clock;

// The rig is driven this far beyond the last fitted point: the fit range
// stays clear of the end of the ramp.
constexpr double kOvershoot = 1.15;

// Points of a curve inside (0, limit], at most `max_points`, evenly spread.
std::vector<int> PointsInRange(const ForceCurve& c, double limit, std::size_t max_points) {
  std::vector<int> in;
  for (std::size_t k = 0; k < c.displacement.size(); ++k) {
    if (c.displacement[k] > 0 && c.displacement[k] <= limit) in.push_back(static_cast<int>(k));
  }
  if (in.size() <= max_points) return in;
  std::vector<int> out;
  for (std::size_t k = 0; k < max_points; ++k) {
    out.push_back(in[(k * (in.size() - 1)) / (max_points - 1)]);
  }
  return out;
}

// All residuals (simulated - measured force, N) of the fit as one Ceres
// cost: parameters log(young), poisson, damping (one block each).
class TissueCost {
 public:
  TissueCost(const TissueRig& rig, const std::vector<const ForceCurve*>& curves,
             const std::vector<std::vector<int>>& points, double limit, int* simulations)
      : rig_(rig), curves_(curves), points_(points), limit_(limit), simulations_(simulations) {}

  int num_residuals() const {
    int n = 0;
    for (const auto& p : points_) n += static_cast<int>(p.size());
    return n;
  }

  bool operator()(double const* const* x, double* residual) const {
    TissueMaterial m;
    m.young = std::exp(x[0][0]);
    m.poisson = x[1][0];
    m.damping = x[2][0];
    RigCurve sim;
    try {
      sim = SimulateRig(rig_, m, kOvershoot * limit_);
    } catch (const std::exception&) {
      return false;  // unstable or out of range: Ceres shrinks the step
    }
    ++*simulations_;
    int r = 0;
    for (std::size_t c = 0; c < curves_.size(); ++c) {
      for (int k : points_[c]) {
        residual[r++] = InterpolateForce(sim, curves_[c]->displacement[k]) - curves_[c]->force[k];
      }
    }
    return true;
  }

 private:
  const TissueRig& rig_;
  std::vector<const ForceCurve*> curves_;
  std::vector<std::vector<int>> points_;
  double limit_;
  int* simulations_;
};

struct FitOutcome {
  double log_young = 0;
  double sigma_log_young = 0;
  ceres::TerminationType termination = ceres::FAILURE;
  bool covariance_ok = false;  // computed when asked for
  double cost = 0;
  int residuals = 0;
  int iterations = 0;
  std::string report;
};

// Least squares over the free parameters (the others constant).
FitOutcome Solve(const TissueRig& rig, const std::vector<const ForceCurve*>& curves,
                 const std::vector<std::vector<int>>& points, double limit, double x0[3],
                 const bool free[3], int* simulations, bool covariance, bool verbose) {
  auto* functor = new TissueCost(rig, curves, points, limit, simulations);
  const int nr = functor->num_residuals();
  ceres::NumericDiffOptions nd;
  nd.relative_step_size = 1e-4;
  auto* cost = new ceres::DynamicNumericDiffCostFunction<TissueCost, ceres::CENTRAL>(
      functor, ceres::TAKE_OWNERSHIP, nd);
  for (int k = 0; k < 3; ++k) cost->AddParameterBlock(1);
  cost->SetNumResiduals(nr);
  ceres::Problem problem;
  problem.AddResidualBlock(cost, nullptr, {x0, x0 + 1, x0 + 2});
  for (int k = 0; k < 3; ++k) {
    if (!free[k]) problem.SetParameterBlockConstant(x0 + k);
  }
  problem.SetParameterLowerBound(x0 + 1, 0, -0.99);
  problem.SetParameterUpperBound(x0 + 1, 0, 0.499);
  problem.SetParameterLowerBound(x0 + 2, 0, 0.0);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 30;
  so.function_tolerance = 1e-8;
  so.parameter_tolerance = 1e-8;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  FitOutcome out;
  out.log_young = x0[0];
  out.termination = summary.termination_type;
  out.cost = summary.final_cost;
  out.residuals = nr;
  out.iterations = static_cast<int>(summary.iterations.size());
  if (verbose) out.report = summary.FullReport();
  if (covariance && free[0]) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> pairs = {{x0, x0}};
    double c00 = 0;
    int n_free = free[0] + free[1] + free[2];
    out.covariance_ok = cov.Compute(pairs, &problem) && cov.GetCovarianceBlock(x0, x0, &c00);
    if (out.covariance_ok) {
      // Unit weights: rescale by the residual variance.
      const double s2 = nr > n_free ? 2 * summary.final_cost / (nr - n_free) : 0.0;
      out.sigma_log_young = std::sqrt(std::max(0.0, c00 * s2));
    }
  }
  return out;
}


// The rig of the whole measured range: a longer ramp for a curve beyond the
// fit range.
TissueRig FullRangeRig(const TissueRig& rig, double limit, double max_measured) {
  TissueRig full = rig;
  full.ramp_time = std::max(rig.ramp_time, rig.ramp_time * max_measured / limit / 3);
  return full;
}

// Before any simulation: whether the rig resolves the test and fits in
// bounded work (tissue.h), and the timestep of the fit (kRigCourant).
void CheckRigFits(TissueRig* rig, const TissueFitOptions& o, double limit, double max_measured,
                  double apparent_modulus) {
  const bool compression = rig->test == TissueTest::kCompression;
  if (!compression && rig->punch_size < rig->pad_size / rig->cells_xy * (1 - 1e-9)) {
    // Narrower than a cell, the punch presses one node: a point load whose
    // force depends on the mesh, not on the material.
    throw OptionError("punch_size",
                      fmt::format("{:g} m is narrower than one cell of the pad (pad_size / cells = {:g} m): the rig "
                                  "cannot resolve it; cells must be at least {} (cells is at most 16) or the punch "
                                  "wider",
                                  rig->punch_size, rig->pad_size / rig->cells_xy,
                                  static_cast<long long>(std::ceil(rig->pad_size / rig->punch_size - 1e-9))));
  }
  const double depth_limit = kMaxRigStrain * (compression ? rig->height : rig->pad_thickness);
  const char* depth_field = compression ? "height" : "pad_thickness";
  if (kOvershoot * limit > depth_limit) {
    throw OptionError(compression ? "max_strain" : "max_depth",
                      fmt::format("the fit range {:.4g} mm (simulated to {:.4g} mm) exceeds {:g}% of the {} ({:.4g} "
                                  "mm): the rig cannot press that deep",
                                  1e3 * limit, 1e3 * kOvershoot * limit, 100 * kMaxRigStrain,
                                  compression ? "specimen's height" : "pad's thickness",
                                  1e3 * (compression ? rig->height : rig->pad_thickness)));
  }
  if (kOvershoot * max_measured > depth_limit) {
    throw OptionError(depth_field,
                      fmt::format("{:.4g} m: the curve reaches {:.4g} mm (simulated to {:.4g} mm), beyond {:g}% of "
                                  "it; the rig cannot press that deep (is it the tested specimen's?)",
                                  compression ? rig->height : rig->pad_thickness, 1e3 * max_measured,
                                  1e3 * kOvershoot * max_measured, 100 * kMaxRigStrain));
  }
  // The timestep the solver follows (kRigCourant), for the stiffest material
  // the fit is likely to try.
  const double young = std::max(o.prior.young, apparent_modulus);
  const double wave_speed = std::sqrt(young / rig->density);
  rig->timestep = std::min(rig->timestep, kRigCourant * RigVertexSpacing(*rig) / wave_speed);
  const TissueRig full = FullRangeRig(*rig, limit, max_measured);
  const double vertices = RigVertices(*rig);
  const double work = vertices * std::max(RigSteps(*rig), RigSteps(full));
  if (work > kMaxRigVertexSteps) {
    const std::string what =
        fmt::format("{:g} vertices x {} steps ({:.3g} s ramp{} at a {:.3g} s timestep, for E {:.4g} kPa over a "
                    "{:.3g} mm vertex spacing) = {:.3g} vertex-steps per simulation, above the limit {:g}",
                    vertices, std::max(RigSteps(*rig), RigSteps(full)), full.ramp_time,
                    full.ramp_time > rig->ramp_time ? " to the curve's end" : "", rig->timestep, 1e-3 * young,
                    1e3 * RigVertexSpacing(*rig), work, kMaxRigVertexSteps);
    if (compression) {
      throw OptionError(rig->diameter < rig->height ? "diameter" : "height",
                        what + "; the specimen is too small for its stiffness (height, diameter)");
    }
    throw OptionError("cells", what + "; fewer cells, fewer layers (a thinner pad_thickness for its "
                                      "pad_size) or a shorter ramp_time");
  }
}

}  // namespace

std::array<ParameterRange, 3> TissueRanges() {
  std::array<ParameterRange, 3> r;
  r[0].lo = 100;
  r[0].hi = 100e6;
  r[0].unit = "Pa";
  r[0].why = "soft tissue and its phantoms: from softer than brain to stiffer than cartilage";
  r[1].lo = 0;
  r[1].hi = 0.499;
  r[1].hi_is_bound = true;
  r[1].why = "a tissue does not widen under tension; 0.499 is the solver's bound";
  r[2].lo = 0;
  r[2].lo_is_bound = true;
  r[2].hi = 1;
  r[2].unit = "s";
  r[2].why = "from the solver's bound 0 to 1 s, the prior's range";
  return r;
}

TissueFitResult FitTissue(const std::vector<ForceCurve>& curves, const TissueRig& rig_in,
                          const TissueFitOptions& o) {
  const auto t0 = Clock::now();
  const auto progress = [&](const std::string& s) {
    if (o.progress) o.progress(s);
  };
  if (curves.empty()) throw std::invalid_argument("tissue fit: no curves");
  TissueFitResult res;
  res.rig = rig_in;
  if (rig_in.test == TissueTest::kCompression) {
    // Specimen size from the files (they must agree), else the rig's.
    for (const ForceCurve& c : curves) {
      for (auto [value, field] : {std::pair{c.height, &res.rig.height},
                                  std::pair{c.diameter, &res.rig.diameter}}) {
        if (!value) continue;
        if (&c != &curves.front() && std::abs(*value - *field) > 1e-9) {
          throw std::invalid_argument(fmt::format(
              "{}: specimen size {} m differs from the other curves' {} m", c.name, *value,
              *field));
        }
        *field = *value;
      }
    }
  }
  // The real test's speed (for the rig's viscous stresses), from the curves.
  if (res.rig.test_rate == 0) {
    double sum = 0;
    int count = 0;
    for (const ForceCurve& c : curves) {
      if (c.rate && *c.rate > 0) {
        sum += *c.rate;
        ++count;
      }
    }
    if (count > 0) res.rig.test_rate = sum / count;
  }
  const bool compression = rig_in.test == TissueTest::kCompression;
  const double limit = compression ? o.max_strain * res.rig.height : o.max_depth;
  res.fit_range = limit;
  std::vector<const ForceCurve*> ptrs;
  std::vector<std::vector<int>> points;
  double sum_f2 = 0;
  double max_measured = 0;
  for (const ForceCurve& c : curves) {
    ptrs.push_back(&c);
    points.push_back(PointsInRange(c, limit, 120));
    if (points.back().size() < 3) {
      throw std::invalid_argument(fmt::format(
          "{}: fewer than 3 points with displacement in (0, {:.4g} mm] (the fit range)", c.name,
          1e3 * limit));
    }
    for (int k : points.back()) sum_f2 += c.force[k] * c.force[k];
    res.points += static_cast<int>(points.back().size());
    max_measured = std::max(max_measured, *std::max_element(c.displacement.begin(),
                                                            c.displacement.end()));
  }

  // Apparent stiffness of the measured small-range part (least-squares slope
  // with intercept), for the report and as the starting point.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (std::size_t c = 0; c < curves.size(); ++c) {
    for (int k : points[c]) {
      const double x = curves[c].displacement[k], y = curves[c].force[k];
      sx += x;
      sy += y;
      sxx += x * x;
      sxy += x * y;
      ++n;
    }
  }
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  const double area = compression ? kPi * res.rig.diameter * res.rig.diameter / 4
                                  : res.rig.punch_size * res.rig.punch_size;
  res.apparent_modulus =
      compression ? slope * res.rig.height / area : slope / res.rig.punch_size;

  CheckRigFits(&res.rig, o, limit, max_measured, res.apparent_modulus);

  // Start: scale the prior's simulated curve onto the data (force is
  // proportional to E in a displacement-controlled linear-elastic test).
  TissueMaterial start = o.prior;
  {
    const RigCurve sim = SimulateRig(res.rig, start, kOvershoot * limit);
    ++res.simulations;
    double num = 0, den = 0;
    for (std::size_t c = 0; c < curves.size(); ++c) {
      for (int k : points[c]) {
        const double f = InterpolateForce(sim, curves[c].displacement[k]);
        num += f * curves[c].force[k];
        den += f * f;
      }
    }
    if (den > 0 && num > 0) start.young *= num / den;
  }
  progress(fmt::format("tissue: {} curve(s), {} points up to {:.3g} mm; start E = {:.4g} kPa",
                       curves.size(), res.points, 1e3 * limit, 1e-3 * start.young));

  // Identifiability: sensitivity of the fitted curve to each parameter over
  // its prior range (finite differences), then the rank of the rest.
  double x[3] = {std::log(start.young), start.poisson, start.damping};
  const double range[3] = {1.0, 0.05, std::max(start.damping, 1e-4)};
  TissueCost cost(res.rig, ptrs, points, limit, &res.simulations);
  const int nr = cost.num_residuals();
  Eigen::MatrixXd J(nr, 3);
  {
    const double steps[3] = {1e-3, 5e-3, 0.1 * range[2]};
    for (int p = 0; p < 3; ++p) {
      double xp[3] = {x[0], x[1], x[2]}, xm[3] = {x[0], x[1], x[2]};
      xp[p] += steps[p];
      xm[p] -= steps[p];
      if (p == 1) xp[1] = std::min(xp[1], 0.499);
      std::vector<double> rp(nr), rm(nr);
      const double* bp[3] = {xp, xp + 1, xp + 2};
      const double* bm[3] = {xm, xm + 1, xm + 2};
      if (!cost(bp, rp.data()) || !cost(bm, rm.data())) {
        throw std::runtime_error("tissue fit: the rig failed around the starting material");
      }
      for (int i = 0; i < nr; ++i) J(i, p) = (rp[i] - rm[i]) / (xp[p] - xm[p]) * range[p];
    }
  }
  const char* names[3] = {"young_modulus", "poisson", "damping"};
  double sens[3];
  double max_sens = 0;
  const double rms_f = std::sqrt(sum_f2 / nr);
  for (int p = 0; p < 3; ++p) {
    sens[p] = J.col(p).norm() / std::sqrt(static_cast<double>(nr)) / std::max(rms_f, 1e-12);
    max_sens = std::max(max_sens, sens[p]);
  }
  std::vector<int> order, excluded;
  for (int p = 0; p < 3; ++p) {
    (sens[p] >= o.sensitivity_threshold * max_sens ? order : excluded).push_back(p);
  }
  // A second parameter must change the curve's shape, not just its scale:
  // columns closer than this (relative singular value) are confounded.
  const IdentifiabilityReport ident =
      AnalyzeIdentifiability(J, order, excluded, o.rank_tolerance);
  bool free[3] = {false, false, false};
  for (int p : ident.estimated) free[p] = true;
  progress(fmt::format("tissue: relative sensitivity E {:.3g}, poisson {:.3g}, damping {:.3g}; "
                       "estimating {}{}{}",
                       sens[0], sens[1], sens[2], free[0] ? "E " : "", free[1] ? "poisson " : "",
                       free[2] ? "damping" : ""));

  // The joint fit.
  const FitOutcome fit = Solve(res.rig, ptrs, points, limit, x, free, &res.simulations,
                               /*covariance=*/true, o.verbose);
  res.iterations = fit.iterations;
  res.termination = fit.termination;
  res.ceres_report = fit.report;
  res.material = {std::exp(x[0]), x[1], x[2]};
  res.rms_residual = std::sqrt(2 * fit.cost / fit.residuals);
  res.rms_relative = res.rms_residual / std::max(rms_f, 1e-12);
  res.sigma_fit = res.material.young * fit.sigma_log_young;

  // Per-curve moduli (between-test scatter) when there are several curves.
  if (curves.size() > 1 && free[0]) {
    for (std::size_t c = 0; c < curves.size(); ++c) {
      double xc[3] = {x[0], x[1], x[2]};
      const bool only_e[3] = {true, false, false};
      const FitOutcome fc = Solve(res.rig, {ptrs[c]}, {points[c]}, limit, xc, only_e,
                                  &res.simulations, false, false);
      res.iterations += fc.iterations;
      res.young_per_curve.push_back(std::exp(xc[0]));
    }
    const double mean = std::accumulate(res.young_per_curve.begin(), res.young_per_curve.end(),
                                        0.0) /
                        res.young_per_curve.size();
    double var = 0;
    for (double e : res.young_per_curve) var += (e - mean) * (e - mean);
    var /= static_cast<double>(res.young_per_curve.size() - 1);
    res.sigma_source = "between_curves";
    const double between = std::sqrt(var / res.young_per_curve.size());
    // Report the larger of the two (the residual-based one ignores the
    // test-to-test variation; the between-curve one is noisy for few curves).
    res.parameters.push_back({names[0], res.material.young, o.prior.young,
                              std::max(between, res.sigma_fit), true, sens[0]});
  } else {
    res.sigma_source = "residual_variance";
    res.parameters.push_back({names[0], res.material.young, o.prior.young,
                              free[0] ? std::optional<double>(res.sigma_fit) : std::nullopt,
                              free[0], sens[0]});
  }
  const double values[3] = {res.material.young, res.material.poisson, res.material.damping};
  const double priors[3] = {o.prior.young, o.prior.poisson, o.prior.damping};
  for (int p = 1; p < 3; ++p) {
    res.parameters.push_back({names[p], values[p], priors[p], std::nullopt, free[p], sens[p]});
  }
  // Is the answer usable (calibration/fit_status.h)? The identifiability
  // above chose the estimated set; a covariance that cannot be computed at
  // the solution says it is not identifiable there.
  AssessConvergence(res.termination, res.iterations, &res.fit);
  if (free[0] && !fit.covariance_ok) {
    // No estimate has a sigma.
    FitReason reason;
    reason.kind = FitStatus::kRankDeficient;
    for (int p = 0; p < 3; ++p) {
      if (free[p]) reason.parameters.push_back(names[p]);
    }
    reason.message =
        "the covariance of the estimates cannot be computed (ceres::Covariance: the information "
        "matrix is rank deficient)";
    res.fit.Add(reason);
  }
  const std::array<ParameterRange, 3> ranges = TissueRanges();
  for (int p = 0; p < 3; ++p) {
    const std::optional<double>& sigma = res.parameters[p].sigma;
    if (free[p]) {
      AssessRange(names[p], values[p], ranges[p], &res.fit, sigma ? *sigma : std::nan(""));
    }
  }

  // The whole measured range with the fitted material: the large-strain
  // mismatch.
  const TissueRig full = FullRangeRig(res.rig, limit, max_measured);
  res.simulated = SimulateRig(full, res.material, kOvershoot * max_measured);
  ++res.simulations;
  double s2 = 0, ratio = 0;
  int nl = 0;
  for (const ForceCurve& c : curves) {
    double best_x = 0;
    for (std::size_t k = 0; k < c.displacement.size(); ++k) {
      const double xk = c.displacement[k];
      if (xk <= limit || c.force[k] <= 0) continue;
      const double f = InterpolateForce(res.simulated, xk);
      s2 += std::pow((c.force[k] - f) / c.force[k], 2);
      ++nl;
      if (xk > best_x) {
        best_x = xk;
        ratio = c.force[k] / f;
      }
    }
  }
  if (nl > 0) {
    res.large_strain_rms_relative = std::sqrt(s2 / nl);
    res.large_strain_ratio_at_max = ratio;
    res.large_strain_range[0] = limit;
    res.large_strain_range[1] = max_measured;
  }
  res.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  progress(fmt::format("tissue: E = {:.4g} kPa, rms residual {:.3g} N ({:.2g}%), {} simulations "
                       "in {:.2f} s",
                       1e-3 * res.material.young, res.rms_residual, 100 * res.rms_relative,
                       res.simulations, res.seconds));
  return res;
}

nlohmann::json TissueReportJson(const TissueFitResult& r, const std::vector<ForceCurve>& curves) {
  using nlohmann::json;
  json j;
  j["command"] = "rtwin calibrate tissue";
  AddFitStatusJson(r.fit, &j);
  const bool compression = r.rig.test == TissueTest::kCompression;
  // The unit of every number (docs/formats.md, "Units"); a reason's value
  // is its parameter's.
  const std::map<std::string, std::string> parameter_unit = {
      {"young_modulus", "Pa"}, {"poisson", "1"}, {"damping", "s"}};
  j["units"] = {{"young_modulus.value", "Pa"},
                {"young_modulus.sigma", "Pa"},
                {"young_modulus.prior", "Pa"},
                {"young_modulus.sigma_residual", "Pa"},
                {"young_modulus.per_curve", "Pa"},
                {"poisson.value", "1"},
                {"poisson.sigma", "1"},
                {"poisson.prior", "1"},
                {"damping.value", "s"},
                {"damping.sigma", "s"},
                {"damping.prior", "s"},
                {"*.relative_sensitivity", "1"},
                {"residual_rms", "N"},
                {"residual_rms_relative", "1"},
                {"points", "count"},
                {"fit_range.max", compression ? "1" : "m"},
                {"large_strain.rms_relative_error", "1"},
                {"large_strain.measured_over_simulated_at_max", "1"},
                {compression ? "apparent_modulus_linear" : "apparent_modulus_punch", "Pa"},
                {"rig.height", "m"},
                {"rig.diameter", "m"},
                {"rig.pad_size", "m"},
                {"rig.pad_thickness", "m"},
                {"rig.punch_size", "m"},
                {"rig.cells", "count"},
                {"rig.density", "kg/m^3"},
                {"rig.ramp_time", "s"},
                {"rig.test_rate", "m/s"},
                {"rig.timestep", "s"},
                {"solver.seconds", "s"},
                {"solver.simulations", "count"}};
  for (json& reason : j["reasons"]) {
    const json& names = reason["parameters"];
    if (reason["value"].is_number() && names.size() == 1 && parameter_unit.count(names[0].get<std::string>())) {
      reason["units"] = {{"value", parameter_unit.at(names[0].get<std::string>())}};
    }
  }
  j["test"] = compression ? "compression" : "indentation";
  json files = json::array();
  for (const ForceCurve& c : curves) files.push_back(c.name);
  j["curves"] = files;
  for (const TissueParameter& p : r.parameters) {
    json e;
    e["value"] = p.value;
    e["sigma"] = p.sigma ? json(*p.sigma) : json(nullptr);
    e["prior"] = p.prior;
    e["identifiable"] = p.identifiable;
    e["status"] = ParameterStatusName(r.fit, p.name, p.identifiable, false);
    e["relative_sensitivity"] = p.sensitivity;
    j[p.name] = e;
  }
  j["young_modulus"]["sigma_source"] = r.sigma_source;
  j["young_modulus"]["sigma_residual"] = r.sigma_fit;
  j["young_modulus"]["per_curve"] = r.young_per_curve;
  j["residual_rms"] = r.rms_residual;
  j["residual_rms_relative"] = r.rms_relative;
  j["points"] = r.points;
  j["fit_range"] = {{"quantity", compression ? "engineering_strain" : "depth_m"},
                    {"max", compression ? r.fit_range / r.rig.height : r.fit_range},
                    {"max_displacement_m", r.fit_range}};
  j["large_strain"] = {{"range_m", {r.large_strain_range[0], r.large_strain_range[1]}},
                       {"rms_relative_error", r.large_strain_rms_relative},
                       {"measured_over_simulated_at_max", r.large_strain_ratio_at_max}};
  j[compression ? "apparent_modulus_linear" : "apparent_modulus_punch"] = r.apparent_modulus;
  j["rig"] = {{"height", r.rig.height},
              {"diameter", r.rig.diameter},
              {"pad_size", r.rig.pad_size},
              {"pad_thickness", r.rig.pad_thickness},
              {"punch_size", r.rig.punch_size},
              {"cells", {r.rig.cells_xy, r.rig.cells_xy, r.rig.cells_z}},
              {"density", r.rig.density},
              {"ramp_time", r.rig.ramp_time},
              {"test_rate", r.rig.test_rate},
              {"timestep", r.rig.timestep}};
  j["solver"] = {{"iterations", r.iterations},
                 {"simulations", r.simulations},
                 {"seconds", r.seconds},
                 {"termination", ceres::TerminationTypeToString(r.termination)},
                 {"converged", r.termination == ceres::CONVERGENCE}};
  return j;
}

nlohmann::json TissuePlotJson(const TissueFitResult& r, const std::vector<ForceCurve>& curves,
                              const std::string& title) {
  using nlohmann::json;
  json j;
  j["title"] = title;
  j["xlabel"] = r.rig.test == TissueTest::kCompression ? "compression (mm)" : "depth (mm)";
  j["ylabel"] = "force (N)";
  j["units"] = {{"measured.force", "N"}, {"simulated.force", "N"}};
  j["fit_range_mm"] = 1e3 * r.fit_range;
  json measured = json::array();
  for (const ForceCurve& c : curves) {
    json m;
    m["name"] = c.name;
    std::vector<double> x, f;
    const std::size_t stride = std::max<std::size_t>(1, c.displacement.size() / 400);
    for (std::size_t k = 0; k < c.displacement.size(); k += stride) {
      x.push_back(1e3 * c.displacement[k]);
      f.push_back(c.force[k]);
    }
    m["x_mm"] = x;
    m["force"] = f;
    measured.push_back(m);
  }
  j["measured"] = measured;
  std::vector<double> x, f;
  const std::size_t stride = std::max<std::size_t>(1, r.simulated.displacement.size() / 400);
  for (std::size_t k = 0; k < r.simulated.displacement.size(); k += stride) {
    x.push_back(1e3 * r.simulated.displacement[k]);
    f.push_back(r.simulated.force[k]);
  }
  j["simulated"] = {{"name", fmt::format("MuJoCo flex, E = {:.4g} kPa", 1e-3 * r.material.young)},
                    {"x_mm", x},
                    {"force", f}};
  return j;
}

}  // namespace rtw::calibration
