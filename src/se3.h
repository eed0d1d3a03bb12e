// SE(3) and product-of-exponentials helpers on Eigen, templated on the scalar.
//
// Conventions (Murray, Li, Sastry; Drake monograms):
//   X_AB      pose of frame B in frame A: p_A = X_AB * p_B.
//   Twist     xi = (v, w). Revolute about unit w through q: (-w x q, w).
//             Prismatic along unit v: (v, 0). Screw of pitch h: (-w x q + h w, w).
//   exp(xi th) the rigid motion of the twist after angle (or length) th.
//
// Every function works for double and for ceres::Jet (autodiff); branches only
// compare values, so they are safe for jets.
#ifndef RTW_SRC_SE3_H_
#define RTW_SRC_SE3_H_

#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace rtw {

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Mat3 = Eigen::Matrix<T, 3, 3>;

inline constexpr double kPi = 3.14159265358979323846;
// One degree in radians (x * kDeg: degrees to radians).
inline constexpr double kDeg = kPi / 180.0;

// The value part of a scalar: the number itself for double, `a` for a jet.
inline double Value(double x) { return x; }
template <typename J>
inline auto Value(const J& x) -> decltype(Value(x.a)) {
  return Value(x.a);
}

// Converts between scalar types: double -> jet gives a constant jet, jet ->
// double drops the derivative part.
template <typename U, typename T>
inline U ScalarCast(const T& x) {
  if constexpr (std::is_same_v<U, T>) {
    return x;
  } else {
    return U(Value(x));
  }
}

// Rigid transform X_AB = [R_AB, p_AoBo_A].
template <typename T>
struct Pose {
  Mat3<T> R = Mat3<T>::Identity();
  Vec3<T> p = Vec3<T>::Zero();

  static Pose Identity() { return Pose(); }
  static Pose Translation(const Vec3<T>& p) {
    Pose X;
    X.p = p;
    return X;
  }
  static Pose Make(const Mat3<T>& R, const Vec3<T>& p) {
    Pose X;
    X.R = R;
    X.p = p;
    return X;
  }

  // X_AB * X_BC = X_AC.
  Pose operator*(const Pose& X_BC) const { return Make(R * X_BC.R, R * X_BC.p + p); }
  // X_AB * p_B = p_A.
  Vec3<T> operator*(const Vec3<T>& p_B) const { return R * p_B + p; }
  // X_AB -> X_BA.
  Pose inverse() const {
    const Mat3<T> Rt = R.transpose();
    return Make(Rt, -(Rt * p));
  }
  Eigen::Matrix<T, 4, 4> matrix() const {
    Eigen::Matrix<T, 4, 4> M = Eigen::Matrix<T, 4, 4>::Identity();
    M.template block<3, 3>(0, 0) = R;
    M.template block<3, 1>(0, 3) = p;
    return M;
  }
  template <typename U>
  Pose<U> cast() const {
    Pose<U> X;
    for (int i = 0; i < 3; ++i) {
      X.p[i] = ScalarCast<U>(p[i]);
      for (int j = 0; j < 3; ++j) X.R(i, j) = ScalarCast<U>(R(i, j));
    }
    return X;
  }
};

// Twist xi = (v, w).
template <typename T>
struct Twist {
  Vec3<T> v = Vec3<T>::Zero();
  Vec3<T> w = Vec3<T>::Zero();
};

template <typename T>
Twist<T> RevoluteTwist(const Vec3<T>& w, const Vec3<T>& q) {
  return {-w.cross(q), w};
}
template <typename T>
Twist<T> PrismaticTwist(const Vec3<T>& v) {
  return {v, Vec3<T>::Zero()};
}
template <typename T>
Twist<T> ScrewTwist(const Vec3<T>& w, const Vec3<T>& q, const T& h) {
  return {-w.cross(q) + h * w, w};
}

template <typename T>
Mat3<T> Skew(const Vec3<T>& w) {
  Mat3<T> S;
  S << T(0), -w.z(), w.y(), w.z(), T(0), -w.x(), -w.y(), w.x(), T(0);
  return S;
}

// Rotation by angle th about the unit axis w (Rodrigues).
template <typename T>
Mat3<T> RotationAboutAxis(const Vec3<T>& w, const T& th) {
  using std::cos;
  using std::sin;
  const Mat3<T> W = Skew(w);
  return Mat3<T>::Identity() + sin(th) * W + (T(1) - cos(th)) * (W * W);
}

// Elementary rotations about the coordinate axes.
template <typename T>
Mat3<T> RotX(const T& th) {
  using std::cos;
  using std::sin;
  Mat3<T> R;
  const T c = cos(th), s = sin(th);
  R << T(1), T(0), T(0), T(0), c, -s, T(0), s, c;
  return R;
}
template <typename T>
Mat3<T> RotY(const T& th) {
  using std::cos;
  using std::sin;
  Mat3<T> R;
  const T c = cos(th), s = sin(th);
  R << c, T(0), s, T(0), T(1), T(0), -s, T(0), c;
  return R;
}
template <typename T>
Mat3<T> RotZ(const T& th) {
  using std::cos;
  using std::sin;
  Mat3<T> R;
  const T c = cos(th), s = sin(th);
  R << c, -s, T(0), s, c, T(0), T(0), T(0), T(1);
  return R;
}

// The same rotations from a sine and cosine (no trigonometric calls).
template <typename T>
Mat3<T> RotX(const T& s, const T& c) {
  Mat3<T> R;
  R << T(1), T(0), T(0), T(0), c, -s, T(0), s, c;
  return R;
}
template <typename T>
Mat3<T> RotY(const T& s, const T& c) {
  Mat3<T> R;
  R << c, T(0), s, T(0), T(1), T(0), -s, T(0), c;
  return R;
}
template <typename T>
Mat3<T> RotZ(const T& s, const T& c) {
  Mat3<T> R;
  R << c, -s, T(0), s, c, T(0), T(0), T(0), T(1);
  return R;
}

