#include "rtwin/calibration/kinematic_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/SVD>
#include <ceres/ceres.h>
#include <fmt/format.h>

#include "rtwin/calibration/marker_cost.h"
#include "rtwin/calibration/statistics.h"
#include "rtwin/src/base/errors.h"

namespace rtw::calibration {
namespace {

using Clock = std::chrono::steady_clock;

ceres::LossFunction* MakeLoss(LossType type, double scale) {
  switch (type) {
    case LossType::kNone: return nullptr;
    case LossType::kHuber: return new ceres::HuberLoss(scale);
    case LossType::kCauchy: return new ceres::CauchyLoss(scale);
  }
  return nullptr;
}

// Which tangent coordinates of each block are free.
using FreeMask = std::array<bool, kNumTangent>;

struct Problem {
  std::unique_ptr<ceres::Problem> problem;
  std::vector<ceres::ResidualBlockId> residuals;
  std::vector<double*> blocks;
};

// Builds the problem over the given residuals (owned by the caller: they keep
// their warm starts and Jacobian caches from one stage to the next) with the
// free coordinates in `free`.
Problem BuildProblem(const std::vector<MarkerCost*>& costs, ParameterBlocks* b,
                     const FreeMask& free, LossType loss, double loss_scale) {
  Problem P;
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  P.problem = std::make_unique<ceres::Problem>(po);
  for (int k = 0; k < kNumBlocks; ++k) P.blocks.push_back(b->block(k));
  for (MarkerCost* c : costs) {
    P.residuals.push_back(
        P.problem->AddResidualBlock(c, MakeLoss(loss, loss_scale), P.blocks));
  }
  const auto& tangents = TangentParameters();
  for (int blk = 0; blk < kNumBlocks; ++blk) {
    std::vector<int> constant;
    for (int t = 0; t < kNumTangent; ++t) {
      if (tangents[t].block == blk && !free[t]) constant.push_back(tangents[t].index);
    }
    double* x = b->block(blk);
    if (blk == kRegistrationQ) {
      P.problem->SetManifold(x, new ceres::EigenQuaternionManifold());
      if (!constant.empty()) P.problem->SetParameterBlockConstant(x);
      continue;
    }
    if (static_cast<int>(constant.size()) == kBlockSize[blk]) {
      P.problem->SetParameterBlockConstant(x);
    } else if (!constant.empty()) {
      P.problem->SetManifold(x, new ceres::SubsetManifold(kBlockSize[blk], constant));
    }
  }
  return P;
}

struct SolveStats {
  int iterations = 0;
  ceres::TerminationType termination = ceres::FAILURE;
  std::string report;
};

// One progress line per Ceres iteration (KinematicCalibrationOptions::
// solver_progress).
class IterationLines : public ceres::IterationCallback {
 public:
  explicit IterationLines(const std::function<void(const std::string&)>& progress) : progress_(progress) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    progress_(fmt::format("ceres: iteration {:3d} cost {:.6e} |gradient| {:.3e} |step| {:.3e} radius {:.3e}{}",
                          s.iteration, s.cost, s.gradient_max_norm, s.step_norm, s.trust_region_radius,
                          s.step_is_successful ? "" : " (step rejected)"));
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const std::function<void(const std::string&)>& progress_;
};

// `tolerance`: Ceres' function and parameter tolerances (looser for the
// stages that only initialise the next one).
SolveStats Solve(ceres::Problem* problem, const KinematicCalibrationOptions& o,
                 double tolerance) {
  ceres::Solver::Options so;
  // 47 parameters, thousands of residuals: the normal equations are far
  // cheaper than a QR of the Jacobian, and Jacobi scaling keeps them well
  // conditioned (condition number of the scaled Jacobian ~1e4).
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  so.max_num_iterations = o.max_iterations;
  so.num_threads = o.num_threads;
  // Start close to Gauss-Newton: the default radius (1e4) damps the weakly
  // identifiable directions for many iterations.
  so.initial_trust_region_radius = 1e10;
  so.function_tolerance = tolerance;
  so.parameter_tolerance = tolerance;
  so.gradient_tolerance = 1e-12;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  // Ceres' iteration lines through the progress callback, never stdout.
  IterationLines lines(o.progress);
  if (o.solver_progress && o.progress) so.callbacks.push_back(&lines);
  ceres::Solver::Summary summary;
  ceres::Solve(so, problem, &summary);
  SolveStats s;
  s.iterations = static_cast<int>(summary.iterations.size());
  s.termination = summary.termination_type;
  if (o.verbose) s.report = summary.FullReport();
  return s;
}

// Dense whitened Jacobian (rows: residuals, columns: kNumTangent tangent
// coordinates), every coordinate free, no loss function.
Eigen::MatrixXd TangentJacobian(const std::vector<MarkerCost*>& costs, ParameterBlocks b) {
  FreeMask all;
  all.fill(true);
  Problem P = BuildProblem(costs, &b, all, LossType::kNone, 1);
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = P.blocks;
  eo.apply_loss_function = false;
  ceres::CRSMatrix crs;
  double cost = 0;
  if (!P.problem->Evaluate(eo, &cost, nullptr, nullptr, &crs)) {
    throw std::runtime_error("calibration: Jacobian evaluation failed");
  }
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) J(r, crs.cols[k]) = crs.values[k];
  }
  return J;
}

