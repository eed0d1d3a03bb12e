// Paden-Kahan subproblems (Murray, Li, Sastry, sec. 3.2.2), returning every
// solution and saying when there is none.
//
//   SP1: rotate p about one axis onto q.                      0 or 1 solution
//   SP2: rotate p about two intersecting axes onto q,
//        exp(xi1 th1) exp(xi2 th2) p = q.                     0, 1 or 2
//   SP3: rotate p about one axis until |exp(xi th) p - q| = delta.  0, 1 or 2
//
// Axes are unit vectors w through a point r. Templated on the scalar (double or
// ceres::Jet); branches look at values only.
//
// Derivatives: exact where the solution is isolated and the square roots are
// of positive numbers. They do not exist (and jets carry no meaningful
// derivative) at the degenerate cases flagged below, nor for SP2/SP3 at the
// tangent case where two solutions merge (the square root argument is clamped
// to zero there, which gives a finite but wrong derivative).
#ifndef RTW_SRC_SUBPROBLEMS_H_
#define RTW_SRC_SUBPROBLEMS_H_

#include <array>
#include <cmath>

#include "src/se3.h"

namespace rtw {

// Absolute tolerance (m, for geometry of ~0.1-1 m) for "the data are
// consistent" tests inside the subproblems.
inline constexpr double kSubproblemTolerance = 1e-9;

template <typename T>
struct SubproblemSolutions {
  int count = 0;                        // number of solutions: 0, 1 or 2
  std::array<T, 2> theta1{T(0), T(0)};  // SP1/SP3: the angle; SP2: th1
  std::array<T, 2> theta2{T(0), T(0)};  // SP2: th2 (unused for SP1/SP3)
  // An angle is arbitrary (the point lies on its axis); it was set to 0. For
  // SP2 also set for parallel axes (then count = 0: not an SP2 instance).
  bool degenerate = false;
};

// SP1: th with exp(xi th) p = q, xi revolute about unit w through r.
template <typename T>
SubproblemSolutions<T> Subproblem1(const Vec3<T>& w, const Vec3<T>& r,
                                   const Vec3<T>& p, const Vec3<T>& q,
                                   double tol = kSubproblemTolerance) {
  using std::abs;
  using std::atan2;
  SubproblemSolutions<T> out;
  const Vec3<T> u = p - r;
  const Vec3<T> v = q - r;
  const T wu = w.dot(u), wv = w.dot(v);
  const Vec3<T> up = u - w * wu;
  const Vec3<T> vp = v - w * wv;
  const double nu = Value(up.norm()), nv = Value(vp.norm());
  if (std::abs(Value(wu - wv)) > tol || std::abs(nu - nv) > tol) return out;
  out.count = 1;
  if (nu <= tol) {  // p (and q) on the axis: any angle works
    out.degenerate = true;
    return out;
  }
  out.theta1[0] = atan2(w.dot(up.cross(vp)), up.dot(vp));
  return out;
}

// SP2: (th1, th2) with exp(xi1 th1) exp(xi2 th2) p = q; the axes w1, w2 meet
// at r.
template <typename T>
SubproblemSolutions<T> Subproblem2(const Vec3<T>& w1, const Vec3<T>& w2,
                                   const Vec3<T>& r, const Vec3<T>& p,
                                   const Vec3<T>& q,
                                   double tol = kSubproblemTolerance) {
  using std::sqrt;
  SubproblemSolutions<T> out;
  const Vec3<T> u = p - r;
  const Vec3<T> v = q - r;
  const Vec3<T> w12 = w1.cross(w2);
  const T s2 = w12.squaredNorm();  // sin^2 of the angle between the axes
  if (Value(s2) <= tol * tol) {    // parallel axes
    out.degenerate = true;
    return out;
  }
  if (std::abs(Value(u.norm() - v.norm())) > tol) return out;
  const T c12 = w1.dot(w2);
  const T den = c12 * c12 - T(1);
  const T alpha = (c12 * w2.dot(u) - w1.dot(v)) / den;
  const T beta = (c12 * w1.dot(v) - w2.dot(u)) / den;
  const T g2 = (u.squaredNorm() - alpha * alpha - beta * beta -
                T(2) * alpha * beta * c12) / s2;
  const double scale = 1.0 + Value(u.norm());
  if (Value(g2) < -tol * scale) return out;
  const bool tangent = Value(g2) <= tol * tol * scale * scale;
  const T gamma = tangent ? T(0) : sqrt(g2);
  const int n = tangent ? 1 : 2;
  for (int k = 0; k < n; ++k) {
    const T g = k == 0 ? gamma : -gamma;
    const Vec3<T> c = r + alpha * w1 + beta * w2 + g * w12;
    // exp(xi2 th2) p = c, then exp(xi1 th1) c = q.
    const SubproblemSolutions<T> s2sol = Subproblem1(w2, r, p, c, 1e3 * tol);
    const SubproblemSolutions<T> s1sol = Subproblem1(w1, r, c, q, 1e3 * tol);
    if (s1sol.count == 0 || s2sol.count == 0) continue;
    out.degenerate = out.degenerate || s1sol.degenerate || s2sol.degenerate;
    out.theta1[out.count] = s1sol.theta1[0];
    out.theta2[out.count] = s2sol.theta1[0];
    ++out.count;
  }
  return out;
}

// SP3: th with |exp(xi th) p - q| = delta, xi revolute about unit w through r.
// Angles are returned in (-pi, pi].
template <typename T>
SubproblemSolutions<T> Subproblem3(const Vec3<T>& w, const Vec3<T>& r,
                                   const Vec3<T>& p, const Vec3<T>& q,
                                   const T& delta,
                                   double tol = kSubproblemTolerance) {
  using std::acos;
  using std::atan2;
  SubproblemSolutions<T> out;
  const Vec3<T> u = p - r;
  const Vec3<T> v = q - r;
  const Vec3<T> up = u - w * w.dot(u);
  const Vec3<T> vp = v - w * w.dot(v);
  const T dw = w.dot(p - q);
  const T dp2 = delta * delta - dw * dw;  // delta' squared
  const T nu = up.norm(), nv = vp.norm();
  if (Value(nu) <= tol || Value(nv) <= tol) {
    // The distance does not depend on th.
    const double dist2 = Value((up - vp).squaredNorm());
    if (std::abs(dist2 - Value(dp2)) <= tol * (1.0 + std::abs(dist2))) {
      out.count = 1;
      out.degenerate = true;
    }
    return out;
  }
  const T th0 = atan2(w.dot(up.cross(vp)), up.dot(vp));
  const T c = (nu * nu + nv * nv - dp2) / (T(2) * nu * nv);
  const double cv = Value(c);
  if (std::abs(cv) > 1.0 + tol) return out;
  if (std::abs(cv) >= 1.0 - tol * tol) {  // tangent: one (double) solution
    out.count = 1;
    out.theta1[0] = WrapToPi(cv > 0 ? th0 : th0 + T(kPi));
    return out;
  }
  const T a = acos(c);
  out.count = 2;
  out.theta1[0] = WrapToPi(th0 - a);
  out.theta1[1] = WrapToPi(th0 + a);
  return out;
}

}  // namespace rtw

#endif  // RTW_SRC_SUBPROBLEMS_H_
