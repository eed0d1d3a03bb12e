// Template definitions of kinematics.h. Include this only to instantiate the
// kinematics for a scalar type that kinematics.cc does not instantiate.
#ifndef RTW_SRC_KINEMATICS_IMPL_H_
#define RTW_SRC_KINEMATICS_IMPL_H_

#include <algorithm>
#include <cmath>

#include <Eigen/LU>
#include <ceres/jet.h>

#include "rtwin/src/continuity.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/src/subproblems.h"

namespace rtw {
namespace internal {

// Below this insertion (m) the wrist is at the port.
inline constexpr double kMinInsertion = 1e-9;
// Yaw closer than this (rad) to 0 or pi is the wrist singularity.
inline constexpr double kYawSingularTolerance = 1e-9;
// |(p_x, p_y)| below this (relative to 1 + th_m4) is the millirobot's
// tangent case: th_m6 free.
inline constexpr double kMillirobotTangentTolerance = 1e-7;
// Slack (rad) on the mechanical branch ranges, for round-off at the bounds.
inline constexpr double kBranchSlack = 1e-12;

template <typename T>
bool AllFinite(const Pose<T>& X) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(Value(X.p[i]))) return false;
    for (int j = 0; j < 3; ++j) {
      if (!std::isfinite(Value(X.R(i, j)))) return false;
    }
  }
  return true;
}

// exp(xi th) of a revolute joint with rotation R about a line through q.
template <typename T>
Pose<T> AboutPoint(const Mat3<T>& R, const Vec3<T>& q) {
  return Pose<T>::Make(R, q - R * q);
}

// exp(xi_1 th1) exp(xi_2 th2) exp(xi_3 th3) for the gross stage: z and y
// through the origin, then y through (0, 0, pivot). pivot = d1 for the
// tool-holding chain (t1..t3), d3 for the leg side of the four-bar (b1..b3).
// sn, cs: sines and cosines of the three angles.
template <typename T>
Pose<T> StageMotion(const std::array<T, 3>& sn, const std::array<T, 3>& cs,
                    const T& pivot) {
  const Mat3<T> R12 = RotZ(sn[0], cs[0]) * RotY(sn[1], cs[1]);
  const Pose<T> P3 = AboutPoint(RotY(sn[2], cs[2]), Vec3<T>(T(0), T(0), pivot));
  return Pose<T>::Make(R12 * P3.R, R12 * P3.p);
}
template <typename T>
Pose<T> StageMotion(const std::array<T, 3>& th, const T& pivot) {
  using std::cos;
  using std::sin;
  return StageMotion<T>({sin(th[0]), sin(th[1]), sin(th[2])},
                        {cos(th[0]), cos(th[1]), cos(th[2])}, pivot);
}

// Port ball-joint angles from R_FShaft = Rx(m1) Ry(m2) Rz(-m3).
template <typename T>
std::array<T, 3> PortAngles(const Mat3<T>& R) {
  using std::sqrt;
  return {Atan2(T(-R(1, 2)), R(2, 2)),
          Atan2(R(0, 2), T(sqrt(R(1, 2) * R(1, 2) + R(2, 2) * R(2, 2)))),
          Atan2(R(0, 1), R(0, 0))};
}

inline bool InRange(double x, double lo, double hi) {
  return x >= lo - kBranchSlack && x <= hi + kBranchSlack;
}

// Index of the solution whose angles all lie in [-pi/2, pi/2] (cosines >= 0),
// the one with the smallest largest |angle| if both do; -1 if none. Decided
// from the cosines alone, without computing the angles.
template <typename T>
int PickHalfPlane(const SubproblemSolutions<T>& s, bool two_angles) {
  int best = -1;
  double best_cos = 0;
  for (int k = 0; k < s.count; ++k) {
    const double a = Value(s.cos1[k]);
    const double b = two_angles ? Value(s.cos2[k]) : 1.0;
    if (a < -kBranchSlack || b < -kBranchSlack) continue;
    const double smallest = std::min(a, b);
    if (best < 0 || smallest > best_cos) {
      best = k;
      best_cos = smallest;
    }
  }
  return best;
}

template <typename T>
bool InHalfPlane(const SubproblemSolutions<T>& s, int k, bool two_angles) {
  return Value(s.cos1[k]) >= -kBranchSlack &&
         (!two_angles || Value(s.cos2[k]) >= -kBranchSlack);
}