// Squared whitened residual norm of each sample (inf when the FK fails).
std::vector<double> SampleChi2(const KinematicParameters& p,
                               const std::vector<RecordingSample>& samples, bool orientation,
                               double sp, double sr) {
  std::vector<double> out;
  std::array<double, 3> warm{0, 0, 0};
  for (const RecordingSample& s : samples) {
    Pose<double> X;
    if (!PredictMarker(p, s, &X, &warm)) {
      out.push_back(std::numeric_limits<double>::infinity());
      continue;
    }
    double d2 = (X.p - s.X_XM->p).squaredNorm() / (sp * sp);
    if (orientation) {
      const double a = RotationDistance(X.R, s.X_XM->R);
      d2 += a * a / (sr * sr);
    }
    out.push_back(d2);
  }
  return out;
}

// Rigid fit b = R a + t (Kabsch/Horn) over the pairs with weight 1.
Pose<double> FitRigid(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                      const std::vector<bool>& use) {
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  int n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!use[i]) continue;
    ca += a[i];
    cb += b[i];
    ++n;
  }
  ca /= n;
  cb /= n;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (use[i]) H += (a[i] - ca) * (b[i] - cb).transpose();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  return Pose<double>::Make(R, cb - R * ca);
}

// X_BE of a sample with the nominal model (known to be reachable).
Pose<double> WristPoseOf(const KinematicParameters& p, const RecordingSample& s,
                         std::array<double, 3> warm) {
  const ParameterBlocks b = ToBlocks(p);
  const std::array<double, 2> w = WristAngles<double>(s, b.motor_offsets.data(),
                                                      b.coupling.data());
  Pose<double> X_BE;
  WristPose<double>(p.geometry, s, b.geometry.data(), b.joint_offsets.data(), w.data(), &warm,
                    &X_BE);
  return X_BE;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Prefix match of a freeze key: the name itself, or the key followed by '.'
// or a digit ("A" -> "A1.x", "offset.leg" -> "offset.leg2").
bool KeyMatches(const std::string& key, const std::string& name) {
  if (name == key) return true;
  if (name.size() <= key.size() || name.compare(0, key.size(), key) != 0) return false;
  const char next = name[key.size()];
  // key is not empty here unless name is: "" matches no name.
  return !key.empty() && (next == '.' || std::isdigit(static_cast<unsigned char>(next)) ||
                          key.back() == '.');
}

std::vector<double> Vec(std::initializer_list<double> v) { return std::vector<double>(v); }

// Reported value of every name, from the blocks.
std::vector<double> ReportedValue(const std::string& name, const ParameterBlocks& b) {
  if (name == "registration.rotation") {
    const auto& q = b.registration_q;
    Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
    quat.normalize();
    if (quat.w() < 0) quat.coeffs() = -quat.coeffs();
    return Vec({quat.w(), quat.x(), quat.y(), quat.z()});
  }
  const int t = TangentIndex(name);
  const TangentParameter& tp = TangentParameters()[t];
  return Vec({b.block(tp.block)[tp.index]});
}

// The stages of CalibrateKinematics (docs/calibration.md), one function each.

// The tracked samples that are reachable with the nominal model, with their
// FK warm starts, the nominal marker positions in B and the tracked ones in X,
// and the held-out split.
struct SampleSet {
  std::vector<RecordingSample> tracked;
  std::vector<std::array<double, 3>> warm;
  std::vector<Eigen::Vector3d> p_BM, p_XM;
  std::vector<bool> hold;  // per tracked sample: held out of the fit
  std::vector<RecordingSample> fit, held;
  std::vector<std::array<double, 3>> warm_fit;
  int size() const { return static_cast<int>(tracked.size()); }
};

// Stage 0: the usable tracked samples (unusable lines go to `res`).
SampleSet SelectTracked(const Recording& rec, const KinematicParameters& nominal,
                        KinematicCalibrationResult* res) {
  SampleSet s;
  const ParameterBlocks b = ToBlocks(nominal);
  std::array<double, 3> warm{0, 0, 0};
  for (const RecordingSample& r : rec.samples) {
    if (!r.X_XM) continue;
    ++res->samples_tracked;
    const std::array<double, 2> w =
        WristAngles<double>(r, b.motor_offsets.data(), b.coupling.data());
    Pose<double> X_BE;
    std::array<double, 3> start = warm;
    if (!WristPose<double>(nominal.geometry, r, b.geometry.data(), b.joint_offsets.data(),
                           w.data(), &start, &X_BE)) {
      res->unusable_lines.push_back(r.line);
      continue;
    }
    warm = start;
    s.tracked.push_back(r);
    s.warm.push_back(start);
    s.p_BM.push_back(X_BE * nominal.X_EM.p);
    s.p_XM.push_back(r.X_XM->p);
  }
  if (s.size() < 12) {
    throw std::invalid_argument(fmt::format(
        "{}: only {} tracked samples are reachable with the nominal model ({} tracked, {} "
        "unusable); calibration needs at least 12",
        rec.source, s.size(), res->samples_tracked, res->unusable_lines.size()));
  }
  return s;
}

// Seeded held-out split; at least 10 samples stay in the fit.
void SplitHeldOut(double fraction, std::uint64_t seed, SampleSet* s) {
  const int n = s->size();
  std::vector<int> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::mt19937_64 rng(seed);
  std::shuffle(idx.begin(), idx.end(), rng);
  const int n_hold = std::clamp(static_cast<int>(std::floor(fraction * n)), 0, n - 10);
  s->hold.assign(n, false);
  for (int k = 0; k < n_hold; ++k) s->hold[idx[k]] = true;
  for (int i = 0; i < n; ++i) {
    if (s->hold[i]) {
      s->held.push_back(s->tracked[i]);
    } else {
      s->fit.push_back(s->tracked[i]);
      s->warm_fit.push_back(s->warm[i]);
    }
  }
}

// Stage 1a: point-set registration X_XB, trimmed once against outliers;
// `use` marks the fit samples that stayed in.
Pose<double> RegisterPointSets(const SampleSet& s, std::vector<bool>* use) {
  const int n = s.size();
  use->assign(n, false);
  for (int i = 0; i < n; ++i) (*use)[i] = !s.hold[i];
  Pose<double> X_XB = FitRigid(s.p_BM, s.p_XM, *use);
  std::vector<double> d;
  for (int i = 0; i < n; ++i) d.push_back((X_XB * s.p_BM[i] - s.p_XM[i]).norm());
  const double med = Median(d);
  for (int i = 0; i < n; ++i) (*use)[i] = !s.hold[i] && d[i] <= 3 * med + 1e-4;
  return FitRigid(s.p_BM, s.p_XM, *use);
}

// Stage 1b: registration and tool marker with the nominal kinematics (robust
// loss), the other blocks of `b` untouched.
SolveStats FitSetup(const SampleSet& s, const std::vector<bool>& use,
                    const KinematicParameters& nominal, const std::vector<bool>& user_frozen,
                    bool orient, double sp, double sr, const KinematicCalibrationOptions& o,
                    ParameterBlocks* b) {
  ceres::Problem problem;
  double* blocks[4] = {b->registration_p.data(), b->registration_q.data(), b->tool_p.data(),
                       b->tool_r.data()};
  const int block_ids[4] = {kRegistrationP, kRegistrationQ, kToolP, kToolR};
  for (int i = 0; i < s.size(); ++i) {
    if (s.hold[i] || !use[i]) continue;  // held out, or an outlier of stage 1a
    const Pose<double> X_BE_i = WristPoseOf(nominal, s.tracked[i], s.warm[i]);
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<SetupResidual, ceres::DYNAMIC, 3, 4, 3, 3>(
            new SetupResidual(X_BE_i, *s.tracked[i].X_XM, orient, sp, sr), orient ? 6 : 3),
        MakeLoss(o.loss == LossType::kNone ? LossType::kNone : LossType::kHuber, o.loss_scale),
        blocks[0], blocks[1], blocks[2], blocks[3]);
  }
  problem.SetManifold(blocks[1], new ceres::EigenQuaternionManifold());
  for (int k = 0; k < 4; ++k) {
    std::vector<int> constant;
    for (const TangentParameter& t : TangentParameters()) {
      if (t.block != block_ids[k]) continue;
      if (user_frozen[TangentIndex(t.name)] || (t.block == kToolR && !orient)) {
        constant.push_back(t.index);
      }
    }
    if (constant.empty()) continue;
    if (k == 1 || static_cast<int>(constant.size()) == 3) {
      problem.SetParameterBlockConstant(blocks[k]);
    } else {
      problem.SetManifold(blocks[k], new ceres::SubsetManifold(3, constant));
    }
  }
  return Solve(&problem, o, 1e-5);
}

