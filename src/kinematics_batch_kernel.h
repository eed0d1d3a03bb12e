// The AVX2 kernel behind SolveIkBatch (kinematics_batch.h), on plain arrays:
// kinematics_batch_avx2.cc is the only file built with -mavx2, so nothing
// there may use an inline function shared with other translation units
// (Eigen, the kinematics templates): the linker could keep its AVX2 copy for
// a machine without AVX2. Not a public header.
#ifndef RTW_SRC_KINEMATICS_BATCH_KERNEL_H_
#define RTW_SRC_KINEMATICS_BATCH_KERNEL_H_

#include <cstddef>
#include <cstdint>

namespace rtw::internal {

// The slave geometry the approximate-leg IK reads (m), matrices column-major,
// and the constants of the scalar code (filled from their definitions in
// se3.h and kinematics_impl.h, so that they live in one place).
struct BatchGeometry {
  double d1, d2, d3, d4;
  double R_BF[9];
  double p_BF[3];
  double p_BoA_B[3][3];
  double p_BoU_B[3][3];
  double atan_coefficients[11];  // internal::kAtanCoefficients
  double tan_pi_8;               // internal::kTanPi8
  double pi;
  double min_insertion;          // internal::kMinInsertion
  double millirobot_tolerance;   // internal::kMillirobotTangentTolerance
  double yaw_singular_tolerance; // internal::kYawSingularTolerance
  double subproblem_tolerance;   // kSubproblemTolerance
  double branch_slack;           // internal::kBranchSlack
  double quaternion_tolerance;   // kPoseQuaternionTolerance
  double min_quaternion_norm;    // the smallest norm normalize accepts
};

// One pose's solution on the regular path of SolveIkBranch (default branch,
// approximate legs, no yaw singularity, no tangent or degenerate
// subproblem, every branch in its half-plane). ok = false: the pose left
// that path somewhere and the caller solves it with SolveIk.
struct BatchLane {
  double l[3];  // leg lengths = U-joint distances (m)
  double t[6];  // th_t1..th_t6 (rad); th_t6 wrapped into (-pi, pi]
  double m4, m5, m6;
  std::int8_t k3, k12, k45;  // the subproblem solutions taken
  bool ok;
};

// Solves n poses, each 12 doubles at poses + k * stride (R_FE column-major,
// then p_FoEo_F), eight at a time. Requires AVX2 (IkBatchAvx2Available).
void SolveIkApproxAvx2(const BatchGeometry& g, const double* poses, std::size_t stride,
                       std::size_t n, BatchLane* out);

// The rows x, y, z, qw, qx, qy, qz of SolveIkRows (kinematics_batch.h),
// eight at a time: each checked as ValidPoseRow and solved from the pose
// PoseFromRow makes, bit for bit. Returns the index of the first invalid row
// (the lanes of it and after it are not meaningful), n when none.
std::size_t SolveIkRowsAvx2(const BatchGeometry& g, const double* rows, std::size_t n,
                            bool normalize, BatchLane* out);

}  // namespace rtw::internal

#endif  // RTW_SRC_KINEMATICS_BATCH_KERNEL_H_