// True when x + 2 pi k lies in the range for some integer k.
inline bool AnyTurnInRange(double x, const Range& range) {
  const double k = std::ceil((range.lo - x) / (2.0 * kPi));
  return x + 2.0 * kPi * k <= range.hi;
}

// Checks leg stroke, yaw, roll and gross rotation. Roll and gross rotation
// are multi-turn: any turn inside the range counts.
template <typename T>
Status CheckLimits(const SlaveGeometryT<T>& g,
                   const std::array<LegSolution<T>, 3>& legs,
                   const SlaveJoints<T>& q, bool principal_values) {
  for (int i = 0; i < 3; ++i) {
    if (!g.stroke[i].Contains(Value(legs[i].distance))) {
      return Status::kLegStrokeExceeded;
    }
  }
  if (!InRange(Value(q.m5), g.m5_limits.lo, g.m5_limits.hi)) {
    return Status::kYawOutOfRange;
  }
  const double m6 = Value(q.m6), t6 = Value(q.t[5]);
  if (principal_values ? !AnyTurnInRange(m6, g.m6_limits)
                       : !g.m6_limits.Contains(m6)) {
    return Status::kRollOutOfRange;
  }
  if (principal_values ? !AnyTurnInRange(t6, g.t6_limits)
                       : !g.t6_limits.Contains(t6)) {
    return Status::kGrossRotationOutOfRange;
  }
  return Status::kOk;
}

// Jacobian of the exact leg lengths by forward-mode autodiff (the screw term
// has no compact closed form).
inline Eigen::Matrix3d ExactLegJacobian(const SlaveGeometry& g,
                                        const std::array<double, 3>& t123) {
  using J3 = ceres::Jet<double, 3>;
  const SlaveGeometryT<J3> gj = g.Cast<J3>();
  std::array<J3, 3> th;
  for (int k = 0; k < 3; ++k) th[k] = J3(t123[k], k);
  const auto legs = SolveLegs(gj, th, LegModel::kExact);
  Eigen::Matrix3d J;
  for (int i = 0; i < 3; ++i) J.row(i) = legs[i].length.v.transpose();
  return J;
}

// Legs for the leg-side link of the four-bar at E_b = exp(xi_b1 th1)
// exp(xi_b2 th2) exp(xi_b3 th3).
template <typename T>
std::array<LegSolution<T>, 3> SolveLegsAt(const SlaveGeometryT<T>& g,
                                          const Pose<T>& E_b, LegModel model) {
  std::array<LegSolution<T>, 3> out;
  for (int i = 0; i < 3; ++i) {
    LegSolution<T>& leg = out[i];
    const Vec3<T> d = E_b * g.p_BoA_B[i] - g.p_BoU_B[i];
    leg.distance = d.norm();
    leg.length = leg.distance;
    if (model == LegModel::kApproximate) continue;
    // Exact model (thesis eqs. 2.74-2.82) in the leg frame L_i, whose zero
    // configuration is zero extension.
    const Mat3<T> R_BL = LegFrameRotation(g, i);
    const Vec3<T> p_top = R_BL.transpose() * d;
    const Mat3<T> R_top = R_BL.transpose() * E_b.R * R_BL;
    const SubproblemSolutions<T> s12 = Subproblem2(
        Vec3<T>(Vec3<T>::UnitX()), Vec3<T>(Vec3<T>::UnitY()),
        Vec3<T>(Vec3<T>::Zero()), Vec3<T>(T(0), T(0), leg.distance), p_top,
        1e-7);
    const int k12 = PickHalfPlane(s12, true);
    if (k12 < 0) {
      leg.ok = false;
      continue;
    }
    leg.th_l1 = s12.theta1[k12];
    leg.th_l2 = s12.theta2[k12];
    const Mat3<T> R_l12 = RotX(s12.sin1[k12], s12.cos1[k12]) * RotY(s12.sin2[k12], s12.cos2[k12]);
    // Remaining rotation exp(xi'_l4 th4) exp(xi_l5 th5) exp(xi_l6 th6), found
    // from the point (0, 1, 0) on the l6 axis.
    const Mat3<T> R_H = R_l12.transpose() * R_top;
    const Vec3<T> y(Vec3<T>::UnitY());
    const SubproblemSolutions<T> s45 =
        Subproblem2(Vec3<T>(Vec3<T>::UnitZ()), Vec3<T>(Vec3<T>::UnitX()),
                    Vec3<T>(Vec3<T>::Zero()), y, Vec3<T>(R_H * y), 1e-7);
    const int k45 = PickHalfPlane(s45, true);
    if (k45 < 0) {
      leg.ok = false;
      continue;
    }
    leg.th_l4 = s45.theta1[k45];
    leg.th_l5 = s45.theta2[k45];
    leg.length = leg.distance - g.h * leg.th_l4;
  }
  return out;
}