// Stage 2: which parameters are estimated (identifiable and not frozen by the
// user) at the stage-1 point; fills res->identifiability.
FreeMask ChooseFree(const std::vector<MarkerCost*>& costs, const ParameterBlocks& b,
                    const std::vector<int>& order, const std::vector<int>& excluded,
                    double rank_tolerance, KinematicCalibrationResult* res) {
  res->identifiability =
      AnalyzeIdentifiability(TangentJacobian(costs, b), order, excluded, rank_tolerance);
  FreeMask free;
  free.fill(false);
  for (int k : res->identifiability.estimated) free[k] = true;
  // A partly frozen quaternion cannot be expressed: freeze the whole rotation.
  bool any = false;
  for (const TangentParameter& t : TangentParameters()) {
    if (t.block == kRegistrationQ && !free[TangentIndex(t.name)]) any = true;
  }
  if (any) {
    for (const TangentParameter& t : TangentParameters()) {
      if (t.block == kRegistrationQ) free[TangentIndex(t.name)] = false;
    }
  }
  return free;
}

// The samples of both splits whose whitened residual at the robust fit is
// below the chi-square threshold; outlier lines go to res->outlier_lines.
struct Inliers {
  std::vector<RecordingSample> fit, held;
  std::vector<MarkerCost*> fit_costs;
};