// exp(xi th) for a revolute joint about unit w through q: [R, q - R q].
template <typename T>
Pose<T> RotationAboutLine(const Vec3<T>& w, const Vec3<T>& q, const T& th) {
  const Mat3<T> R = RotationAboutAxis(w, th);
  return Pose<T>::Make(R, q - R * q);
}

// exp(xi th) for a general twist (MLS eq. 2.36). A zero w is a translation.
template <typename T>
Pose<T> ExpTwist(const Twist<T>& xi, const T& th) {
  if (Value(xi.w.squaredNorm()) == 0.0) return Pose<T>::Translation(xi.v * th);
  const Mat3<T> R = RotationAboutAxis(xi.w, th);
  const Vec3<T> wxv = xi.w.cross(xi.v);
  return Pose<T>::Make(
      R, (Mat3<T>::Identity() - R) * wxv + xi.w * (xi.w.dot(xi.v) * th));
}

// Adjoint Ad(X) xi: the twist xi expressed in the frame X maps it to.
template <typename T>
Twist<T> Adjoint(const Pose<T>& X, const Twist<T>& xi) {
  Twist<T> out;
  out.w = X.R * xi.w;
  out.v = X.R * xi.v + X.p.cross(out.w);
  return out;
}

namespace internal {

// Coefficients c_k of atan(t) = t + t x sum_k c_k x^k, x = t^2, for
// |t| <= tan(pi/8): the degree-10 Chebyshev interpolant of
// (atan(sqrt x) / sqrt x - 1) / x on [0, tan(pi/8)^2], relative error below
// 1e-17 before rounding (scripts/fit_atan.py computes them).
inline constexpr double kAtanCoefficients[11] = {
    -0.3333333333333333,   0.1999999999999552,   -0.14285714284666542,
    0.11111111015256361,   -0.09090904578123903, 0.07692183190826087,
    -0.06664511447381948,  0.0585814891280221,   -0.0508544973794026,
    0.03923165829558719,   -0.019176887119062257};
// tan(pi/8): above it Atan2 reduces by pi/4.
inline constexpr double kTanPi8 = 0.41421356237309504880;

}  // namespace internal

// atan2 of doubles without a library call: octant reduction, one division
// and a polynomial (within 2 ulp of std::atan2 for finite inputs, tested in
// se3_test). The inverse kinematics returns eight angles; libm's atan2 was a
// fifth of its cost. Zeros, infinities and NaN go to std::atan2.
inline double Atan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double hi = ay > ax ? ay : ax, lo = ay > ax ? ax : ay;
  if (!(hi > 0.0 && hi < std::numeric_limits<double>::infinity())) return std::atan2(y, x);
  // atan(lo / hi) in [0, pi/4]; above tan(pi/8) as pi/4 + atan of
  // (lo - hi) / (lo + hi), so the polynomial only sees |t| <= tan(pi/8).
  const bool upper = lo > internal::kTanPi8 * hi;
  const double t = upper ? (lo - hi) / (lo + hi) : lo / hi;
  const double x2 = t * t, x4 = x2 * x2, x8 = x4 * x4;
  const double* c = internal::kAtanCoefficients;
  // Estrin's scheme: independent products instead of one long chain.
  const double p01 = c[0] + c[1] * x2, p23 = c[2] + c[3] * x2, p45 = c[4] + c[5] * x2,
               p67 = c[6] + c[7] * x2, p89 = c[8] + c[9] * x2;
  const double p03 = p01 + p23 * x4, p47 = p45 + p67 * x4, p8a = p89 + c[10] * x4;
  const double p = p03 + (p47 + p8a * x8) * x8;
  double a = t + t * x2 * p;
  if (upper) a += 0.25 * kPi;
  if (ay > ax) a = 0.5 * kPi - a;
  if (x < 0) a = kPi - a;
  return std::copysign(a, y);
}

// The same for a ceres::Jet (or any scalar with a value member `a`): the
// derivative from the scalar's own atan2, the value from Atan2 above, so
// double and jet evaluations of the kinematics agree bit for bit.
template <typename J>
J Atan2(const J& y, const J& x) {
  using std::atan2;
  J out = atan2(y, x);
  out.a = Atan2(y.a, x.a);
  return out;
}

// Angle wrapped into (-pi, pi]. Only the value decides the shift.
template <typename T>
T WrapToPi(const T& angle) {
  const double k = std::ceil((Value(angle) - kPi) / (2.0 * kPi));
  return angle - T(2.0 * kPi * k);
}

// Pose from a unit quaternion (w, x, y, z) and a position (double only).
inline Pose<double> PoseFromQuaternion(const Eigen::Vector3d& p,
                                       const Eigen::Quaterniond& q) {
  return Pose<double>::Make(q.toRotationMatrix(), p);
}

// Unit quaternion of a rotation matrix with w >= 0 (a unique representative).
inline Eigen::Quaterniond QuaternionFromRotation(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

// Angle of the rotation R_a^T R_b (0..pi), for comparing orientations.
inline double RotationDistance(const Eigen::Matrix3d& R_a,
                               const Eigen::Matrix3d& R_b) {
  const Eigen::AngleAxisd aa(R_a.transpose() * R_b);
  return std::abs(aa.angle());
}

}  // namespace rtw

#endif  // RTW_SRC_SE3_H_