// ---- The subproblems of the IK, specialised to its coordinate axes ---------
//
// The generic Paden-Kahan subproblems (subproblems.h) take arbitrary axes;
// in the IK every axis is a coordinate axis and many vectors have zero
// components, so each one reduces to a few products and one square root.
// Each returns what the generic call returns (same solutions in the same
// order, tested in kinematics_test) and falls back to it for degenerate
// geometry.

// SP3 for th_t3: rotate the holder point p_h0 = (d2, 0, d1) about y through
// (0, 0, d1) until its squared distance to the origin is dist2.
template <typename T>
SubproblemSolutions<T> HolderDistanceSp3(const SlaveGeometryT<T>& g, const T& dist2,
                                         double tol = kSubproblemTolerance) {
  using std::abs;
  using std::sqrt;
  const T nu = abs(g.d2), nv = abs(g.d1);
  if (Value(nu) <= tol || Value(nv) <= tol) {
    return Subproblem3(Vec3<T>(Vec3<T>::UnitY()), Vec3<T>(T(0), T(0), g.d1),
                       Vec3<T>(g.d2, T(0), g.d1), Vec3<T>(Vec3<T>::Zero()), T(sqrt(dist2)),
                       tol, /*angles=*/false);
  }
  // Measured from the axis, u = (d2, 0, 0) and v = (0, 0, -d1): th0 = +-pi/2
  // (sine s0, cosine 0).
  SubproblemSolutions<T> out;
  const T s0 = g.d1 * g.d2 / (nu * nv);
  const T c = (nu * nu + nv * nv - dist2) / (T(2) * nu * nv);  // cos(th0 - th)
  const double cv = Value(c);
  if (std::abs(cv) > 1.0 + tol) return out;
  if (std::abs(cv) >= 1.0 - tol * tol) {  // tangent: one solution
    out.count = 1;
    out.sin1[0] = cv > 0 ? s0 : T(-s0);
    out.cos1[0] = T(0);
    return out;
  }
  const T sa = sqrt(T(1) - c * c);
  out.count = 2;
  out.sin1[0] = out.sin1[1] = s0 * c;
  out.cos1[0] = s0 * sa;
  out.cos1[1] = -(s0 * sa);
  return out;
}

// SP2 for (th_t1, th_t2): Rz(th1) Ry(th2) p = q with p = (px, 0, pz) (the
// holder point after th_t3 has no y component). Solution k of the generic
// SP2 passes through (sigma rho, 0, qz), sigma = -1 for k = 0 and +1 for
// k = 1, rho = |(qx, qy)|.
template <typename T>
SubproblemSolutions<T> StageSp2(const T& px, const T& pz, const Vec3<T>& q,
                                double tol = kSubproblemTolerance) {
  using std::sqrt;
  SubproblemSolutions<T> out;
  const T uu = px * px + pz * pz;
  const T rho2 = q[0] * q[0] + q[1] * q[1];
  const T vv = rho2 + q[2] * q[2];
  const double scale = 1.0 + std::sqrt(Value(uu));
  if (std::abs(Value(uu - vv)) > 2.0 * tol * scale) return out;
  if (Value(rho2) <= tol * tol * scale * scale) {  // q on the z axis: th1 free
    out.count = 1;
    out.degenerate = true;
    // Ry(th2) p = (0, 0, qz) in the xz plane.
    const T y = pz * T(0) - px * q[2], x = pz * q[2];
    const T n = sqrt(x * x + y * y);
    if (Value(n) > 0) {
      out.sin2[0] = y / n;
      out.cos2[0] = x / n;
    }
    return out;
  }
  const T rho = sqrt(rho2);
  const T inv_rho = T(1) / rho;
  for (int k = 0; k < 2; ++k) {
    const T b = k == 0 ? T(-rho) : rho;  // x of the intersection point
    out.sin1[k] = (k == 0 ? T(-q[1]) : q[1]) * inv_rho;
    out.cos1[k] = (k == 0 ? T(-q[0]) : q[0]) * inv_rho;
    // Ry(th2) (px, 0, pz) = (b, 0, qz): the rotation in the xz plane.
    const T y = pz * b - px * q[2], x = px * b + pz * q[2];
    const T inv = T(1) / sqrt(x * x + y * y);
    out.sin2[k] = y * inv;
    out.cos2[k] = x * inv;
  }
  out.count = 2;
  return out;
}

