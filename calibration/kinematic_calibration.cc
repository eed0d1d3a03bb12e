#include "calibration/kinematic_calibration.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <numeric>
#include <random>
#include <stdexcept>

#include <Eigen/SVD>
#include <ceres/ceres.h>
#include <fmt/format.h>

#include "calibration/statistics.h"

namespace rtw::calibration {
namespace {

using Clock = std::chrono::steady_clock;

// The tracker residual from a wrist pose X_BE given as 12 numbers (R_BE
// row-major, p_BE): position error / sigma_p and rotation vector of
// R_meas^T R_pred / sigma_r.
template <typename T>
void TrackerResidual(const T* x12, const T* reg_p, const T* reg_q, const T* tool_p,
                     const T* tool_r, const Pose<double>& meas, bool orientation,
                     double inv_sigma_p, double inv_sigma_r, T* residual) {
  Pose<T> X_BE;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X_BE.R(r, c) = x12[3 * r + c];
    X_BE.p[r] = x12[9 + r];
  }
  const Pose<T> X_XM = MarkerPose<T>(X_BE, reg_p, reg_q, tool_p, tool_r);
  for (int k = 0; k < 3; ++k) residual[k] = (X_XM.p[k] - meas.p[k]) * inv_sigma_p;
  if (orientation) {
    const Mat3<T> E = meas.R.transpose().cast<T>() * X_XM.R;
    T aa[3];
    ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(E.data()), aa);
    for (int k = 0; k < 3; ++k) residual[3 + k] = aa[k] * inv_sigma_r;
  }
}

// The residual of one tracked sample over the eight parameter blocks.
//
// Derivatives come from two automatic differentiations chained by hand: the
// FK stage (SolveFk through WristPose) with WristJet over the geometry, the
// joint offsets and the wrist angles, and the tracker stage with a 25-wide
// jet over X_BE, registration and tool marker. The wrist angles are linear in
// the motor offsets and the coupling, whose derivatives are written out.
// This is the same arithmetic as one 51-wide jet, at a third of the cost.
class MarkerCost : public ceres::CostFunction {
 public:
  using OuterJet = ceres::Jet<double, 25>;

  MarkerCost(const SlaveGeometry& base, const RecordingSample& sample,
             const std::array<double, 3>& warm, bool orientation, double sigma_p,
             double sigma_r)
      : base_(base),
        sample_(sample),
        orientation_(orientation),
        inv_sigma_p_(1.0 / sigma_p),
        inv_sigma_r_(1.0 / sigma_r),
        warm_(warm) {
    set_num_residuals(orientation ? 6 : 3);
    for (int b = 0; b < kNumBlocks; ++b) mutable_parameter_block_sizes()->push_back(kBlockSize[b]);
  }

  bool Evaluate(double const* const* p, double* residual, double** jac) const override {
    const int nr = num_residuals();
    if (jac != nullptr) {
      // Ceres evaluates the Jacobian again where the previous stage (or the
      // identifiability analysis) ended: reuse it.
      double x[51];
      Gather(p, x);
      if (!cached_ || std::memcmp(x, cached_x_, sizeof x) != 0) {
        if (!EvaluateWithJacobian(p)) return false;
        std::memcpy(cached_x_, x, sizeof x);
        cached_ = true;
      }
      for (int i = 0; i < nr; ++i) residual[i] = cached_residual_[i];
      int offset = 0;
      for (int b = 0; b < kNumBlocks; ++b) {
        if (jac[b] != nullptr) {
          for (int i = 0; i < nr; ++i) {
            std::memcpy(jac[b] + kBlockSize[b] * i, cached_jacobian_ + 51 * i + offset,
                        sizeof(double) * kBlockSize[b]);
          }
        }
        offset += kBlockSize[b];
      }
      return true;
    }
    {
      const std::array<double, 2> w =
          WristAngles<double>(sample_, p[kMotorOffsets], p[kCoupling]);
      const Pose<double>& meas = *sample_.X_XM;
      Pose<double> X_BE;
      if (!WristPose<double>(base_, sample_, p[kGeometry], p[kJointOffsets], w.data(), &warm_,
                             &X_BE)) {
        return false;
      }
      double x12[12];
      ToArray(X_BE, x12);
      TrackerResidual<double>(x12, p[kRegistrationP], p[kRegistrationQ], p[kToolP], p[kToolR],
                              meas, orientation_, inv_sigma_p_, inv_sigma_r_, residual);
      return true;
    }
  }

