// The approximate-leg IK of kinematics_impl.h (SolveMillirobotIk, then
// SolveIkBranch with the default branch), eight poses in two AVX2 registers.
//
// Built with -mavx2 and nothing else: no FMA, so every operation here is the
// IEEE operation the scalar code performs, in the same order (Eigen's order
// for its 3-vector products included, noted where it matters), and the
// results are bit for bit those of SolveIk; kinematics_batch_test checks
// that. A lane that leaves the regular path (a tangent or degenerate
// subproblem, the yaw singularity, no solution, a branch outside its
// half-plane, atan2 of zeros or non-finite values) is flagged, not solved:
// the caller hands it to SolveIk.
//
// Everything is in an anonymous namespace and uses only intrinsics (see
// kinematics_batch_kernel.h for why).
#include <immintrin.h>

#include <cmath>

#include "rtwin/src/kinematics_batch_kernel.h"

namespace rtw::internal {
namespace {

// kLanes poses in two registers: two independent dependency chains keep the
// divider and the square-root unit busy.
constexpr int kLanes = 8;
struct V {
  __m256d a, b;
};
struct M {  // lane mask (all ones / all zeros)
  __m256d a, b;
};

inline V Set(double x) { return {_mm256_set1_pd(x), _mm256_set1_pd(x)}; }
inline V operator+(V x, V y) { return {_mm256_add_pd(x.a, y.a), _mm256_add_pd(x.b, y.b)}; }
inline V operator-(V x, V y) { return {_mm256_sub_pd(x.a, y.a), _mm256_sub_pd(x.b, y.b)}; }
inline V operator*(V x, V y) { return {_mm256_mul_pd(x.a, y.a), _mm256_mul_pd(x.b, y.b)}; }
inline V operator/(V x, V y) { return {_mm256_div_pd(x.a, y.a), _mm256_div_pd(x.b, y.b)}; }
inline V operator-(V x) {
  const __m256d s = _mm256_set1_pd(-0.0);
  return {_mm256_xor_pd(x.a, s), _mm256_xor_pd(x.b, s)};
}
inline V Sqrt(V x) { return {_mm256_sqrt_pd(x.a), _mm256_sqrt_pd(x.b)}; }
inline V Abs(V x) {
  const __m256d s = _mm256_set1_pd(-0.0);
  return {_mm256_andnot_pd(s, x.a), _mm256_andnot_pd(s, x.b)};
}
template <int kOp>
inline M Cmp(V x, V y) {
  return {_mm256_cmp_pd(x.a, y.a, kOp), _mm256_cmp_pd(x.b, y.b, kOp)};
}
inline M Lt(V x, V y) { return Cmp<_CMP_LT_OQ>(x, y); }
inline M Le(V x, V y) { return Cmp<_CMP_LE_OQ>(x, y); }
inline M Gt(V x, V y) { return Cmp<_CMP_GT_OQ>(x, y); }
inline M Ge(V x, V y) { return Cmp<_CMP_GE_OQ>(x, y); }
inline M And(M x, M y) { return {_mm256_and_pd(x.a, y.a), _mm256_and_pd(x.b, y.b)}; }
inline M Or(M x, M y) { return {_mm256_or_pd(x.a, y.a), _mm256_or_pd(x.b, y.b)}; }
inline M Not(M x) {
  const __m256d ones = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
  return {_mm256_xor_pd(x.a, ones), _mm256_xor_pd(x.b, ones)};
}
inline M NoLanes() { return {_mm256_setzero_pd(), _mm256_setzero_pd()}; }
// mask ? x : y, lane by lane.
inline V Select(M m, V x, V y) {
  return {_mm256_blendv_pd(y.a, x.a, m.a), _mm256_blendv_pd(y.b, x.b, m.b)};
}
// Bit k set when lane k is.
inline int Bits(M m) { return _mm256_movemask_pd(m.a) | (_mm256_movemask_pd(m.b) << 4); }
// copysign(x, y)
inline V CopySign(V x, V y) {
  const __m256d s = _mm256_set1_pd(-0.0);
  return {_mm256_or_pd(_mm256_andnot_pd(s, x.a), _mm256_and_pd(s, y.a)),
          _mm256_or_pd(_mm256_andnot_pd(s, x.b), _mm256_and_pd(s, y.b))};
}
inline V Ceil(V x) {
  constexpr int kMode = _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC;
  return {_mm256_round_pd(x.a, kMode), _mm256_round_pd(x.b, kMode)};
}
inline void Store(V x, double* out) {
  _mm256_store_pd(out, x.a);
  _mm256_store_pd(out + 4, x.b);
}
// Finite: |x| < inf (false for NaN).
inline M Finite(V x) { return Lt(Abs(x), Set(INFINITY)); }

// Atan2 of se3.h, lane by lane. Lanes whose larger magnitude is zero or not
// finite, where that calls std::atan2, are added to *bad (a library call
// here would make the compiler keep every live register on the stack).
[[gnu::always_inline]] inline V Atan2(V y, V x, const BatchGeometry& g, M* bad) {
  const V ax = Abs(x), ay = Abs(y);
  const M swap = Gt(ay, ax);
  const V hi = Select(swap, ay, ax), lo = Select(swap, ax, ay);
  const M regular = And(Gt(hi, Set(0.0)), Lt(hi, Set(INFINITY)));
  const M upper = Gt(lo, Set(g.tan_pi_8) * hi);
  const V t = Select(upper, (lo - hi) / (lo + hi), lo / hi);
  const V x2 = t * t, x4 = x2 * x2, x8 = x4 * x4;
  const double* c = g.atan_coefficients;
  const V p01 = Set(c[0]) + Set(c[1]) * x2, p23 = Set(c[2]) + Set(c[3]) * x2,
          p45 = Set(c[4]) + Set(c[5]) * x2, p67 = Set(c[6]) + Set(c[7]) * x2,
          p89 = Set(c[8]) + Set(c[9]) * x2;
  const V p03 = p01 + p23 * x4, p47 = p45 + p67 * x4, p8a = p89 + Set(c[10]) * x4;
  const V p = p03 + (p47 + p8a * x8) * x8;
  V a = t + t * x2 * p;
  a = Select(upper, a + Set(0.25 * g.pi), a);
  a = Select(swap, Set(0.5 * g.pi) - a, a);
  a = Select(Lt(x, Set(0.0)), Set(g.pi) - a, a);
  *bad = Or(*bad, Not(regular));
  return CopySign(a, y);
}

// WrapToPi of se3.h.
V WrapToPi(V angle, const BatchGeometry& g) {
  const V k = Ceil((angle - Set(g.pi)) / Set(2.0 * g.pi));
  return angle - Set(2.0 * g.pi) * k;
}

// Solutions k = 0, 1 of a subproblem, the one PickHalfPlane picks: k valid
// when its cosines are >= -slack, k = 1 over k = 0 when its smaller cosine
// is larger. Returns the mask "k = 1 taken"; *none: no valid solution.
M PickHalfPlane(V a0, V b0, V a1, V b1, const BatchGeometry& g, M* none) {
  const V slack = Set(-g.branch_slack);
  const M valid0 = And(Ge(a0, slack), Ge(b0, slack));
  const M valid1 = And(Ge(a1, slack), Ge(b1, slack));
  // std::min(a, b) = b < a ? b : a
  const V s0 = Select(Lt(b0, a0), b0, a0), s1 = Select(Lt(b1, a1), b1, a1);
  const M take1 = And(valid1, Or(Not(valid0), Gt(s1, s0)));
  *none = Not(Or(valid0, valid1));
  return take1;
}

// Eigen's Matrix3d * Vector3d: rows 0 and 1 sum left to right, row 2 as
// x0 + (x1 + x2) (its packet and its scalar tail).
inline void MatVec(const V R[9], const V a[3], V out[3]) {
  out[0] = R[0] * a[0] + R[3] * a[1] + R[6] * a[2];
  out[1] = R[1] * a[0] + R[4] * a[1] + R[7] * a[2];
  out[2] = R[2] * a[0] + (R[5] * a[1] + R[8] * a[2]);
}

// Element e of eight rows of doubles.
inline V Gather(const double* const row[kLanes], int e) {
  return {_mm256_set_pd(row[3][e], row[2][e], row[1][e], row[0][e]),
          _mm256_set_pd(row[7][e], row[6][e], row[5][e], row[4][e])};
}

void SolveLoaded(const BatchGeometry& g, const V X[12], BatchLane* const lane[kLanes]);

void Solve(const BatchGeometry& g, const double* const pose[kLanes], BatchLane* const lane[kLanes]) {
  V X[12];
  for (int e = 0; e < 12; ++e) X[e] = Gather(pose, e);
  SolveLoaded(g, X, lane);
}

// Eight pose rows x, y, z, qw, qx, qy, qz: each checked as ValidPoseRow
// (bit k of the result set when row k is not valid) and turned into R_FE as
// PoseFromRow does, with Eigen's operations in Eigen's order (the norm of
// the check summed left to right; Quaternion::normalize's squared norm as
// its packets sum it, (x^2 + z^2) + (y^2 + w^2), and a division of each
// coefficient by its square root; toRotationMatrix's products and sums).
int SolveRows(const BatchGeometry& g, const double* const row[kLanes], bool normalize,
              BatchLane* const lane[kLanes]) {
  V v[7];
  M finite = Not(NoLanes());
  for (int c = 0; c < 7; ++c) {
    v[c] = Gather(row, c);
    finite = And(finite, Finite(v[c]));
  }
  const V norm = Sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
  M valid = Le(Abs(norm - Set(1.0)), Set(g.quaternion_tolerance));
  if (normalize) valid = Or(valid, Ge(norm, Set(g.min_quaternion_norm)));
  valid = And(valid, finite);
  const V w = v[3], x = v[4], y = v[5], z = v[6];
  const V n = Sqrt((x * x + z * z) + (y * y + w * w));
  const V qw = w / n, qx = x / n, qy = y / n, qz = z / n;
  const V tx = Set(2.0) * qx, ty = Set(2.0) * qy, tz = Set(2.0) * qz;
  const V twx = tx * qw, twy = ty * qw, twz = tz * qw;
  const V txx = tx * qx, txy = ty * qx, txz = tz * qx;
  const V tyy = ty * qy, tyz = tz * qy, tzz = tz * qz;
  const V one = Set(1.0);
  const V X[12] = {one - (tyy + tzz), txy + twz, txz - twy,          // column 0
                   txy - twz,         one - (txx + tzz), tyz + twx,  // column 1
                   txz + twy,         tyz - twx, one - (txx + tyy),  // column 2
                   v[0],              v[1],      v[2]};
  SolveLoaded(g, X, lane);
  return Bits(Not(valid));
}

void SolveLoaded(const BatchGeometry& g, const V X[12], BatchLane* const lane[kLanes]) {
  const V* R = X;      // R_FE, column-major: R(i, j) = R[i + 3 j]
  const V* pe = X + 9;  // p_FoEo_F
  M bad = NoLanes();  // lanes that leave the regular path
  for (int e = 0; e < 12; ++e) bad = Or(bad, Not(Finite(X[e])));

  // 1. Millirobot (SolveMillirobotIk, branch 1: yaw in [0, pi]).
  //    p = -(R^T p_FE): Eigen sums these left to right.
  V p[3];
  for (int i = 0; i < 3; ++i) {
    p[i] = -(R[3 * i] * pe[0] + R[3 * i + 1] * pe[1] + R[3 * i + 2] * pe[2]);
  }
  const V L2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
  const V m4 = Sqrt(L2);
  bad = Or(bad, Lt(m4, Set(g.min_insertion)));
  const V r2 = p[0] * p[0] + p[1] * p[1];
  const double tol = g.millirobot_tolerance;
  const V scale = Set(1.0) + m4;
  bad = Or(bad, Le(r2, Set(tol * tol) * scale * scale));  // tangent
  const V inv_m4 = Set(1.0) / m4;
  const V c5 = p[2] * inv_m4;
  const V r = Sqrt(r2);
  const V inv_r = Set(1.0) / r;
  const V s5 = r * inv_m4;
  const V s6 = -p[0] * inv_r;
  const V c6 = p[1] * inv_r;
  const V m6 = Atan2(s6, c6, g, &bad);
  const V m5 = Atan2(s5, c5, g, &bad);
  {
    const V yaw = Abs(m5);
    const V ytol = Set(g.yaw_singular_tolerance);
    bad = Or(bad, Or(Lt(yaw, ytol), Lt(Abs(Set(g.pi) - yaw), ytol)));
    // InRange(m5, 0, pi), else the branch is out of range.
    bad = Or(bad, Not(And(Ge(m5, Set(0.0 - g.branch_slack)),
                          Le(m5, Set(g.pi + g.branch_slack)))));
  }
  // Shaft frame columns x and z: R.col(0) c6 + R.col(1) s6 and
  // R.col(0) (-(s6 s5)) + R.col(1) (c6 s5) + R.col(2) c5.
  V sx[3], sz[3];
  {
    const V a = -(s6 * s5), b = c6 * s5;
    for (int i = 0; i < 3; ++i) {
      sx[i] = R[i] * c6 + R[i + 3] * s6;
      sz[i] = R[i] * a + R[i + 3] * b + R[i + 6] * c5;
    }
  }

  // 2. The tool holder.
  V R_BF[9];
  for (int e = 0; e < 9; ++e) R_BF[e] = Set(g.R_BF[e]);
  V x_t[3], z_t[3], Rp[3], p_h[3];
  MatVec(R_BF, sx, x_t);
  MatVec(R_BF, sz, z_t);
  MatVec(R_BF, pe, Rp);
  for (int i = 0; i < 3; ++i) p_h[i] = Set(g.p_BF[i]) + Rp[i] + z_t[i] * Set(g.d4);

  // 3. th_t3 (HolderDistanceSp3; the caller checked |d1|, |d2| > tol).
  const double stol = g.subproblem_tolerance;
  const V dist2 = p_h[0] * p_h[0] + p_h[1] * p_h[1] + p_h[2] * p_h[2];
  const double nu = std::fabs(g.d2), nv = std::fabs(g.d1);
  const V s0 = Set(g.d1 * g.d2 / (nu * nv));
  const V c = (Set(nu * nu + nv * nv) - dist2) / Set(2.0 * nu * nv);
  bad = Or(bad, Ge(Abs(c), Set(1.0 - stol * stol)));  // none or tangent
  const V sa = Sqrt(Set(1.0) - c * c);
  const V s3v = s0 * c;
  const V c3a = s0 * sa, c3b = -(s0 * sa);
  M none;
  const M take3 = PickHalfPlane(c3a, Set(1.0), c3b, Set(1.0), g, &none);
  bad = Or(bad, none);
  const V c3v = Select(take3, c3b, c3a);

  // 4. (th_t1, th_t2) (StageSp2 on p_h).
  V s1v, c1v, s2v, c2v;
  M take12;
  {
    const V px = Set(g.d2) * c3v, pz = Set(g.d1) - Set(g.d2) * s3v;
    const V uu = px * px + pz * pz;
    const V rho2 = p_h[0] * p_h[0] + p_h[1] * p_h[1];
    const V vv = rho2 + p_h[2] * p_h[2];
    const V sc = Set(1.0) + Sqrt(uu);
    bad = Or(bad, Gt(Abs(uu - vv), Set(2.0 * stol) * sc));
    bad = Or(bad, Le(rho2, Set(stol * stol) * sc * sc));
    const V rho = Sqrt(rho2);
    const V inv_rho = Set(1.0) / rho;
    V sin1[2], cos1[2], sin2[2], cos2[2];
    for (int k = 0; k < 2; ++k) {
      const V b = k == 0 ? -rho : rho;
      sin1[k] = (k == 0 ? -p_h[1] : p_h[1]) * inv_rho;
      cos1[k] = (k == 0 ? -p_h[0] : p_h[0]) * inv_rho;
      const V y = pz * b - px * p_h[2], x = px * b + pz * p_h[2];
      const V inv = Set(1.0) / Sqrt(x * x + y * y);
      sin2[k] = y * inv;
      cos2[k] = x * inv;
    }
    take12 = PickHalfPlane(cos1[0], cos2[0], cos1[1], cos2[1], g, &none);
    bad = Or(bad, none);
    s1v = Select(take12, sin1[1], sin1[0]);
    c1v = Select(take12, cos1[1], cos1[0]);
    s2v = Select(take12, sin2[1], sin2[0]);
    c2v = Select(take12, cos2[1], cos2[0]);
  }
  const V t1 = Atan2(s1v, c1v, g, &bad), t2 = Atan2(s2v, c2v, g, &bad),
          t3 = Atan2(s3v, c3v, g, &bad);

  const V s23 = s2v * c3v + c2v * s3v, c23 = c2v * c3v - s2v * s3v;
  const auto rotate_back = [&](const V a[3], V out[3]) {  // R^T a
    const V x = c1v * a[0] + s1v * a[1], y = c1v * a[1] - s1v * a[0];
    out[0] = c23 * x - s23 * a[2];
    out[1] = y;
    out[2] = s23 * x + c23 * a[2];
  };

  // 5. (th_t4, th_t5) (HolderSp2).
  V s4v, c4v, s5v, c5v;
  M take45;
  {
    V w[3], v[3];
    for (int i = 0; i < 3; ++i) w[i] = p_h[i] - z_t[i] * Set(g.d1);
    rotate_back(w, v);
    v[0] = v[0] + (Set(g.d1) * s3v - Set(g.d2));
    v[1] = v[1] + Set(0.0);
    v[2] = v[2] + -(Set(g.d1) * c3v);
    const double d1 = g.d1;
    const double uu = d1 * d1;
    const V n2 = v[1] * v[1] + v[2] * v[2];
    const V vv = v[0] * v[0] + n2;
    const double sc = 1.0 + std::fabs(d1);
    bad = Or(bad, Gt(Abs(Set(uu) - vv), Set(2.0 * stol * sc)));
    if (uu <= stol * stol) bad = Not(NoLanes());  // degenerate d1
    bad = Or(bad, Le(n2, Set(stol * stol * sc * sc)));             // tangent
    const V gamma = Sqrt(n2);
    const V inv_gamma = Set(1.0) / gamma;
    V sin1[2], cos1[2], sin2[2], cos2[2];
    for (int k = 0; k < 2; ++k) {
      const V cz = k == 0 ? gamma : -gamma;
      const V y5 = -(Set(d1) * v[0]), x5 = -(Set(d1) * cz);
      const V inv5 = Set(1.0) / Sqrt(x5 * x5 + y5 * y5);
      sin2[k] = y5 * inv5;
      cos2[k] = x5 * inv5;
      sin1[k] = (k == 0 ? -v[1] : v[1]) * inv_gamma;
      cos1[k] = (k == 0 ? v[2] : -v[2]) * inv_gamma;
    }
    take45 = PickHalfPlane(cos1[0], cos2[0], cos1[1], cos2[1], g, &none);
    bad = Or(bad, none);
    s4v = Select(take45, sin1[1], sin1[0]);
    c4v = Select(take45, cos1[1], cos1[0]);
    s5v = Select(take45, sin2[1], sin2[0]);
    c5v = Select(take45, cos2[1], cos2[0]);
  }
  const V t4 = Atan2(s4v, c4v, g, &bad), t5 = Atan2(s5v, c5v, g, &bad);

  // 6. th_t6.
  V mm[3];
  rotate_back(x_t, mm);
  const V c6t = c5v * mm[0] + s4v * s5v * mm[1] - c4v * s5v * mm[2];
  const V s6t = c4v * mm[1] + s4v * mm[2];
  const V t6 = WrapToPi(Atan2(s6t, c6t, g, &bad), g);

  // 7. Legs: U-joint distances |E_b p_BoA_B - p_BoU_B|.
  const V zero = Set(0.0);
  const V Rb[9] = {c1v * c23, s1v * c23, -s23, -s1v, c1v, zero, c1v * s23, s1v * s23, c23};
  const V bx = -(Set(g.d3) * s3v), bz = Set(g.d3) * (Set(1.0) - c3v);
  const V rx = c2v * bx + s2v * bz, rz = c2v * bz - s2v * bx;
  const V pb[3] = {c1v * rx, s1v * rx, rz};
  V dist[3];
  for (int i = 0; i < 3; ++i) {
    const V a[3] = {Set(g.p_BoA_B[i][0]), Set(g.p_BoA_B[i][1]), Set(g.p_BoA_B[i][2])};
    V ra[3];
    MatVec(Rb, a, ra);
    V d[3];
    for (int k = 0; k < 3; ++k) d[k] = ra[k] + pb[k] - Set(g.p_BoU_B[i][k]);
    dist[i] = Sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  }

  // Store, lane by lane.
  alignas(32) double buf[12][kLanes];
  const V* outs[12] = {&dist[0], &dist[1], &dist[2], &t1, &t2, &t3,
                       &t4,      &t5,      &t6,      &m4, &m5, &m6};
  for (int e = 0; e < 12; ++e) Store(*outs[e], buf[e]);
  const int bad_bits = Bits(bad), b3 = Bits(take3), b12 = Bits(take12), b45 = Bits(take45);
  for (int k = 0; k < kLanes; ++k) {
    BatchLane& o = *lane[k];
    for (int i = 0; i < 3; ++i) o.l[i] = buf[i][k];
    for (int i = 0; i < 6; ++i) o.t[i] = buf[3 + i][k];
    o.m4 = buf[9][k];
    o.m5 = buf[10][k];
    o.m6 = buf[11][k];
    o.k3 = static_cast<std::int8_t>((b3 >> k) & 1);
    o.k12 = static_cast<std::int8_t>((b12 >> k) & 1);
    o.k45 = static_cast<std::int8_t>((b45 >> k) & 1);
    o.ok = !((bad_bits >> k) & 1);
  }
}

// Calls solve(item, lane) on groups of kLanes items of `stride` doubles from
// `base`, their results in out (the tail repeats the last item in spare
// lanes); solve returns the bits of the lanes whose input is invalid. Returns
// the index of the first invalid item, n when none.
template <typename Solver>
std::size_t InGroups(const double* base, std::size_t stride, std::size_t n, BatchLane* out,
                     const Solver& solve) {
  for (std::size_t k = 0; k < n; k += kLanes) {
    BatchLane spare[kLanes];
    const double* item[kLanes];
    BatchLane* lane[kLanes];
    for (int j = 0; j < kLanes; ++j) {
      const bool inside = k + j < n;
      item[j] = base + (inside ? k + j : n - 1) * stride;
      lane[j] = inside ? out + k + j : &spare[j];
    }
    const int invalid = solve(item, lane);
    if (invalid != 0) {
      const auto lane_index = __builtin_ctz(static_cast<unsigned>(invalid));
      const std::size_t first = k + static_cast<std::size_t>(lane_index);
      if (first < n) return first;
    }
  }
  return n;
}

}  // namespace

std::size_t SolveIkRowsAvx2(const BatchGeometry& g, const double* rows, std::size_t n,
                            bool normalize, BatchLane* out) {
  return InGroups(rows, 7, n, out, [&](const double* const* row, BatchLane* const* lane) {
    return SolveRows(g, row, normalize, lane);
  });
}

void SolveIkApproxAvx2(const BatchGeometry& g, const double* poses, std::size_t stride,
                       std::size_t n, BatchLane* out) {
  InGroups(poses, stride, n, out, [&](const double* const* pose, BatchLane* const* lane) {
    Solve(g, pose, lane);
    return 0;
  });
}

}  // namespace rtw::internal