// SP2 for (th_t4, th_t5): Rx(th4) Ry(th5) (0, 0, -d1) = v (both measured
// from the holder point). Solution k of the generic SP2 passes through
// (vx, 0, sigma gamma), sigma = +1 for k = 0 and -1 for k = 1.
template <typename T>
SubproblemSolutions<T> HolderSp2(const T& d1, const Vec3<T>& v,
                                 double tol = kSubproblemTolerance) {
  using std::abs;
  using std::sqrt;
  SubproblemSolutions<T> out;
  const T uu = d1 * d1;
  const T n2 = v[1] * v[1] + v[2] * v[2];
  const T vv = v[0] * v[0] + n2;
  const double scale = 1.0 + std::abs(Value(d1));
  if (std::abs(Value(uu - vv)) > 2.0 * tol * scale || Value(uu) <= tol * tol) return out;
  const bool tangent = Value(n2) <= tol * tol * scale * scale;
  const int count = tangent ? 1 : 2;
  const T gamma = tangent ? T(0) : T(sqrt(n2));
  const T inv_gamma = tangent ? T(0) : T(T(1) / gamma);
  for (int k = 0; k < count; ++k) {
    const T c = k == 0 ? gamma : T(-gamma);  // z of the intersection point
    // th5 takes (0, 0, -d1) to (vx, 0, c); th4 takes that to v.
    const T y5 = -(d1 * v[0]), x5 = -(d1 * c);
    const T inv5 = T(1) / sqrt(x5 * x5 + y5 * y5);
    out.sin2[k] = y5 * inv5;
    out.cos2[k] = x5 * inv5;
    if (tangent) {
      out.degenerate = true;  // (vx, 0, 0) on the x axis: th4 free
    } else {
      out.sin1[k] = (k == 0 ? T(-v[1]) : v[1]) * inv_gamma;
      out.cos1[k] = (k == 0 ? v[2] : T(-v[2])) * inv_gamma;
    }
  }
  out.count = count;
  return out;
}

// ---- Branch choice ---------------------------------------------------------

enum class BranchStep {
  kTaken,    // *k is the solution to use
  kStop,     // no usable solution: out->status says why, the solve ends
  kMissing,  // an explicitly requested index does not exist
};

// The solution of one subproblem of the tool-holding chain: `want` (-1: the
// one with every angle in [-pi/2, pi/2], decided from the cosines) as in
// IkBranch. An explicit index outside the half-plane is taken and recorded
// in *out_of_range.
template <typename T>
BranchStep ChooseBranch(const SubproblemSolutions<T>& s, bool two_angles, int want,
                        IkSolution<T>* out, bool* out_of_range, int* k) {
  if (s.count == 0) {
    out->status = Status::kOutOfReach;
    return want < 0 ? BranchStep::kStop : BranchStep::kMissing;
  }
  if (want < 0) {
    *k = PickHalfPlane(s, two_angles);
    if (*k >= 0) return BranchStep::kTaken;
    out->status = Status::kBranchOutOfRange;
    return BranchStep::kStop;
  }
  if (want >= s.count) return BranchStep::kMissing;
  *k = want;
  if (!InHalfPlane(s, want, two_angles)) *out_of_range = true;
  return BranchStep::kTaken;
}