 private:
  static void Gather(double const* const* p, double* x) {
    int k = 0;
    for (int b = 0; b < kNumBlocks; ++b) {
      for (int j = 0; j < kBlockSize[b]; ++j) x[k++] = p[b][j];
    }
  }

  // Residual and the full Jacobian (all 51 columns) into the cache.
  bool EvaluateWithJacobian(double const* const* p) const {
    const double* geo = p[kGeometry];
    const double* joff = p[kJointOffsets];
    const double* moff = p[kMotorOffsets];
    const double* cpl = p[kCoupling];
    double motor[3];
    for (int k = 0; k < 3; ++k) motor[k] = sample_.motor[k] + moff[k];
    const std::array<double, 2> w = WristAngles<double>(sample_, moff, cpl);
    const Pose<double>& meas = *sample_.X_XM;
    const int nr = num_residuals();

    // FK stage: X_BE and d(X_BE)/d(geometry, joint offsets, m5, m6).
    WristJet g[25], o[4], wj[2];
    for (int k = 0; k < 25; ++k) g[k] = WristJet(geo[k], k);
    for (int k = 0; k < 4; ++k) o[k] = WristJet(joff[k], 25 + k);
    wj[0] = WristJet(w[0], 29);
    wj[1] = WristJet(w[1], 30);
    Pose<WristJet> X_BE;
    if (!WristPose<WristJet>(base_, sample_, g, o, wj, &warm_, &X_BE)) return false;
    WristJet x12j[12];
    ToArray(X_BE, x12j);

    // Tracker stage.
    OuterJet x[12], rp[3], rq[4], tp[3], tr[3], r[6];
    for (int k = 0; k < 12; ++k) x[k] = OuterJet(x12j[k].a, k);
    for (int k = 0; k < 3; ++k) rp[k] = OuterJet(p[kRegistrationP][k], 12 + k);
    for (int k = 0; k < 4; ++k) rq[k] = OuterJet(p[kRegistrationQ][k], 15 + k);
    for (int k = 0; k < 3; ++k) tp[k] = OuterJet(p[kToolP][k], 19 + k);
    for (int k = 0; k < 3; ++k) tr[k] = OuterJet(p[kToolR][k], 22 + k);
    TrackerResidual<OuterJet>(x, rp, rq, tp, tr, meas, orientation_, inv_sigma_p_,
                              inv_sigma_r_, r);

    // Columns: geometry 0-24, joint offsets 25-28, motor offsets 29-31,
    // coupling 32-37, registration p 38-40 and q 41-44, tool p 45-47, r 48-50.
    for (int i = 0; i < nr; ++i) {
      cached_residual_[i] = r[i].a;
      double* row = cached_jacobian_ + 51 * i;
      // d(residual_i)/d(inner variable j) through X_BE.
      double d[31];
      for (int j = 0; j < 31; ++j) {
        double acc = 0;
        for (int k = 0; k < 12; ++k) acc += r[i].v[k] * x12j[k].v[j];
        d[j] = acc;
      }
      for (int j = 0; j < 29; ++j) row[j] = d[j];
      const double d_m5 = d[29], d_m6 = d[30];
      for (int k = 0; k < 3; ++k) {
        row[29 + k] = d_m5 * cpl[k] + d_m6 * cpl[3 + k];
        row[32 + k] = d_m5 * motor[k];
        row[35 + k] = d_m6 * motor[k];
      }
      for (int j = 0; j < 13; ++j) row[38 + j] = r[i].v[12 + j];
    }
    return true;
  }

