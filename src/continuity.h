// Continuity of multi-turn joints along a trajectory.
//
// Gross rotation th_t6 and roll th_m6 turn more than once (720 and 270 deg as
// built), but the IK returns principal values in (-pi, pi]. Unwrapping adds
// the multiple of 2 pi that keeps each joint closest to the previous sample.
// At the yaw singularity th_m5 = 0 the two axes align and only
// th_t6 - th_m6 is defined; the continuous split changes both by equal and
// opposite amounts, the smallest motion that reaches the new difference.
#ifndef RTW_SRC_CONTINUITY_H_
#define RTW_SRC_CONTINUITY_H_

#include <cmath>
#include <cstdint>

#include "rtwin/src/kinematics.h"
#include "rtwin/src/se3.h"

namespace rtw {

// std::round(x), bit for bit (halves away from zero, the sign of zero kept,
// NaN and inf passed through), inline: without SSE4.1 the compiler calls libm
// for std::round, and replay unwraps two joints of every sample.
inline double RoundHalfAway(double x) {
  if (!(std::abs(x) < 4503599627370496.0)) return x;  // 2^52: already whole, inf or NaN
  double r = static_cast<double>(static_cast<std::int64_t>(x));  // toward zero
  const double rest = x - r;                                      // exact
  if (rest >= 0.5) {
    r += 1.0;
  } else if (rest <= -0.5) {
    r -= 1.0;
  }
  return std::copysign(r, x);
}

// angle + 2 pi k for the integer k that brings it closest to `reference`.
template <typename T>
T UnwrapNear(const T& angle, double reference) {
  const double k = RoundHalfAway((reference - Value(angle)) / (2.0 * kPi));
  return angle + T(2.0 * kPi * k);
}

// Unwraps q's th_t6 and th_m6 against the previous sample (other joints are
// single-turn and left alone).
inline void UnwrapMultiTurn(const SlaveJoints<double>& previous,
                            SlaveJoints<double>* q) {
  q->t[5] = UnwrapNear(q->t[5], previous.t[5]);
  q->m6 = UnwrapNear(q->m6, previous.m6);
}

// Continuous split at the yaw singularity: given the defined difference
// t6 - m6 (any turn) in *t6 and *m6, replace them by the pair closest to
// (t6_prev, m6_prev) with the same difference modulo 2 pi. The result is
// continuous with the previous sample (not wrapped).
template <typename T>
void ContinuousSplit(double t6_prev, double m6_prev, T* t6, T* m6) {
  const T phi = *t6 - *m6;
  const T delta = WrapToPi(T(phi - T(t6_prev - m6_prev)));
  *t6 = T(t6_prev) + delta / T(2);
  *m6 = T(m6_prev) - delta / T(2);
}

}  // namespace rtw

#endif  // RTW_SRC_CONTINUITY_H_