// Solves the IK with explicit branch indices (-1: feasible). Returns false
// when an index asks for a solution that does not exist.
//
// Everything runs on sines and cosines; the eight output angles are the
// only inverse trigonometric calls. Frames: t is the tool holder, Shaft the
// frame at the wrist centre (X_FShaft of the millirobot solution).
template <typename T>
bool SolveIkBranch(const SlaveGeometryT<T>& g, const Pose<T>& X_FE,
                   const IkOptions& options, IkSolution<T>* out) {
  *out = IkSolution<T>();
  const IkBranch& want = options.branch;
  bool out_of_range = false;  // an explicitly chosen branch is infeasible

  // 1. Millirobot.
  const MillirobotSolution<T> ms =
      SolveMillirobotIk(X_FE, want.millirobot, options.port_angles);
  if (want.millirobot >= ms.count && want.millirobot >= 0) return false;
  out->q.m4 = ms.m4;
  out->q.m5 = ms.m5;
  out->q.m6 = ms.m6;
  out->q.m123 = ms.m123;
  out->yaw_singular = ms.yaw_singular;
  out->branch.millirobot = want.millirobot;
  if (ms.status != Status::kOk) {
    out->status = ms.status;
    return true;
  }
  if (!InRange(Value(ms.m5), 0.0, kPi)) out_of_range = true;

  // 2. The tool holder: its rotation R_Bt = R_BF R_FShaft (only columns x and z
  //    are needed) and its point p_h, d4 up the shaft from the wrist centre.
  const Mat3<T>& R_BF = g.X_BF.R;
  const Vec3<T> x_t = R_BF * ms.X_FShaft.R.col(0);
  const Vec3<T> z_t = R_BF * ms.X_FShaft.R.col(2);
  const Vec3<T> p_h = g.X_BF.p + R_BF * X_FE.p + z_t * g.d4;

  // 3. th_t3 from the holder's distance to the origin.
  const SubproblemSolutions<T> s3 = HolderDistanceSp3(g, T(p_h.squaredNorm()));
  int k3 = -1;
  switch (ChooseBranch(s3, false, want.t3, out, &out_of_range, &k3)) {
    case BranchStep::kTaken: break;
    case BranchStep::kStop: return true;
    case BranchStep::kMissing: return false;
  }
  out->branch.t3 = k3;
  const T s3v = s3.sin1[k3], c3v = s3.cos1[k3];

  // 4. (th_t1, th_t2) on the holder point after th_t3,
  //    (0, 0, d1) + Ry(th_t3) (d2, 0, 0).
  const SubproblemSolutions<T> s12 = StageSp2(T(g.d2 * c3v), T(g.d1 - g.d2 * s3v), p_h);
  int k12 = -1;
  switch (ChooseBranch(s12, true, want.t12, out, &out_of_range, &k12)) {
    case BranchStep::kTaken: break;
    case BranchStep::kStop: return true;
    case BranchStep::kMissing: return false;
  }
  out->branch.t12 = k12;
  const T s1v = s12.sin1[k12], c1v = s12.cos1[k12];
  const T s2v = s12.sin2[k12], c2v = s12.cos2[k12];
  out->q.t[0] = Atan2(s1v, c1v);
  out->q.t[1] = Atan2(s2v, c2v);
  out->q.t[2] = Atan2(s3v, c3v);

  // The stage rotation R = Rz(th_t1) Ry(th_t2 + th_t3), shared by the tool
  // side (pivot d1) and the leg side (pivot d3) of the four-bar.
  const T s23 = s2v * c3v + c2v * s3v, c23 = c2v * c3v - s2v * s3v;
  const auto rotate_back = [&](const Vec3<T>& a) {  // R^T a
    const T x = c1v * a[0] + s1v * a[1], y = c1v * a[1] - s1v * a[0];
    return Vec3<T>(c23 * x - s23 * a[2], y, s23 * x + c23 * a[2]);
  };

  // 5. (th_t4, th_t5) on the t6-axis point (d2, 0, 0), which the holder
  //    carries to p_h - d1 z_t: in the frame after th_t3, measured from p_h0,
  //    v = R^T (p_h - d1 z_t) + (d1 sin th_t3 - d2, 0, -d1 cos th_t3).
  const Vec3<T> v = rotate_back(Vec3<T>(p_h - z_t * g.d1)) +
                    Vec3<T>(g.d1 * s3v - g.d2, T(0), T(-(g.d1 * c3v)));
  const SubproblemSolutions<T> s45 = HolderSp2(g.d1, v);
  int k45 = -1;
  switch (ChooseBranch(s45, true, want.t45, out, &out_of_range, &k45)) {
    case BranchStep::kTaken: break;
    case BranchStep::kStop: return true;
    case BranchStep::kMissing: return false;
  }
  out->branch.t45 = k45;
  const T s4v = s45.sin1[k45], c4v = s45.cos1[k45];
  const T s5v = s45.sin2[k45], c5v = s45.cos2[k45];
  out->q.t[3] = Atan2(s4v, c4v);
  out->q.t[4] = Atan2(s5v, c5v);

  // 6. th_t6 from the rotation that is left: Rz(th_t6) = (Rx(th_t4)
  //    Ry(th_t5))^T R^T R_Bt; its first column from R^T x_t.
  const Vec3<T> m = rotate_back(x_t);
  const T c6 = c5v * m[0] + s4v * s5v * m[1] - c4v * s5v * m[2];
  const T s6 = c4v * m[1] + s4v * m[2];
  out->q.t[5] = WrapToPi(Atan2(s6, c6));
  if (out->yaw_singular && options.previous != nullptr) {
    ContinuousSplit(options.previous->t[5], options.previous->m6, &out->q.t[5],
                    &out->q.m6);
    out->q.t[5] = WrapToPi(out->q.t[5]);
    out->q.m6 = WrapToPi(out->q.m6);
  }

  // 7. Legs, on the leg side of the four-bar:
  //    E_b = [R, Rz(th_t1) Ry(th_t2) (-d3 sin th_t3, 0, d3 (1 - cos th_t3))].
  Mat3<T> R;
  R << c1v * c23, -s1v, c1v * s23, s1v * c23, c1v, s1v * s23, -s23, T(0), c23;
  const T bx = -(g.d3 * s3v), bz = g.d3 * (T(1) - c3v);
  const T rx = c2v * bx + s2v * bz, rz = c2v * bz - s2v * bx;  // Ry(th_t2) b
  const Pose<T> E_b = Pose<T>::Make(R, Vec3<T>(c1v * rx, s1v * rx, rz));
  out->legs = SolveLegsAt(g, E_b, options.legs);
  for (int i = 0; i < 3; ++i) {
    out->q.l[i] = out->legs[i].length;
    if (!out->legs[i].ok) {
      out->status = Status::kBranchOutOfRange;
      return true;
    }
  }
  if (out_of_range) {
    out->status = Status::kBranchOutOfRange;
    return true;
  }
  if (options.check_limits) {
    out->status = CheckLimits(g, out->legs, out->q, /*principal_values=*/true);
  }
  return true;
}

}  // namespace internal

