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

#include "rtwin/src/se3.h"

namespace rtw {

// Absolute tolerance (m, for geometry of ~0.1-1 m) for "the data are
// consistent" tests inside the subproblems.
inline constexpr double kSubproblemTolerance = 1e-9;

template <typename T>
struct SubproblemSolutions {
  int count = 0;                        // number of solutions: 0, 1 or 2
  std::array<T, 2> theta1{T(0), T(0)};  // SP1/SP3: the angle; SP2: th1
  std::array<T, 2> theta2{T(0), T(0)};  // SP2: th2 (unused for SP1/SP3)
  // Sine and cosine of each angle. Always filled; the angles themselves only
  // when asked for (atan2 dominates the cost of the IK, and a branch can be
  // chosen from signs of sines and cosines).
  std::array<T, 2> sin1{T(0), T(0)}, cos1{T(1), T(1)};
  std::array<T, 2> sin2{T(0), T(0)}, cos2{T(1), T(1)};
  // An angle is arbitrary (the point lies on its axis); it was set to 0. For
  // SP2 also set for parallel axes (then count = 0: not an SP2 instance).
  bool degenerate = false;
};

// SP1: th with exp(xi th) p = q, xi revolute about unit w through r.
template <typename T>
SubproblemSolutions<T> Subproblem1(const Vec3<T>& w, const Vec3<T>& r,
                                   const Vec3<T>& p, const Vec3<T>& q,
                                   double tol = kSubproblemTolerance,
                                   bool angles = true) {
  using std::abs;
  using std::atan2;
  using std::sqrt;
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
  const T y = w.dot(up.cross(vp)), x = up.dot(vp);
  const T norm = sqrt(x * x + y * y);
  out.sin1[0] = y / norm;
  out.cos1[0] = x / norm;
  if (angles) out.theta1[0] = atan2(y, x);
  return out;
}

namespace internal {

// Sine and cosine of the rotation about unit w taking u onto v (both measured
// from a point of the axis), when u and v are known to be consistent. Returns
// false (sine 0, cosine 1) when u lies on the axis.
template <typename T>
bool RotationSinCos(const Vec3<T>& w, const Vec3<T>& u, const Vec3<T>& v,
                    double tol, T* sin_out, T* cos_out) {
  using std::sqrt;
  // Written out by components: this runs a dozen times per IK and Eigen's
  // expression templates on 3-vectors cost several times more here.
  const T wu = w[0] * u[0] + w[1] * u[1] + w[2] * u[2];
  const T wv = w[0] * v[0] + w[1] * v[1] + w[2] * v[2];
  // w . (u' x v') = w . (u x v); u' . v' = u . v - (w . u)(w . v).
  const T cx = u[1] * v[2] - u[2] * v[1];
  const T cy = u[2] * v[0] - u[0] * v[2];
  const T cz = u[0] * v[1] - u[1] * v[0];
  const T y = w[0] * cx + w[1] * cy + w[2] * cz;
  const T x = u[0] * v[0] + u[1] * v[1] + u[2] * v[2] - wu * wv;
  const T n2 = x * x + y * y;
  const T uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
  if (Value(uu - wu * wu) <= tol * tol || Value(n2) == 0.0) {
    *sin_out = T(0);
    *cos_out = T(1);
    return false;
  }
  const T inv = T(1) / sqrt(n2);
  *sin_out = y * inv;
  *cos_out = x * inv;
  return true;
}

}  // namespace internal

// SP2: (th1, th2) with exp(xi1 th1) exp(xi2 th2) p = q; the axes w1, w2 meet
// at r. With angles = false only the sines and cosines are filled.
template <typename T>
SubproblemSolutions<T> Subproblem2(const Vec3<T>& w1, const Vec3<T>& w2,
                                   const Vec3<T>& r, const Vec3<T>& p,
                                   const Vec3<T>& q,
                                   double tol = kSubproblemTolerance,
                                   bool angles = true) {
  using std::atan2;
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
  const T uu = u.squaredNorm();
  const double scale = 1.0 + std::sqrt(Value(uu));
  if (std::abs(Value(uu - v.squaredNorm())) > 2.0 * tol * scale) return out;
  const T c12 = w1.dot(w2);
  const T den = c12 * c12 - T(1);
  const T alpha = (c12 * w2.dot(u) - w1.dot(v)) / den;
  const T beta = (c12 * w1.dot(v) - w2.dot(u)) / den;
  const T g2 = (uu - alpha * alpha - beta * beta - T(2) * alpha * beta * c12) / s2;
  if (Value(g2) < -tol * scale) return out;
  const bool tangent = Value(g2) <= tol * tol * scale * scale;
  const T gamma = tangent ? T(0) : sqrt(g2);
  const int n = tangent ? 1 : 2;
  const Vec3<T> z0 = alpha * w1 + beta * w2;
  for (int k = 0; k < n; ++k) {
    // c - r: the intersection of the two circles.
    const Vec3<T> z = k == 0 ? Vec3<T>(z0 + gamma * w12) : Vec3<T>(z0 - gamma * w12);
    // exp(xi2 th2) p = c, then exp(xi1 th1) c = q.
    const bool free2 = !internal::RotationSinCos(w2, u, z, tol, &out.sin2[k], &out.cos2[k]);
    const bool free1 = !internal::RotationSinCos(w1, z, v, tol, &out.sin1[k], &out.cos1[k]);
    out.degenerate = out.degenerate || free1 || free2;
    if (angles) {
      out.theta1[k] = atan2(out.sin1[k], out.cos1[k]);
      out.theta2[k] = atan2(out.sin2[k], out.cos2[k]);
    }
  }
  out.count = n;
  return out;
}

// SP3: th with |exp(xi th) p - q| = delta, xi revolute about unit w through r.
// Angles are returned in (-pi, pi].
template <typename T>
SubproblemSolutions<T> Subproblem3(const Vec3<T>& w, const Vec3<T>& r,
                                   const Vec3<T>& p, const Vec3<T>& q,
                                   const T& delta,
                                   double tol = kSubproblemTolerance,
                                   bool angles = true) {
  using std::acos;
  using std::atan2;
  using std::sqrt;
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
  const T y0 = w.dot(up.cross(vp)), x0 = up.dot(vp);
  const T n0 = sqrt(x0 * x0 + y0 * y0);
  const T s0 = y0 / n0, c0 = x0 / n0;  // sine, cosine of th0
  const T c = (nu * nu + nv * nv - dp2) / (T(2) * nu * nv);  // cos(th0 - th)
  const double cv = Value(c);
  if (std::abs(cv) > 1.0 + tol) return out;
  if (std::abs(cv) >= 1.0 - tol * tol) {  // tangent: one (double) solution
    out.count = 1;
    const T sign(cv > 0 ? 1.0 : -1.0);
    out.sin1[0] = sign * s0;
    out.cos1[0] = sign * c0;
    if (angles) out.theta1[0] = WrapToPi(T(atan2(y0, x0) + T(cv > 0 ? 0.0 : kPi)));
    return out;
  }
  // th = th0 -+ a with cos(a) = c, sin(a) = sa.
  const T sa = sqrt(T(1) - c * c);
  out.count = 2;
  out.sin1[0] = s0 * c - c0 * sa;
  out.cos1[0] = c0 * c + s0 * sa;
  out.sin1[1] = s0 * c + c0 * sa;
  out.cos1[1] = c0 * c - s0 * sa;
  if (angles) {
    const T th0 = atan2(y0, x0);
    const T a = acos(c);
    out.theta1[0] = WrapToPi(T(th0 - a));
    out.theta1[1] = WrapToPi(T(th0 + a));
  }
  return out;
}

}  // namespace rtw

#endif  // RTW_SRC_SUBPROBLEMS_H_
