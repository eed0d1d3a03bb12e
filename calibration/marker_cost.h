// The residuals of the kinematic calibration (docs/calibration.md): one
// tracked marker pose against the model's prediction through the templated
// kinematics (MarkerCost, with a hand-chained Jacobian), and the stage-1
// residual over the registration and the tool marker alone (SetupResidual).
#ifndef RTW_CALIBRATION_MARKER_COST_H_
#define RTW_CALIBRATION_MARKER_COST_H_

#include <array>
#include <cstring>

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include "rtwin/calibration/kinematic_model.h"
#include "rtwin/calibration/recording.h"

namespace rtw::calibration {

// All parameter values of one residual: the sum of kBlockSize.
inline constexpr int kNumParameters = [] {
  int n = 0;
  for (int b = 0; b < kNumBlocks; ++b) n += kBlockSize[b];
  return n;
}();
// Inputs of the tracker stage: X_BE as 12 numbers, registration p and q,
// tool marker p and r.
inline constexpr int kTrackerJetSize = 12 + kBlockSize[kRegistrationP] +
                                       kBlockSize[kRegistrationQ] + kBlockSize[kToolP] +
                                       kBlockSize[kToolR];
// Inputs of the FK stage: geometry, joint offsets, (th_m5, th_m6).
inline constexpr int kWristJetSize = WristJet::DIMENSION;
static_assert(kNumParameters == 51 && kTrackerJetSize == 25 && kWristJetSize == 31,
              "the column layout in MarkerCost::EvaluateWithJacobian");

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
  using OuterJet = ceres::Jet<double, kTrackerJetSize>;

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
      double x[kNumParameters];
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
            std::memcpy(jac[b] + kBlockSize[b] * i, cached_jacobian_ + kNumParameters * i + offset,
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

  // Residual and the full Jacobian (all kNumParameters columns) into the cache.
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
    constexpr int kGeo = kBlockSize[kGeometry], kOff = kBlockSize[kJointOffsets];
    static_assert(kGeo + kOff + 2 == kWristJetSize);
    WristJet g[kGeo], o[kOff], wj[2];
    for (int k = 0; k < kGeo; ++k) g[k] = WristJet(geo[k], k);
    for (int k = 0; k < kOff; ++k) o[k] = WristJet(joff[k], kGeo + k);
    wj[0] = WristJet(w[0], kGeo + kOff);
    wj[1] = WristJet(w[1], kGeo + kOff + 1);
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
      double* row = cached_jacobian_ + kNumParameters * i;
      // d(residual_i)/d(inner variable j) through X_BE.
      double d[kWristJetSize];
      for (int j = 0; j < kWristJetSize; ++j) {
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
  // nr x kNumParameters).
  mutable bool cached_ = false;
  mutable double cached_x_[kNumParameters];
  mutable double cached_residual_[6];
  mutable double cached_jacobian_[6 * kNumParameters];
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

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_MARKER_COST_H_