template <typename T>
MillirobotSolution<T> SolveMillirobotIk(const Pose<T>& X_FE, int branch,
                                        bool port_angles) {
  using std::sqrt;
  MillirobotSolution<T> out;
  if (!internal::AllFinite(X_FE)) {
    out.status = Status::kInvalidInput;
    return out;
  }
  // The port seen from E; its distance is the insertion.
  const Vec3<T> p = -(X_FE.R.transpose() * X_FE.p);
  const T L2 = p.squaredNorm();
  out.m4 = sqrt(L2);
  if (Value(out.m4) < internal::kMinInsertion) {
    out.status = Status::kWristAtPort;
    return out;
  }
  // Rz(th_m6) Rx(-th_m5) (0, 0, th_m4) = p, i.e. (-r sin th_m6, r cos th_m6,
  // th_m4 cos th_m5) with r = th_m4 sin th_m5: SP2 about +z then -x in closed
  // form. Solution 0 has r < 0 (yaw in [-pi, 0]), solution 1 r > 0, as the
  // generic Subproblem2 orders them; close to the z axis there is one
  // (tangent) solution with th_m6 free (set to 0).
  const T r2 = p[0] * p[0] + p[1] * p[1];
  const double tol = internal::kMillirobotTangentTolerance, scale = 1.0 + Value(out.m4);
  const bool tangent = Value(r2) <= tol * tol * scale * scale;
  out.count = tangent ? 1 : 2;
  int k = branch;
  if (k < 0) {
    k = tangent ? 0 : 1;  // yaw in [0, pi]
  } else if (k >= out.count) {
    out.status = Status::kOutOfReach;
    return out;
  }
  const T inv_m4 = T(1) / out.m4;
  T s5, c5 = p[2] * inv_m4, s6(0), c6(1);
  if (tangent) {
    s5 = T(0);
    c5 = T(Value(p[2]) >= 0 ? 1.0 : -1.0);
  } else {
    const T r = sqrt(r2);
    const T inv_r = T(1) / r;
    s5 = (k == 0 ? T(-r) : r) * inv_m4;
    s6 = (k == 0 ? p[0] : T(-p[0])) * inv_r;
    c6 = (k == 0 ? T(-p[1]) : p[1]) * inv_r;
  }
  out.m6 = Atan2(s6, c6);
  out.m5 = Atan2(s5, c5);
  const double yaw = Value(out.m5);
  out.yaw_singular = tangent || std::abs(yaw) < internal::kYawSingularTolerance ||
                     std::abs(kPi - std::abs(yaw)) < internal::kYawSingularTolerance;
  // R_FShaft = R_FE Rz(th_m6) Rx(-th_m5), by columns.
  const Mat3<T>& R = X_FE.R;
  out.X_FShaft.p = X_FE.p;
  out.X_FShaft.R.col(0) = R.col(0) * c6 + R.col(1) * s6;
  out.X_FShaft.R.col(2) = R.col(0) * T(-(s6 * s5)) + R.col(1) * T(c6 * s5) + R.col(2) * c5;
  out.X_FShaft.R.col(1) = out.X_FShaft.R.col(2).cross(out.X_FShaft.R.col(0));
  if (port_angles) out.m123 = internal::PortAngles(out.X_FShaft.R);
  return out;
}

