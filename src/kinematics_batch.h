// The inverse kinematics over arrays of poses: SolveIk for each pose, with
// the approximate-leg model vectorised across poses (AVX2, eight poses in
// two registers) where the CPU has it, chosen at run time; the build itself
// targets the baseline x86-64 (only kinematics_batch_avx2.cc gets -mavx2).
//
// Results are bit for bit those of SolveIk (status, joints, legs, branch
// indices): the AVX2 kernel performs the same IEEE operations in the same
// order as the templated scalar code, and any pose that leaves its regular
// path (yaw singularity, tangent or degenerate subproblems, no solution,
// non-finite input) is solved by SolveIk itself.
#ifndef RTW_SRC_KINEMATICS_BATCH_H_
#define RTW_SRC_KINEMATICS_BATCH_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "rtwin/src/kinematics.h"

namespace rtw {

enum class IkBatchPath {
  kAuto,    // AVX2 when the CPU has it and the options allow it, else scalar
  kScalar,  // SolveIk pose by pose
  kAvx2,    // the AVX2 kernel (throws std::runtime_error without AVX2)
};

// "auto", "scalar", "avx2".
const char* IkBatchPathWord(IkBatchPath path);

// Whether this build has the AVX2 kernel and this CPU can run it.
bool IkBatchAvx2Available();

// The path SolveIkBatch takes for `requested`. The kernel covers
// LegModel::kApproximate with the default branch and without port angles
// (IkOptions::previous is honoured: singular poses go to SolveIk); other
// options run scalar whatever was requested, except that kAvx2 on a CPU
// without AVX2 throws std::runtime_error.
IkBatchPath ResolveIkBatchPath(const SlaveGeometry& geometry, const IkOptions& options,
                               IkBatchPath requested = IkBatchPath::kAuto);

// out[k] = SolveIk(geometry, X_FE[k], options) for k < n, one thread.
// Returns how many poses the AVX2 kernel solved (the rest went to SolveIk).
std::size_t SolveIkBatch(const SlaveGeometry& geometry, const Pose<double>* X_FE, std::size_t n,
                  const IkOptions& options, IkSolution<double>* out,
                  IkBatchPath path = IkBatchPath::kAuto);

std::vector<IkSolution<double>> SolveIkBatch(const SlaveGeometry& geometry,
                                             const std::vector<Pose<double>>& X_FE,
                                             const IkOptions& options = {},
                                             IkBatchPath path = IkBatchPath::kAuto);

// Pose rows as `rtwin ik` and Python's rtwin.ik read them: row k of the
// row-major n x 7 array `rows` is X_FE as x, y, z (m) and a quaternion qw,
// qx, qy, qz.
struct IkRowsOptions {
  IkOptions ik;            // the options of SolveIk
  bool normalize = false;  // accept any quaternion norm >= 1e-9 (normalised)
  IkBatchPath path = IkBatchPath::kAuto;
};

// A row is valid when its 7 numbers are finite and its quaternion is unit
// to kPoseQuaternionTolerance (with normalize: of norm at least
// kMinPoseQuaternionNorm).
inline constexpr double kPoseQuaternionTolerance = 1e-6;
inline constexpr double kMinPoseQuaternionNorm = 1e-9;
bool ValidPoseRow(const double* row, bool normalize);

// The pose of a valid row, the quaternion normalised.
Pose<double> PoseFromRow(const double* row);

// For each valid row k < n: status[k] = SolveIk(geometry, PoseFromRow(row k),
// options.ik).status and joints[12 k ...] its joints l1, l2, l3 (m), t1..t6
// (rad), m4 (m), m5, m6 (rad), NaN where JointsComputed is false. On the
// AVX2 path the kernel checks and converts the rows too, results bit for bit
// equal. Stops at the first invalid row and returns its index (the output
// from there on is not written); returns n when all are valid. One thread.
std::size_t SolveIkRows(const SlaveGeometry& geometry, const double* rows, std::size_t n,
                        const IkRowsOptions& options, std::uint8_t* status, double* joints);

}  // namespace rtw

#endif  // RTW_SRC_KINEMATICS_BATCH_H_