 private:
  template <typename T>
  static void ToArray(const Pose<T>& X, T* x12) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) x12[3 * r + c] = X.R(r, c);
      x12[9 + r] = X.p[r];
    }
  }

  const SlaveGeometry& base_;
  const RecordingSample& sample_;
  bool orientation_;
  double inv_sigma_p_, inv_sigma_r_;
  mutable std::array<double, 3> warm_;  // Newton warm start (last solution)
  // The last Jacobian evaluation: parameters, residual, Jacobian (row-major
  // nr x 51).
  mutable bool cached_ = false;
  mutable double cached_x_[51];
  mutable double cached_residual_[6];
  mutable double cached_jacobian_[6 * 51];
};

// Stage 1: registration and tool marker only, the wrist pose X_BE fixed.
class SetupResidual {
 public:
  SetupResidual(const Pose<double>& X_BE, const Pose<double>& X_XM, bool orientation,
                double sigma_p, double sigma_r)
      : X_BE_(X_BE), X_XM_(X_XM), orientation_(orientation), inv_sigma_p_(1.0 / sigma_p),
        inv_sigma_r_(1.0 / sigma_r) {}

  template <typename T>
  bool operator()(const T* reg_p, const T* reg_q, const T* tool_p, const T* tool_r,
                  T* residual) const {
    const Pose<T> X = MarkerPose<T>(X_BE_.cast<T>(), reg_p, reg_q, tool_p, tool_r);
    for (int k = 0; k < 3; ++k) residual[k] = (X.p[k] - X_XM_.p[k]) * inv_sigma_p_;
    if (orientation_) {
      const Mat3<T> E = X_XM_.R.transpose().cast<T>() * X.R;
      T aa[3];
      ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(E.data()), aa);
      for (int k = 0; k < 3; ++k) residual[3 + k] = aa[k] * inv_sigma_r_;
    }
    return true;
  }

 private:
  Pose<double> X_BE_, X_XM_;
  bool orientation_;
  double inv_sigma_p_, inv_sigma_r_;
};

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
  std::string termination;
  std::string report;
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
  if (std::getenv("RTW_CERES_PROGRESS") != nullptr) {
    so.logging_type = ceres::PER_MINIMIZER_ITERATION;
    so.minimizer_progress_to_stdout = true;
  }
  ceres::Solver::Summary summary;
  ceres::Solve(so, problem, &summary);
  SolveStats s;
  s.iterations = static_cast<int>(summary.iterations.size());
  s.termination = ceres::TerminationTypeToString(summary.termination_type);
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
  return next == '.' || std::isdigit(static_cast<unsigned char>(next)) ||
         (key.back() == '.');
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

}  // namespace

