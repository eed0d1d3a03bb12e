// Template definitions of kinematics.h. Include this only to instantiate the
// kinematics for a scalar type that kinematics.cc does not instantiate.
#ifndef RTW_SRC_KINEMATICS_IMPL_H_
#define RTW_SRC_KINEMATICS_IMPL_H_

#include <algorithm>
#include <cmath>

#include <Eigen/LU>
#include <ceres/jet.h>

#include "src/continuity.h"
#include "src/kinematics.h"
#include "src/subproblems.h"

namespace rtw {
namespace internal {

// Below this insertion (m) the wrist is at the port.
inline constexpr double kMinInsertion = 1e-9;
// Yaw closer than this (rad) to 0 or pi is the wrist singularity.
inline constexpr double kYawSingularTolerance = 1e-9;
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

// Port ball-joint angles from R_FW = Rx(m1) Ry(m2) Rz(-m3).
template <typename T>
std::array<T, 3> PortAngles(const Mat3<T>& R) {
  using std::atan2;
  using std::sqrt;
  return {atan2(-R(1, 2), R(2, 2)),
          atan2(R(0, 2), sqrt(R(1, 2) * R(1, 2) + R(2, 2) * R(2, 2))),
          atan2(R(0, 1), R(0, 0))};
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

template <typename T>
T Angle1(const SubproblemSolutions<T>& s, int k) {
  using std::atan2;
  return atan2(s.sin1[k], s.cos1[k]);
}
template <typename T>
T Angle2(const SubproblemSolutions<T>& s, int k) {
  using std::atan2;
  return atan2(s.sin2[k], s.cos2[k]);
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
    const Vec3<T> d = E_b * g.p_BoA_B[i] - g.p_BoB_B[i];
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

// Solves the IK with explicit branch indices (-1: feasible). Returns false
// when an index asks for a solution that does not exist.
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

  // 2. Desired tool-holder pose: d4 up the shaft from the wrist centre.
  const Vec3<T> p_h0(g.d2, T(0), g.d1);  // holder point at zero configuration
  const Vec3<T> pivot(T(0), T(0), g.d1);
  // X_Bt = X_BF X_FW [I, (0, 0, d4)] and G = X_Bt g_t(0)^-1, with the
  // translations applied directly (no 3x3 products).
  const Mat3<T> R_Bt = g.X_BF.R * ms.X_FW.R;
  const Vec3<T> p_h = g.X_BF * Vec3<T>(ms.X_FW.p + ms.X_FW.R.col(2) * g.d4);
  const Pose<T> G = Pose<T>::Make(R_Bt, p_h - R_Bt * p_h0);

  // 3. th_t3 by SP3: the holder's distance to the origin is |p_h|.
  const SubproblemSolutions<T> s3 = Subproblem3(
      Vec3<T>(Vec3<T>::UnitY()), pivot, p_h0, Vec3<T>(Vec3<T>::Zero()),
      T(p_h.norm()), kSubproblemTolerance, /*angles=*/false);
  if (s3.count == 0) {
    out->status = Status::kOutOfReach;
    return want.t3 < 0;
  }
  int k3 = want.t3;
  if (k3 < 0) {
    k3 = PickHalfPlane(s3, false);
    if (k3 < 0) {
      out->status = Status::kBranchOutOfRange;
      return true;
    }
  } else if (k3 >= s3.count) {
    return false;
  } else if (!InHalfPlane(s3, k3, false)) {
    out_of_range = true;
  }
  out->branch.t3 = k3;
  // Sines and cosines of th_t1..th_t3 build the rotations; the angles are
  // only taken (atan2) for the output.
  std::array<T, 3> t123, sn, cs;
  sn[2] = s3.sin1[k3];
  cs[2] = s3.cos1[k3];
  t123[2] = Angle1(s3, k3);

  // 4. (th_t1, th_t2) by SP2 on the rotated holder point.
  const Vec3<T> p3 = AboutPoint(RotY(sn[2], cs[2]), pivot) * p_h0;
  const SubproblemSolutions<T> s12 =
      Subproblem2(Vec3<T>(Vec3<T>::UnitZ()), Vec3<T>(Vec3<T>::UnitY()),
                  Vec3<T>(Vec3<T>::Zero()), p3, p_h, kSubproblemTolerance,
                  /*angles=*/false);
  if (s12.count == 0) {
    out->status = Status::kOutOfReach;
    return want.t12 < 0;
  }
  int k12 = want.t12;
  if (k12 < 0) {
    k12 = PickHalfPlane(s12, true);
    if (k12 < 0) {
      out->status = Status::kBranchOutOfRange;
      return true;
    }
  } else if (k12 >= s12.count) {
    return false;
  } else if (!InHalfPlane(s12, k12, true)) {
    out_of_range = true;
  }
  out->branch.t12 = k12;
  sn[0] = s12.sin1[k12];
  cs[0] = s12.cos1[k12];
  sn[1] = s12.sin2[k12];
  cs[1] = s12.cos2[k12];
  t123[0] = Angle1(s12, k12);
  t123[1] = Angle2(s12, k12);
  for (int k = 0; k < 3; ++k) out->q.t[k] = t123[k];

  // 5. (th_t4, th_t5) by SP2 on a point of the t6 axis.
  // E_t^-1 G; E_t and the leg side E_b share their rotation.
  const Pose<T> E_t = StageMotion(sn, cs, g.d1);
  const Mat3<T> Rt_T = E_t.R.transpose();
  const Pose<T> M = Pose<T>::Make(Rt_T * G.R, Rt_T * (G.p - E_t.p));
  const Vec3<T> k_axis(g.d2, T(0), T(0));  // on the t6 axis
  const SubproblemSolutions<T> s45 =
      Subproblem2(Vec3<T>(Vec3<T>::UnitX()), Vec3<T>(Vec3<T>::UnitY()), p_h0,
                  k_axis, Vec3<T>(M * k_axis), kSubproblemTolerance,
                  /*angles=*/false);
  if (s45.count == 0) {
    out->status = Status::kOutOfReach;
    return want.t45 < 0;
  }
  int k45 = want.t45;
  if (k45 < 0) {
    k45 = PickHalfPlane(s45, true);
    if (k45 < 0) {
      out->status = Status::kBranchOutOfRange;
      return true;
    }
  } else if (k45 >= s45.count) {
    return false;
  } else if (!InHalfPlane(s45, k45, true)) {
    out_of_range = true;
  }
  out->branch.t45 = k45;
  out->q.t[3] = Angle1(s45, k45);
  out->q.t[4] = Angle2(s45, k45);

  // 6. th_t6 by SP1 on the origin (off the t6 axis).
  const Pose<T> P45 = AboutPoint(
      Mat3<T>(RotX(s45.sin1[k45], s45.cos1[k45]) * RotY(s45.sin2[k45], s45.cos2[k45])),
      p_h0);
  const SubproblemSolutions<T> s6 =
      Subproblem1(Vec3<T>(Vec3<T>::UnitZ()), k_axis, Vec3<T>(Vec3<T>::Zero()),
                  Vec3<T>(P45.inverse() * M.p), 1e-7);
  if (s6.count == 0) {
    out->status = Status::kOutOfReach;
    return true;
  }
  out->q.t[5] = WrapToPi(s6.theta1[0]);
  if (out->yaw_singular && options.previous != nullptr) {
    ContinuousSplit(options.previous->t[5], options.previous->m6, &out->q.t[5],
                    &out->q.m6);
    out->q.t[5] = WrapToPi(out->q.t[5]);
    out->q.m6 = WrapToPi(out->q.m6);
  }

  // 7. Legs.
  // E_b = [R, R12 ((0,0,d3) - Ry(t3) (0,0,d3))] with R = E_t.R.
  const Mat3<T> R12 = RotZ(sn[0], cs[0]) * RotY(sn[1], cs[1]);
  const Vec3<T> b_pivot(T(0), T(0), g.d3);
  const Pose<T> E_b =
      Pose<T>::Make(E_t.R, R12 * Vec3<T>(b_pivot - RotY(sn[2], cs[2]) * b_pivot));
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
  using std::abs;
  MillirobotSolution<T> out;
  if (!internal::AllFinite(X_FE)) {
    out.status = Status::kInvalidInput;
    return out;
  }
  // The port seen from E; its distance is the insertion.
  const Vec3<T> p = -(X_FE.R.transpose() * X_FE.p);
  out.m4 = p.norm();
  if (Value(out.m4) < internal::kMinInsertion) {
    out.status = Status::kWristAtPort;
    return out;
  }
  // exp(-xi_m6 th_m6) exp(-xi_m5 th_m5) (0, 0, th_m4) = p: rotations about +z
  // by th_m6 and about -x by th_m5.
  const SubproblemSolutions<T> s = Subproblem2(
      Vec3<T>(Vec3<T>::UnitZ()), Vec3<T>(-Vec3<T>::UnitX()),
      Vec3<T>(Vec3<T>::Zero()), Vec3<T>(T(0), T(0), out.m4), p, 1e-7,
      /*angles=*/false);
  out.count = s.count;
  if (s.count == 0) {
    out.status = Status::kOutOfReach;
    return out;
  }
  int k = branch;
  if (k < 0) {
    for (int j = 0; j < s.count; ++j) {
      if (Value(s.sin2[j]) >= -internal::kBranchSlack) {  // yaw in [0, pi]
        k = j;
        break;
      }
    }
    if (k < 0) k = 0;  // tangent case at yaw = pi: take the only one
  } else if (k >= s.count) {
    out.status = Status::kOutOfReach;
    return out;
  }
  out.m6 = internal::Angle1(s, k);
  out.m5 = internal::Angle2(s, k);
  const double yaw = Value(out.m5);
  out.yaw_singular = s.degenerate || std::abs(yaw) < internal::kYawSingularTolerance ||
                     std::abs(kPi - std::abs(yaw)) < internal::kYawSingularTolerance;
  out.X_FW = X_FE * Pose<T>::Make(Mat3<T>(RotZ(s.sin1[k], s.cos1[k]) *
                                          RotX(T(-s.sin2[k]), s.cos2[k])),
                                  Vec3<T>(Vec3<T>::Zero()));
  if (port_angles) out.m123 = internal::PortAngles(out.X_FW.R);
  return out;
}

template <typename T>
Pose<T> MillirobotFk(const std::array<T, 3>& m123, const T& m4, const T& m5,
                     const T& m6) {
  const Mat3<T> R_FW = RotX(m123[0]) * RotY(m123[1]) * RotZ(T(-m123[2]));
  const Pose<T> X_FW = Pose<T>::Make(R_FW, R_FW * Vec3<T>(T(0), T(0), -m4));
  return X_FW * Pose<T>::Make(Mat3<T>(RotX(m5) * RotZ(T(-m6))),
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
  out.q.t[3] = atan2(gamma.y(), T(-gamma.z()));
  out.q.t[4] = atan2(T(-gamma.x()),
                     sqrt(gamma.y() * gamma.y() + gamma.z() * gamma.z()));
  out.X_FE = ChainFk(g, out.q.t, m5, m6);
  // Shaft frame at the wrist and insertion (port at the origin of F).
  const Pose<T> X_FW = out.X_FE * Pose<T>::Make(Mat3<T>(RotZ(m6) * RotX(T(-m5))),
                                                Vec3<T>(Vec3<T>::Zero()));
  out.q.m4 = -X_FW.R.col(2).dot(X_FW.p);
  out.q.m123 = internal::PortAngles(X_FW.R);
  if (out.status == Status::kOk && options.check_limits) {
    out.status = internal::CheckLimits(g, SolveLegs(g, t123, LegModel::kApproximate),
                                       out.q, /*principal_values=*/false);
  }
  return out;
}

}  // namespace rtw

#endif  // RTW_SRC_KINEMATICS_IMPL_H_