template <typename T>
Pose<T> MillirobotFk(const std::array<T, 3>& m123, const T& m4, const T& m5,
                     const T& m6) {
  const Mat3<T> R_FShaft = RotX(m123[0]) * RotY(m123[1]) * RotZ(T(-m123[2]));
  const Pose<T> X_FShaft = Pose<T>::Make(R_FShaft, R_FShaft * Vec3<T>(T(0), T(0), -m4));
  return X_FShaft * Pose<T>::Make(Mat3<T>(RotX(m5) * RotZ(T(-m6))),
                              Vec3<T>(Vec3<T>::Zero()));
}

template <typename T>
std::array<LegSolution<T>, 3> SolveLegs(const SlaveGeometryT<T>& g,
                                        const std::array<T, 3>& t123,
                                        LegModel model) {
  return internal::SolveLegsAt(g, internal::StageMotion(t123, g.d3), model);
}

template <typename T>
IkSolution<T> SolveIk(const SlaveGeometryT<T>& g, const Pose<T>& X_FE,
                      const IkOptions& options) {
  IkSolution<T> out;
  internal::SolveIkBranch(g, X_FE, options, &out);
  return out;
}

template <typename T>
std::vector<IkSolution<T>> EnumerateIk(const SlaveGeometryT<T>& g,
                                       const Pose<T>& X_FE,
                                       IkOptions options) {
  std::vector<IkSolution<T>> all;
  for (int a = 0; a < 2; ++a) {
    for (int b = 0; b < 2; ++b) {
      for (int c = 0; c < 2; ++c) {
        for (int d = 0; d < 2; ++d) {
          options.branch = {a, b, c, d};
          IkSolution<T> s;
          if (internal::SolveIkBranch(g, X_FE, options, &s)) {
            all.push_back(s);
          }
        }
      }
    }
  }
  return all;
}

template <typename T>
Pose<T> ChainFk(const SlaveGeometryT<T>& g, const std::array<T, 6>& t,
                const T& m5, const T& m6) {
  using internal::AboutPoint;
  const Vec3<T> c(g.d2, T(0), g.d1);
  const Vec3<T> k_axis(g.d2, T(0), T(0));
  const Pose<T> G = internal::StageMotion<T>({t[0], t[1], t[2]}, g.d1) *
                    AboutPoint(Mat3<T>(RotX(t[3]) * RotY(t[4])), c) *
                    AboutPoint(RotZ(t[5]), k_axis);
  const Pose<T> X_BW = G * Pose<T>::Translation(Vec3<T>(g.d2, T(0), g.d1 - g.d4));
  return g.X_BF.inverse() * X_BW *
         Pose<T>::Make(Mat3<T>(RotX(m5) * RotZ(T(-m6))), Vec3<T>(Vec3<T>::Zero()));
}