std::vector<int> KinematicKeepOrder() {
  std::vector<std::string> names;
  for (const char* n : {"registration.rx", "registration.ry", "registration.rz",
                        "registration.x", "registration.y", "registration.z", "tool.x",
                        "tool.y", "tool.z", "tool.rx", "tool.ry", "tool.rz", "d1", "d2", "d3",
                        "d4", "fulcrum.x", "fulcrum.y", "fulcrum.z"}) {
    names.push_back(n);
  }
  for (const char* p : {"A", "B"}) {
    for (int i = 1; i <= 3; ++i) {
      for (const char* a : {"x", "y", "z"}) {
        const std::string n = fmt::format("{}{}.{}", p, i, a);
        if (n != "B1.y") names.push_back(n);
      }
    }
  }
  // The motor-3 column of the yaw and roll rows (nominally zero cross
  // coupling) after offset.motor1: when motor 3 moves with motors 1 and 2 it
  // is the column to give up.
  for (const char* n : {"offset.leg1", "offset.leg2", "offset.leg3", "offset.gross_rotation",
                        "coupling.yaw.motor1", "coupling.yaw.motor2", "coupling.roll.motor1",
                        "coupling.roll.motor2", "offset.motor1", "coupling.yaw.motor3",
                        "coupling.roll.motor3", "B1.y", "offset.motor2", "offset.motor3"}) {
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
    throw std::invalid_argument(fmt::format(
        "--freeze: '{}' matches no calibration parameter (names: d1, A2.x, fulcrum.z, "
        "offset.leg1, offset.motor2, coupling.yaw.motor1, registration, tool.rx, ...; a "
        "prefix such as 'A', 'coupling' or 'offset.motor' selects a group)",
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
  const auto progress = [&](const std::string& s) {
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

  // Tracked samples reachable with the nominal model; their FK warm starts
  // and the nominal marker positions in B.
  std::vector<RecordingSample> tracked;
  std::vector<std::array<double, 3>> warm_all;
  std::vector<Eigen::Vector3d> p_B, p_X;
  {
    const ParameterBlocks b = ToBlocks(nominal);
    std::array<double, 3> warm{0, 0, 0};
    for (const RecordingSample& s : rec.samples) {
      if (!s.X_XM) continue;
      ++res.samples_tracked;
      const std::array<double, 2> w =
          WristAngles<double>(s, b.motor_offsets.data(), b.coupling.data());
      Pose<double> X_BE;
      std::array<double, 3> start = warm;
      if (!WristPose<double>(nominal.geometry, s, b.geometry.data(), b.joint_offsets.data(),
                             w.data(), &start, &X_BE)) {
        res.unusable_lines.push_back(s.line);
        continue;
      }
      warm = start;
      tracked.push_back(s);
      warm_all.push_back(start);
      p_B.push_back(X_BE * nominal.X_EM.p);
      p_X.push_back(s.X_XM->p);
    }
  }
  const int n = static_cast<int>(tracked.size());
  if (n < 12) {
    throw std::invalid_argument(fmt::format(
        "{}: only {} tracked samples are reachable with the nominal model ({} tracked, {} "
        "unusable); calibration needs at least 12",
        rec.source, n, res.samples_tracked, res.unusable_lines.size()));
  }

  // Held-out split.
  std::vector<int> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  std::mt19937_64 rng(o.seed);
  std::shuffle(idx.begin(), idx.end(), rng);
  const int n_hold = std::clamp(static_cast<int>(std::floor(o.heldout_fraction * n)), 0, n - 10);
  std::vector<bool> hold(n, false);
  for (int k = 0; k < n_hold; ++k) hold[idx[k]] = true;
  std::vector<RecordingSample> fit, held;
  std::vector<std::array<double, 3>> warm_fit;
  for (int i = 0; i < n; ++i) {
    if (hold[i]) {
      held.push_back(tracked[i]);
    } else {
      fit.push_back(tracked[i]);
      warm_fit.push_back(warm_all[i]);
    }
  }
  res.samples_fit = static_cast<int>(fit.size());
  // One residual per fit sample for all stages (warm starts, Jacobian cache).
  std::vector<std::unique_ptr<MarkerCost>> costs;
  std::vector<MarkerCost*> cost_ptrs;
  for (std::size_t i = 0; i < fit.size(); ++i) {
    costs.push_back(std::make_unique<MarkerCost>(nominal.geometry, fit[i], warm_fit[i], orient,
                                                 sp, sr));
    cost_ptrs.push_back(costs.back().get());
  }
  res.samples_heldout = static_cast<int>(held.size());

  // Stage 1a: point-set registration, trimmed once against outliers.
  std::vector<bool> use(n);
  for (int i = 0; i < n; ++i) use[i] = !hold[i];
  Pose<double> X_XB = FitRigid(p_B, p_X, use);
  {
    std::vector<double> d;
    for (int i = 0; i < n; ++i) d.push_back((X_XB * p_B[i] - p_X[i]).norm());
    const double med = Median(d);
    for (int i = 0; i < n; ++i) use[i] = !hold[i] && d[i] <= 3 * med + 1e-4;
    X_XB = FitRigid(p_B, p_X, use);
  }
  progress(fmt::format("registration: point-set fit on {} samples", fit.size()));

  // Stage 1b: registration and tool marker with the nominal kinematics.
  KinematicParameters init = nominal;
  init.X_XB = X_XB;
  ParameterBlocks b = ToBlocks(init);
  std::vector<bool> user_frozen(kNumTangent, false);
  for (const std::string& key : o.freeze) {
    for (int k : MatchParameters(key)) user_frozen[k] = true;
  }
  int iterations = 0;
  std::string report;
  {
    ceres::Problem problem;
    double* blocks[4] = {b.registration_p.data(), b.registration_q.data(), b.tool_p.data(),
                         b.tool_r.data()};
    const int block_ids[4] = {kRegistrationP, kRegistrationQ, kToolP, kToolR};
    for (int i = 0; i < n; ++i) {
      if (hold[i]) continue;
      if (!use[i]) continue;  // outliers of the point-set fit
      const Pose<double> X_BE_i = WristPoseOf(nominal, tracked[i], warm_all[i]);
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<SetupResidual, ceres::DYNAMIC, 3, 4, 3, 3>(
              new SetupResidual(X_BE_i, *tracked[i].X_XM, orient, sp, sr), orient ? 6 : 3),
          MakeLoss(o.loss == LossType::kNone ? LossType::kNone : LossType::kHuber,
                   o.loss_scale),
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
    const SolveStats s = Solve(&problem, o, 1e-5);
    iterations += s.iterations;
    report += s.report;
  }
  res.initial = FromBlocks(b, nominal);
  progress("stage 1: registration and tool marker fitted with the nominal kinematics");

  // Stage 2: identifiability of everything at the stage-1 point.
  std::vector<int> order, excluded;
  for (int k : KinematicKeepOrder()) {
    if (user_frozen[k]) {
      excluded.push_back(k);
    } else {
      order.push_back(k);
    }
  }
  std::vector<std::string> names;
  for (const TangentParameter& t : TangentParameters()) names.push_back(t.name);
  {
    const Eigen::MatrixXd J = TangentJacobian(cost_ptrs, b);
    res.identifiability = AnalyzeIdentifiability(J, order, excluded, o.rank_tolerance);
  }
  FreeMask free;
  free.fill(false);
  for (int k : res.identifiability.estimated) free[k] = true;
  // A partly frozen quaternion cannot be expressed: freeze the whole rotation.
  {
    bool any = false;
    for (const TangentParameter& t : TangentParameters()) {
      if (t.block == kRegistrationQ && !free[TangentIndex(t.name)]) any = true;
    }
    if (any) {
      for (const TangentParameter& t : TangentParameters()) {
        if (t.block == kRegistrationQ) free[TangentIndex(t.name)] = false;
      }
    }
  }
  progress(fmt::format("identifiability: rank {} of {}, {} parameter(s) frozen as "
                       "unidentifiable, condition number {:.3g}",
                       res.identifiability.rank, res.identifiability.parameters,
                       res.identifiability.frozen.size(), res.identifiability.condition_number));

  // Stage 3a: robust fit of every identifiable parameter.
  {
    Problem P = BuildProblem(cost_ptrs, &b, free, o.loss, o.loss_scale);
    const SolveStats s = Solve(P.problem.get(), o, 1e-4);
    iterations += s.iterations;
    report += s.report;
  }
  progress("stage 3: robust fit done");

  // Stage 3b: outliers by the whitened residual, then plain least squares on
  // the inliers.
  const int dof = orient ? 6 : 3;
  const double quantile = ChiSquareQuantile(1.0 - o.outlier_probability, dof);
  const KinematicParameters robust = FromBlocks(b, nominal);
  const std::vector<double> chi_fit = SampleChi2(robust, fit, orient, sp, sr);
  const double robust_scale = std::max(1.0, Median(chi_fit) / ChiSquareQuantile(0.5, dof));
  const double threshold = quantile * robust_scale;
  std::vector<RecordingSample> inliers;
  std::vector<MarkerCost*> inlier_costs;
  for (std::size_t i = 0; i < fit.size(); ++i) {
    if (chi_fit[i] <= threshold) {
      inliers.push_back(fit[i]);
      inlier_costs.push_back(cost_ptrs[i]);
    } else {
      res.outlier_lines.push_back(fit[i].line);
    }
  }
  const std::vector<double> chi_held = SampleChi2(robust, held, orient, sp, sr);
  std::vector<RecordingSample> held_in;
  for (std::size_t i = 0; i < held.size(); ++i) {
    if (chi_held[i] <= threshold) {
      held_in.push_back(held[i]);
    } else {
      res.outlier_lines.push_back(held[i].line);
    }
  }
  std::sort(res.outlier_lines.begin(), res.outlier_lines.end());
  if (inliers.size() < 10) {
    throw std::invalid_argument(fmt::format(
        "{}: only {} inliers remain after outlier rejection", rec.source, inliers.size()));
  }
  Problem final_problem = BuildProblem(inlier_costs, &b, free, LossType::kNone, 1);
  {
    const SolveStats s = Solve(final_problem.problem.get(), o, 1e-9);
    iterations += s.iterations;
    report += s.report;
    res.termination = s.termination;
  }
  res.calibrated = FromBlocks(b, nominal);
  progress(fmt::format("stage 3: least squares on {} inliers ({} outlier(s) flagged)",
                       inliers.size(), res.outlier_lines.size()));

  // Covariance on the whitened residuals, scaled by the variance factor.
  double cost = 0;
  final_problem.problem->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr,
                                  nullptr);
  int n_free = 0;
  for (bool f : free) n_free += f;
  const int m = static_cast<int>(inliers.size()) * dof;
  res.variance_factor = m > n_free ? 2 * cost / (m - n_free) : 1.0;
  res.covariance = Eigen::MatrixXd::Zero(kNumTangent, kNumTangent);
  if (o.covariance) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = 0;
    co.min_reciprocal_condition_number = 1e-16;
    co.num_threads = o.num_threads;
    ceres::Covariance cov(co);
    std::vector<const double*> blocks;
    for (int k = 0; k < kNumBlocks; ++k) {
      if (!final_problem.problem->IsParameterBlockConstant(b.block(k))) {
        blocks.push_back(b.block(k));
      }
    }
    std::vector<std::pair<const double*, const double*>> pairs;
    for (const double* x : blocks) {
      for (const double* y : blocks) pairs.push_back({x, y});
    }
    if (!blocks.empty() && cov.Compute(pairs, final_problem.problem.get())) {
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
              res.covariance(f1[i], f2[j]) = C(i, j) * res.variance_factor;
            }
          }
        }
      }
      // EigenQuaternionManifold's tangent delta is half the rotation vector
      // (q(delta) = [cos|delta|, sin|delta| delta/|delta|] turns by 2|delta|):
      // report rotation-vector units (rad).
      for (int k = 0; k < kNumTangent; ++k) {
        if (TangentParameters()[k].block != kRegistrationQ) continue;
        res.covariance.row(k) *= 2.0;
        res.covariance.col(k) *= 2.0;
      }
    } else if (!blocks.empty()) {
      progress("warning: ceres::Covariance failed; sigmas are reported as null");
      res.covariance.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }

  // Identifiability at the solution, for the report.
  res.identifiability_solution = AnalyzeIdentifiability(
      TangentJacobian(inlier_costs, b), order, excluded,
      o.rank_tolerance);

  // Errors before and after on the inliers of both splits.
  res.fit_before = Errors(res.initial, inliers, orient);
  res.fit_after = Errors(res.calibrated, inliers, orient);
  res.heldout_before = Errors(res.initial, held_in, orient);
  res.heldout_after = Errors(res.calibrated, held_in, orient);

  // Parameter table.
  const ParameterBlocks b_nominal = ToBlocks(res.initial);
  for (const std::string& name : ReportedNames()) {
    ParameterEstimate e;
    e.name = name;
    e.value = ReportedValue(name, b);
    e.nominal = ReportedValue(name, name.rfind("registration", 0) == 0 ||
                                            name.rfind("tool", 0) == 0
                                        ? b_nominal
                                        : ToBlocks(nominal));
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
      e.sigma.push_back(free[c] ? std::sqrt(std::max(0.0, res.covariance(c, c)))
                                : std::numeric_limits<double>::quiet_NaN());
    }
    res.parameters.push_back(e);
  }
  res.iterations = iterations;
  res.ceres_report = report;
  res.solve_seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  return res;
}