// Stage 3b: outliers by the whitened residual.
Inliers RejectOutliers(const KinematicParameters& robust, const SampleSet& s,
                       const std::vector<MarkerCost*>& costs, bool orient, double sp, double sr,
                       double outlier_probability, const std::string& source,
                       KinematicCalibrationResult* res) {
  const int dof = orient ? 6 : 3;
  const double quantile = ChiSquareQuantile(1.0 - outlier_probability, dof);
  const std::vector<double> chi_fit = SampleChi2(robust, s.fit, orient, sp, sr);
  const double robust_scale = std::max(1.0, Median(chi_fit) / ChiSquareQuantile(0.5, dof));
  const double threshold = quantile * robust_scale;
  Inliers in;
  for (std::size_t i = 0; i < s.fit.size(); ++i) {
    if (chi_fit[i] <= threshold) {
      in.fit.push_back(s.fit[i]);
      in.fit_costs.push_back(costs[i]);
    } else {
      res->outlier_lines.push_back(s.fit[i].line);
    }
  }
  const std::vector<double> chi_held = SampleChi2(robust, s.held, orient, sp, sr);
  for (std::size_t i = 0; i < s.held.size(); ++i) {
    if (chi_held[i] <= threshold) {
      in.held.push_back(s.held[i]);
    } else {
      res->outlier_lines.push_back(s.held[i].line);
    }
  }
  std::sort(res->outlier_lines.begin(), res->outlier_lines.end());
  if (in.fit.size() < 10) {
    throw std::invalid_argument(fmt::format(
        "{}: only {} inliers remain after outlier rejection", source, in.fit.size()));
  }
  return in;
}

