#include "rtwin/src/kinematics_batch.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "rtwin/src/kinematics_batch_kernel.h"
#include "rtwin/src/kinematics_impl.h"

namespace rtw {
namespace {

#if defined(RTW_IK_AVX2_KERNEL)
constexpr bool kHaveKernel = true;
#else
constexpr bool kHaveKernel = false;
#endif

internal::BatchGeometry KernelGeometry(const SlaveGeometry& g) {
  internal::BatchGeometry b;
  b.d1 = g.d1;
  b.d2 = g.d2;
  b.d3 = g.d3;
  b.d4 = g.d4;
  for (int e = 0; e < 9; ++e) b.R_BF[e] = g.X_BF.R.data()[e];
  for (int i = 0; i < 3; ++i) {
    b.p_BF[i] = g.X_BF.p[i];
    for (int k = 0; k < 3; ++k) {
      b.p_BoA_B[i][k] = g.p_BoA_B[i][k];
      b.p_BoU_B[i][k] = g.p_BoU_B[i][k];
    }
  }
  for (int k = 0; k < 11; ++k) b.atan_coefficients[k] = internal::kAtanCoefficients[k];
  b.tan_pi_8 = internal::kTanPi8;
  b.pi = kPi;
  b.min_insertion = internal::kMinInsertion;
  b.millirobot_tolerance = internal::kMillirobotTangentTolerance;
  b.yaw_singular_tolerance = internal::kYawSingularTolerance;
  b.subproblem_tolerance = kSubproblemTolerance;
  b.branch_slack = internal::kBranchSlack;
  b.quaternion_tolerance = kPoseQuaternionTolerance;
  b.min_quaternion_norm = kMinPoseQuaternionNorm;
  return b;
}

// The kernel reads a pose as 12 contiguous doubles (R column-major, p).
bool PosesArePacked(const Pose<double>* X, std::size_t n) {
  if (n == 0) return true;
  const auto* base = reinterpret_cast<const char*>(X);
  return reinterpret_cast<const char*>(X[0].R.data()) == base &&
         reinterpret_cast<const char*>(X[0].p.data()) == base + 9 * sizeof(double) &&
         sizeof(Pose<double>) % sizeof(double) == 0;
}

// The solution SolveIkBranch builds on its regular path, field by field
// (cheaper than assigning a default-constructed IkSolution first).
void FromLane(const SlaveGeometry& g, const internal::BatchLane& lane, bool check_limits,
              IkSolution<double>* s) {
  for (int i = 0; i < 3; ++i) {
    s->q.l[i] = lane.l[i];
    s->legs[i] = {lane.l[i], lane.l[i], 0.0, 0.0, 0.0, 0.0, true};
    s->q.m123[i] = 0.0;
  }
  for (int i = 0; i < 6; ++i) s->q.t[i] = lane.t[i];
  s->q.m4 = lane.m4;
  s->q.m5 = lane.m5;
  s->q.m6 = lane.m6;
  s->yaw_singular = false;
  s->branch = {-1, lane.k3, lane.k12, lane.k45};
  s->status = check_limits ? internal::CheckLimits(g, s->legs, s->q, /*principal_values=*/true)
                           : Status::kOk;
}

}  // namespace

const char* IkBatchPathWord(IkBatchPath path) {
  switch (path) {
    case IkBatchPath::kAuto: return "auto";
    case IkBatchPath::kScalar: return "scalar";
    case IkBatchPath::kAvx2: return "avx2";
  }
  return "unknown";
}

bool IkBatchAvx2Available() {
#if defined(RTW_IK_AVX2_KERNEL)
  static const bool available = __builtin_cpu_supports("avx2");
  return available;
#else
  return false;
#endif
}

IkBatchPath ResolveIkBatchPath(const SlaveGeometry& g, const IkOptions& options,
                               IkBatchPath requested) {
  if (requested == IkBatchPath::kAvx2 && !IkBatchAvx2Available()) {
    throw std::runtime_error(kHaveKernel
                                 ? "IK batch path avx2: this CPU has no AVX2"
                                 : "IK batch path avx2: this build has no AVX2 kernel");
  }
  if (requested == IkBatchPath::kScalar || !IkBatchAvx2Available()) return IkBatchPath::kScalar;
  const IkBranch& b = options.branch;
  const bool covered = options.legs == LegModel::kApproximate && !options.port_angles &&
                       b.millirobot < 0 && b.t3 < 0 && b.t12 < 0 && b.t45 < 0 &&
                       std::abs(g.d1) > kSubproblemTolerance &&
                       std::abs(g.d2) > kSubproblemTolerance;
  return covered ? IkBatchPath::kAvx2 : IkBatchPath::kScalar;
}

std::size_t SolveIkBatch(const SlaveGeometry& g, const Pose<double>* X_FE, std::size_t n,
                         const IkOptions& options, IkSolution<double>* out, IkBatchPath path) {
  const IkBatchPath resolved = ResolveIkBatchPath(g, options, path);
  if (resolved == IkBatchPath::kScalar || !PosesArePacked(X_FE, n)) {
    for (std::size_t k = 0; k < n; ++k) out[k] = SolveIk(g, X_FE[k], options);
    return 0;
  }
  std::size_t solved = 0;
#if defined(RTW_IK_AVX2_KERNEL)
  const internal::BatchGeometry bg = KernelGeometry(g);
  constexpr std::size_t kBlock = 64;
  internal::BatchLane lanes[kBlock];
  const std::size_t stride = sizeof(Pose<double>) / sizeof(double);
  for (std::size_t begin = 0; begin < n; begin += kBlock) {
    const std::size_t count = std::min(kBlock, n - begin);
    internal::SolveIkApproxAvx2(bg, X_FE[begin].R.data(), stride, count, lanes);
    for (std::size_t j = 0; j < count; ++j) {
      const std::size_t k = begin + j;
      if (lanes[j].ok) {
        FromLane(g, lanes[j], options.check_limits, &out[k]);
        ++solved;
      } else {
        out[k] = SolveIk(g, X_FE[k], options);
      }
    }
  }
#endif
  return solved;
}

bool ValidPoseRow(const double* v, bool normalize) {
  bool finite = true;
  for (int c = 0; c < 7; ++c) finite &= std::isfinite(v[c]);
  if (!finite) return false;
  const double norm = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
  return std::abs(norm - 1.0) <= kPoseQuaternionTolerance ||
         (normalize && norm >= kMinPoseQuaternionNorm);
}

Pose<double> PoseFromRow(const double* v) {
  Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
  q.normalize();
  return PoseFromQuaternion(Eigen::Vector3d(v[0], v[1], v[2]), q);
}

namespace {

void PutJoints(const SlaveJoints<double>& q, Status status, std::uint8_t* s, double* out) {
  *s = static_cast<std::uint8_t>(status);
  if (!JointsComputed(status)) {
    for (int c = 0; c < 12; ++c) out[c] = std::nan("");
    return;
  }
  for (int i = 0; i < 3; ++i) out[i] = q.l[i];
  for (int i = 0; i < 6; ++i) out[3 + i] = q.t[i];
  out[9] = q.m4;
  out[10] = q.m5;
  out[11] = q.m6;
}

}  // namespace

std::size_t SolveIkRows(const SlaveGeometry& g, const double* rows, std::size_t n,
                        const IkRowsOptions& options, std::uint8_t* status, double* joints) {
  IkSolution<double> s;
  const auto put = [&](std::size_t k, const IkSolution<double>& solution) {
    PutJoints(solution.q, solution.status, status + k, joints + 12 * k);
  };
#if defined(RTW_IK_AVX2_KERNEL)
  if (ResolveIkBatchPath(g, options.ik, options.path) == IkBatchPath::kAvx2) {
    // The kernel checks and converts the rows itself; a lane it leaves is
    // solved by SolveIk from the same pose.
    const internal::BatchGeometry bg = KernelGeometry(g);
    constexpr std::size_t kBlock = 64;
    internal::BatchLane lanes[kBlock];
    for (std::size_t begin = 0; begin < n; begin += kBlock) {
      const std::size_t size = std::min(kBlock, n - begin);
      const std::size_t count =
          internal::SolveIkRowsAvx2(bg, rows + 7 * begin, size, options.normalize, lanes);
      for (std::size_t j = 0; j < count; ++j) {
        if (lanes[j].ok) {
          FromLane(g, lanes[j], options.ik.check_limits, &s);
        } else {
          s = SolveIk(g, PoseFromRow(rows + 7 * (begin + j)), options.ik);
        }
        put(begin + j, s);
      }
      if (count < size) return begin + count;
    }
    return n;
  }
#endif
  for (std::size_t k = 0; k < n; ++k) {
    if (!ValidPoseRow(rows + 7 * k, options.normalize)) return k;
    put(k, SolveIk(g, PoseFromRow(rows + 7 * k), options.ik));
  }
  return n;
}

std::vector<IkSolution<double>> SolveIkBatch(const SlaveGeometry& g,
                                             const std::vector<Pose<double>>& X_FE,
                                             const IkOptions& options, IkBatchPath path) {
  std::vector<IkSolution<double>> out(X_FE.size());
  SolveIkBatch(g, X_FE.data(), X_FE.size(), options, out.data(), path);
  return out;
}

}  // namespace rtw