nlohmann::json KinematicReportJson(const KinematicCalibrationResult& r,
                                   const std::string& data_path) {
  using nlohmann::json;
  const auto num = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  const auto arr = [&](const std::vector<double>& v) {
    if (v.size() == 1) return num(v[0]);
    json a = json::array();
    for (double x : v) a.push_back(num(x));
    return a;
  };
  const auto errors = [&](const ErrorStats& e, bool rms) {
    json j;
    j["position"] = rms ? e.rms_position : e.max_position;
    j["orientation"] = r.has_orientation ? num(rms ? e.rms_orientation : e.max_orientation)
                                         : json(nullptr);
    return j;
  };
  json j;
  j["command"] = "rtwin calibrate kinematics";
  j["data"] = data_path;
  j["units"] = "SI: m, rad; errors: position m, orientation rad";
  j["samples"] = {{"total", r.samples_total},
                  {"tracked", r.samples_tracked},
                  {"fit", r.samples_fit},
                  {"heldout", r.samples_heldout},
                  {"unusable_lines", r.unusable_lines},
                  {"outlier_lines", r.outlier_lines}};
  j["noise"] = {{"sigma_position", r.sigma_position},
                {"sigma_orientation", r.sigma_orientation},
                {"source", r.noise_from_recording ? "recording" : "option"},
                {"orientation_tracked", r.has_orientation}};
  json params = json::object();
  for (const ParameterEstimate& e : r.parameters) {
    json p;
    p["value"] = arr(e.value);
    p["sigma"] = arr(e.sigma);
    p["nominal"] = arr(e.nominal);
    p["identifiable"] = e.identifiable;
    p["status"] = e.identifiable ? "estimated" : (e.user_frozen ? "frozen" : "unidentifiable");
    params[e.name] = p;
  }
  j["parameters"] = params;
  j["rms_before"] = errors(r.fit_before, true);
  j["max_before"] = errors(r.fit_before, false);
  j["rms_after"] = errors(r.fit_after, true);
  j["max_after"] = errors(r.fit_after, false);
  j["heldout"] = {{"samples", r.heldout_after.samples},
                  {"rms_before", errors(r.heldout_before, true)},
                  {"max_before", errors(r.heldout_before, false)},
                  {"rms_after", errors(r.heldout_after, true)},
                  {"max_after", errors(r.heldout_after, false)}};
  j["condition_number"] = num(r.identifiability.condition_number);
  std::vector<std::string> names;
  for (const TangentParameter& t : TangentParameters()) names.push_back(t.name);
  j["identifiability"] = IdentifiabilityToJson(r.identifiability, names);
  j["identifiability_at_solution"] = IdentifiabilityToJson(r.identifiability_solution, names);
  j["variance_factor"] = r.variance_factor;
  j["solver"] = {{"iterations", r.iterations},
                 {"seconds", r.solve_seconds},
                 {"termination", r.termination}};
  return j;
}

}  // namespace rtw::calibration