// Covariance of the free tangent coordinates on the whitened residuals of the
// final problem, scaled by the variance factor; NaN where Ceres fails.
Eigen::MatrixXd EstimateCovariance(ceres::Problem* problem, const ParameterBlocks& b,
                                   const FreeMask& free, double variance_factor,
                                   int num_threads, const std::function<void(const std::string&)>& progress) {
  Eigen::MatrixXd covariance = Eigen::MatrixXd::Zero(kNumTangent, kNumTangent);
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = 0;
  co.min_reciprocal_condition_number = 1e-16;
  co.num_threads = num_threads;
  ceres::Covariance cov(co);
  std::vector<const double*> blocks;
  for (int k = 0; k < kNumBlocks; ++k) {
    if (!problem->IsParameterBlockConstant(b.block(k))) blocks.push_back(b.block(k));
  }
  if (blocks.empty()) return covariance;
  std::vector<std::pair<const double*, const double*>> pairs;
  for (const double* x : blocks) {
    for (const double* y : blocks) pairs.push_back({x, y});
  }
  if (!cov.Compute(pairs, problem)) {
    progress("warning: ceres::Covariance failed; sigmas are reported as null");
    covariance.setConstant(std::numeric_limits<double>::quiet_NaN());
    return covariance;
  }
  // Tangent coordinates of each block that are free, in order.
  std::array<std::vector<int>, kNumBlocks> free_of_block;
  for (int k = 0; k < kNumTangent; ++k) {
    if (free[k]) free_of_block[TangentParameters()[k].block].push_back(k);
  }
  for (int b1 = 0; b1 < kNumBlocks; ++b1) {
    for (int b2 = 0; b2 < kNumBlocks; ++b2) {
      const auto& f1 = free_of_block[b1];
      const auto& f2 = free_of_block[b2];
      if (f1.empty() || f2.empty()) continue;
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> C(f1.size(),
                                                                               f2.size());
      cov.GetCovarianceBlockInTangentSpace(b.block(b1), b.block(b2), C.data());
      for (std::size_t i = 0; i < f1.size(); ++i) {
        for (std::size_t j = 0; j < f2.size(); ++j) {
          covariance(f1[i], f2[j]) = C(i, j) * variance_factor;
        }
      }
    }
  }
  // EigenQuaternionManifold's tangent delta is half the rotation vector
  // (q(delta) = [cos|delta|, sin|delta| delta/|delta|] turns by 2|delta|):
  // report rotation-vector units (rad).
  for (int k = 0; k < kNumTangent; ++k) {
    if (TangentParameters()[k].block != kRegistrationQ) continue;
    covariance.row(k) *= 2.0;
    covariance.col(k) *= 2.0;
  }
  return covariance;
}

// The reported parameter table: value, nominal (registration and tool against
// stage 1, the rest against the nominal model), sigma, identifiability.
std::vector<ParameterEstimate> ParameterTable(const ParameterBlocks& b,
                                              const KinematicParameters& initial,
                                              const KinematicParameters& nominal,
                                              const FreeMask& free,
                                              const std::vector<bool>& user_frozen,
                                              const Eigen::MatrixXd& covariance) {
  const ParameterBlocks b_initial = ToBlocks(initial);
  const ParameterBlocks b_nominal = ToBlocks(nominal);
  std::vector<ParameterEstimate> table;
  for (const std::string& name : ReportedNames()) {
    ParameterEstimate e;
    e.name = name;
    e.value = ReportedValue(name, b);
    const bool setup = name.rfind("registration", 0) == 0 || name.rfind("tool", 0) == 0;
    e.nominal = ReportedValue(name, setup ? b_initial : b_nominal);
    std::vector<int> cols;
    if (name == "registration.rotation") {
      for (const char* a : {"registration.rx", "registration.ry", "registration.rz"}) {
        cols.push_back(TangentIndex(a));
      }
    } else {
      cols.push_back(TangentIndex(name));
    }
    e.identifiable = true;
    for (int c : cols) {
      e.identifiable = e.identifiable && free[c];
      e.user_frozen = e.user_frozen || user_frozen[c];
      e.sigma.push_back(free[c] ? std::sqrt(std::max(0.0, covariance(c, c)))
                                : std::numeric_limits<double>::quiet_NaN());
    }
    table.push_back(e);
  }
  return table;
}