template <typename T>
FkSolution<T> SolveFk(const SlaveGeometryT<T>& g, const std::array<T, 3>& l,
                      const T& t6, const T& m5, const T& m6,
                      const FkOptions& options) {
  using std::atan2;
  using std::sqrt;
  FkSolution<T> out;
  out.q.l = l;
  out.q.t[5] = t6;
  out.q.m5 = m5;
  out.q.m6 = m6;
  for (const T& x : {l[0], l[1], l[2], t6, m5, m6}) {
    if (!std::isfinite(Value(x))) {
      out.status = Status::kInvalidInput;
      return out;
    }
  }

  // Newton on the leg equations, in double.
  const SlaveGeometry gd = g.template Cast<double>();
  const Eigen::Vector3d target(Value(l[0]), Value(l[1]), Value(l[2]));
  std::array<double, 3> th = options.warm_start.value_or(std::array<double, 3>{0, 0, 0});
  const auto residual = [&](const std::array<double, 3>& x) {
    const auto legs = SolveLegs(gd, x, options.legs);
    Eigen::Vector3d r;
    for (int i = 0; i < 3; ++i) {
      r[i] = legs[i].ok ? legs[i].length - target[i]
                        : std::numeric_limits<double>::infinity();
    }
    return r;
  };
  Eigen::Vector3d r = residual(th);
  Eigen::Matrix3d J = Eigen::Matrix3d::Identity();
  bool converged = false;
  int it = 0;
  for (; it <= options.max_iterations; ++it) {
    if (r.lpNorm<Eigen::Infinity>() < options.tolerance) {
      converged = true;
      break;
    }
    if (it == options.max_iterations) break;
    J = options.legs == LegModel::kExact ? internal::ExactLegJacobian(gd, th)
                                         : LegDistanceJacobian(gd, th);
    if (std::abs(J.determinant()) < 1e-12) {
      out.status = Status::kSingular;
      out.iterations = it;
      out.residual = r.lpNorm<Eigen::Infinity>();
      return out;
    }
    const Eigen::Vector3d step = J.partialPivLu().solve(r);
    // Backtracking keeps Newton from jumping to a far branch.
    double alpha = 1.0;
    bool improved = false;
    for (int k = 0; k < 30; ++k, alpha *= 0.5) {
      std::array<double, 3> trial;
      for (int j = 0; j < 3; ++j) trial[j] = th[j] - alpha * step[j];
      const Eigen::Vector3d rt = residual(trial);
      if (rt.lpNorm<Eigen::Infinity>() < r.lpNorm<Eigen::Infinity>()) {
        th = trial;
        r = rt;
        improved = true;
        break;
      }
    }
    if (!improved) break;
  }
  out.iterations = it;
  out.residual = r.lpNorm<Eigen::Infinity>();
  if (!converged) {
    out.status = Status::kNoConvergence;
    return out;
  }

  std::array<T, 3> t123;
  if constexpr (std::is_same_v<T, double>) {
    t123 = th;
  } else {
    // Implicit function theorem: one Newton step in T at the solution gives
    // d(theta)/d(inputs) = -J^-1 d(r)/d(inputs).
    J = options.legs == LegModel::kExact ? internal::ExactLegJacobian(gd, th)
                                         : LegDistanceJacobian(gd, th);
    const Eigen::Matrix3d Jinv = J.inverse();
    std::array<T, 3> th_t{T(th[0]), T(th[1]), T(th[2])};
    const auto legs = SolveLegs(g, th_t, options.legs);
    for (int i = 0; i < 3; ++i) {
      T step(0);
      for (int j = 0; j < 3; ++j) step += Jinv(i, j) * (legs[j].length - l[j]);
      t123[i] = th_t[i] - step;
    }
  }
  for (int k = 0; k < 3; ++k) out.q.t[k] = t123[k];
  for (int k = 0; k < 3; ++k) {
    if (!internal::InRange(th[k], -kPi / 2, kPi / 2)) {
      out.status = Status::kBranchOutOfRange;
    }
  }

  // Fulcrum constraint: the shaft from the holder points at the port.
  const Vec3<T> gamma = internal::StageMotion(t123, g.d1).inverse() * g.X_BF.p -
                        Vec3<T>(g.d2, T(0), g.d1);
  out.q.t[3] = Atan2(gamma.y(), T(-gamma.z()));
  out.q.t[4] = Atan2(T(-gamma.x()),
                     sqrt(gamma.y() * gamma.y() + gamma.z() * gamma.z()));
  out.X_FE = ChainFk(g, out.q.t, m5, m6);
  // Shaft frame at the wrist and insertion (port at the origin of F).
  const Pose<T> X_FShaft = out.X_FE * Pose<T>::Make(Mat3<T>(RotZ(m6) * RotX(T(-m5))),
                                                Vec3<T>(Vec3<T>::Zero()));
  out.q.m4 = -X_FShaft.R.col(2).dot(X_FShaft.p);
  out.q.m123 = internal::PortAngles(X_FShaft.R);
  if (out.status == Status::kOk && options.check_limits) {
    out.status = internal::CheckLimits(g, SolveLegs(g, t123, LegModel::kApproximate),
                                       out.q, /*principal_values=*/false);
  }
  return out;
}

}  // namespace rtw

#endif  // RTW_SRC_KINEMATICS_IMPL_H_