// Stage 5: whether the answer is usable (calibration/fit_status.h): the
// final stage's convergence, the rank of the estimated set at the solution
// (`order` filtered to the estimated columns, so every column the analysis
// cannot keep was estimated), the covariance, and the estimates against
// KinematicRange.
void AssessKinematicFit(const Eigen::MatrixXd& J_solution, const std::vector<int>& order,
                        const FreeMask& free, const KinematicParameters& nominal,
                        const ParameterBlocks& b, const KinematicCalibrationOptions& o,
                        int final_iterations, KinematicCalibrationResult* res) {
  FitAssessment& fit = res->fit;
  AssessConvergence(res->termination, final_iterations, &fit);
  std::vector<std::string> names;
  for (const TangentParameter& t : TangentParameters()) names.push_back(t.name);
  std::vector<int> estimated, rest;
  for (int k : order) {
    if (free[k]) estimated.push_back(k);
  }
  for (int k = 0; k < kNumTangent; ++k) {
    if (!free[k]) rest.push_back(k);
  }
  AssessRank(AnalyzeIdentifiability(J_solution, estimated, rest, o.rank_tolerance), names, &fit);
  if (o.covariance) {
    for (int k : estimated) {
      if (std::isnan(res->covariance(k, k))) {
        // No estimate has a sigma.
        FitReason r;
        r.kind = FitStatus::kRankDeficient;
        for (int j : estimated) r.parameters.push_back(names[j]);
        r.message =
            "the covariance of the estimates cannot be computed (ceres::Covariance: the "
            "information matrix is rank deficient)";
        fit.Add(r);
        break;
      }
    }
  }
  for (int k : estimated) {
    const TangentParameter& t = TangentParameters()[k];
    const std::optional<ParameterRange> range = KinematicRange(t.name, nominal);
    if (!range) continue;
    const double var = o.covariance ? res->covariance(k, k) : std::nan("");
    AssessRange(t.name, b.block(t.block)[t.index], *range, &fit,
                var >= 0 ? std::sqrt(var) : std::nan(""));
  }
}

}  // namespace

std::optional<ParameterRange> KinematicRange(const std::string& name,
                                             const KinematicParameters& nominal) {
  // A calibration corrects the assembly and machining deviations of a model
  // of this robot: millimetres (the prototype's measured precision is 0.5 mm,
  // thesis sec. 3.5; the synthetic perturbations are 1-2 mm). A correction of
  // 20 mm, 40 times that, means the model is of another robot. The fulcrum is
  // where the entry port was placed relative to the base: a setup quantity,
  // given 50 mm.
  constexpr double kMechanismCorrection = 0.020;  // m
  constexpr double kFulcrumCorrection = 0.050;    // m
  const int t = TangentIndex(name);
  if (t < 0) return std::nullopt;
  const TangentParameter& tp = TangentParameters()[t];
  const ParameterBlocks b = ToBlocks(nominal);
  const double v = b.block(tp.block)[tp.index];
  ParameterRange r;
  const auto around = [&](double d, const char* unit, std::string why) {
    r.lo = v - d;
    r.hi = v + d;
    r.unit = unit;
    r.why = std::move(why);
    return r;
  };
  switch (tp.block) {
    case kGeometry:
      if (name.rfind("fulcrum", 0) == 0) {
        return around(kFulcrumCorrection, "m",
                      fmt::format("the port's placement, within 50 mm of the model's {:.6g} m", v));
      }
      return around(kMechanismCorrection, "m",
                    fmt::format("a correction of the model's {:.6g} m by more than 20 mm means a "
                                "model of another robot",
                                v));
    case kJointOffsets:
      if (tp.index < 3) {
        return around(kMechanismCorrection, "m",
                      "a leg reading's zero off by more than 20 mm means a model of another robot");
      }
      return around(kPi, "rad", "an encoder zero is within half a turn");
    case kMotorOffsets:
      return around(kPi, "rad", "an encoder zero is within half a turn");
    case kCoupling: {
      // The yaw and roll rows are the cable routing's pulley ratios: changed
      // by half the row's largest ratio, it is another wrist.
      const int row = tp.index / 3;
      double largest = 0;
      for (int k = 0; k < 3; ++k) largest = std::max(largest, std::abs(b.coupling[3 * row + k]));
      if (largest == 0) return std::nullopt;
      return around(0.5 * largest, "",
                    fmt::format("a pulley ratio within half the row's largest nominal ratio {:.6g}",
                                largest));
    }
    default:
      return std::nullopt;  // registration and tool marker: placed anew every session
  }
}

std::vector<int> KinematicKeepOrder() {
  std::vector<std::string> names;
  for (const char* n : {"registration.rx", "registration.ry", "registration.rz",
                        "registration.x", "registration.y", "registration.z", "tool.x",
                        "tool.y", "tool.z", "tool.rx", "tool.ry", "tool.rz", "d1", "d2", "d3",
                        "d4", "fulcrum.x", "fulcrum.y", "fulcrum.z"}) {
    names.push_back(n);
  }
  for (const char* p : {"A", "U"}) {
    for (int i = 1; i <= 3; ++i) {
      for (const char* a : {"x", "y", "z"}) {
        const std::string n = fmt::format("{}{}.{}", p, i, a);
        if (n != "U1.y") names.push_back(n);
      }
    }
  }
  // The motor-3 column of the yaw and roll rows (nominally zero cross
  // coupling) after offset.motor1: when motor 3 moves with motors 1 and 2 it
  // is the column to give up.
  for (const char* n : {"offset.leg1", "offset.leg2", "offset.leg3", "offset.gross_rotation",
                        "coupling.yaw.motor1", "coupling.yaw.motor2", "coupling.roll.motor1",
                        "coupling.roll.motor2", "offset.motor1", "coupling.yaw.motor3",
                        "coupling.roll.motor3", "U1.y", "offset.motor2", "offset.motor3"}) {
    names.push_back(n);
  }
  std::vector<int> order;
  for (const std::string& n : names) order.push_back(TangentIndex(n));
  return order;
}

std::vector<int> MatchParameters(const std::string& key) {
  std::vector<int> out;
  const auto& t = TangentParameters();
  for (int k = 0; k < kNumTangent; ++k) {
    if (KeyMatches(key, t[k].name) ||
        (t[k].block == kRegistrationQ && KeyMatches(key, "registration.rotation"))) {
      out.push_back(k);
    }
  }
  if (out.empty()) {
    throw OptionError("freeze", fmt::format(
                                  "'{}' matches no calibration parameter (names: d1, A2.x, fulcrum.z, "
                                  "offset.leg1, offset.motor2, coupling.yaw.motor1, registration, tool.rx, "
                                  "...; a prefix such as 'A', 'coupling' or 'offset.motor' selects a group)",
                                  key));
  }
  return out;
}

ErrorStats Errors(const KinematicParameters& p, const std::vector<RecordingSample>& samples,
                  bool orientation) {
  ErrorStats e;
  double sp = 0, sr = 0;
  std::array<double, 3> warm{0, 0, 0};
  for (const RecordingSample& s : samples) {
    Pose<double> X;
    if (!PredictMarker(p, s, &X, &warm)) continue;
    const double dp = (X.p - s.X_XM->p).norm();
    sp += dp * dp;
    e.max_position = std::max(e.max_position, dp);
    if (orientation) {
      const double dr = RotationDistance(X.R, s.X_XM->R);
      sr += dr * dr;
      e.max_orientation = std::max(e.max_orientation, dr);
    }
    ++e.samples;
  }
  if (e.samples > 0) {
    e.rms_position = std::sqrt(sp / e.samples);
    e.rms_orientation = std::sqrt(sr / e.samples);
  }
  return e;
}

KinematicCalibrationResult CalibrateKinematics(const Recording& rec,
                                               const KinematicCalibrationOptions& o) {
  const auto t_start = Clock::now();
  const std::function<void(const std::string&)> progress = [&](const std::string& s) {
    if (o.progress) {
      o.progress(fmt::format("[{:.3f} s] {}",
                             std::chrono::duration<double>(Clock::now() - t_start).count(), s));
    }
  };
  KinematicCalibrationResult res;
  res.samples_total = static_cast<int>(rec.samples.size());
  res.has_orientation = rec.has_orientation;
  res.noise_from_recording = rec.sigma_position.has_value();
  res.sigma_position = rec.sigma_position.value_or(o.sigma_position);
  res.sigma_orientation = rec.sigma_orientation.value_or(o.sigma_orientation);
  const bool orient = rec.has_orientation;
  const double sp = res.sigma_position, sr = res.sigma_orientation;
  const KinematicParameters& nominal = o.nominal;

  SampleSet s = SelectTracked(rec, nominal, &res);
  SplitHeldOut(o.heldout_fraction, o.seed, &s);
  res.samples_fit = static_cast<int>(s.fit.size());
  res.samples_heldout = static_cast<int>(s.held.size());
  // One residual per fit sample for all stages (warm starts, Jacobian cache).
  std::vector<std::unique_ptr<MarkerCost>> costs;
  std::vector<MarkerCost*> cost_ptrs;
  for (std::size_t i = 0; i < s.fit.size(); ++i) {
    costs.push_back(
        std::make_unique<MarkerCost>(nominal.geometry, s.fit[i], s.warm_fit[i], orient, sp, sr));
    cost_ptrs.push_back(costs.back().get());
  }

  std::vector<bool> use;
  KinematicParameters init = nominal;
  init.X_XB = RegisterPointSets(s, &use);
  progress(fmt::format("registration: point-set fit on {} samples", s.fit.size()));

  ParameterBlocks b = ToBlocks(init);
  std::vector<bool> user_frozen(kNumTangent, false);
  for (const std::string& key : o.freeze) {
    for (int k : MatchParameters(key)) user_frozen[k] = true;
  }
  int iterations = 0;
  std::string report;
  const auto account = [&](const SolveStats& st) {
    iterations += st.iterations;
    report += st.report;
  };
  account(FitSetup(s, use, nominal, user_frozen, orient, sp, sr, o, &b));
  res.initial = FromBlocks(b, nominal);
  progress("stage 1: registration and tool marker fitted with the nominal kinematics");

  std::vector<int> order, excluded;
  for (int k : KinematicKeepOrder()) (user_frozen[k] ? excluded : order).push_back(k);
  const FreeMask free = ChooseFree(cost_ptrs, b, order, excluded, o.rank_tolerance, &res);
  progress(fmt::format("identifiability: rank {} of {}, {} parameter(s) frozen as "
                       "unidentifiable, condition number {:.3g}",
                       res.identifiability.rank, res.identifiability.parameters,
                       res.identifiability.frozen.size(), res.identifiability.condition_number));

  // Stage 3a: robust fit of every identifiable parameter.
  {
    Problem P = BuildProblem(cost_ptrs, &b, free, o.loss, o.loss_scale);
    account(Solve(P.problem.get(), o, 1e-4));
  }
  progress("stage 3: robust fit done");

  // Stage 3b: outliers, then plain least squares on the inliers.
  const Inliers in = RejectOutliers(FromBlocks(b, nominal), s, cost_ptrs, orient, sp, sr,
                                    o.outlier_probability, rec.source, &res);
  Problem final_problem = BuildProblem(in.fit_costs, &b, free, LossType::kNone, 1);
  int final_iterations = 0;
  {
    const SolveStats st = Solve(final_problem.problem.get(), o, 1e-9);
    account(st);
    res.termination = st.termination;
    final_iterations = st.iterations;
  }
  res.calibrated = FromBlocks(b, nominal);
  progress(fmt::format("stage 3: least squares on {} inliers ({} outlier(s) flagged)",
                       in.fit.size(), res.outlier_lines.size()));

  // Stage 4: uncertainty, identifiability at the solution, errors, table.
  double cost = 0;
  final_problem.problem->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr,
                                  nullptr);
  int n_free = 0;
  for (bool f : free) n_free += f;
  const int m = static_cast<int>(in.fit.size()) * (orient ? 6 : 3);
  res.variance_factor = m > n_free ? 2 * cost / (m - n_free) : 1.0;
  res.covariance =
      o.covariance ? EstimateCovariance(final_problem.problem.get(), b, free,
                                        res.variance_factor, o.num_threads, progress)
                   : Eigen::MatrixXd::Zero(kNumTangent, kNumTangent);
  const Eigen::MatrixXd J_solution = TangentJacobian(in.fit_costs, b);
  res.identifiability_solution =
      AnalyzeIdentifiability(J_solution, order, excluded, o.rank_tolerance);
  res.fit_before = Errors(res.initial, in.fit, orient);
  res.fit_after = Errors(res.calibrated, in.fit, orient);
  res.heldout_before = Errors(res.initial, in.held, orient);
  res.heldout_after = Errors(res.calibrated, in.held, orient);
  res.parameters = ParameterTable(b, res.initial, nominal, free, user_frozen, res.covariance);
  res.iterations = iterations;
  res.ceres_report = report;
  AssessKinematicFit(J_solution, order, free, nominal, b, o, final_iterations, &res);
  res.solve_seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  return res;
}

}  // namespace rtw::calibration
