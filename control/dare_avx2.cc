// SolveDare's doubling iteration compiled for AVX2 + FMA (CMake sets the
// flags for this file only; discrete.cc calls it when the CPU has both).
// Eigen's templates here are instantiated under the namespace name
// rtw_eigen_avx2, so the linker never mixes them with the baseline SSE2 ones
// of the other files; nothing else from a header is instantiated here.
#define Eigen rtw_eigen_avx2
#include <Eigen/Dense>

namespace rtw::control::internal {
namespace {
#include "rtwin/control/dare_doubling.inc"
}  // namespace

bool DoublingIterateAvx2(int n, const double* a, const double* g, double* h, double tol, int max_iterations) {
  return DoublingIterate(n, a, g, h, tol, max_iterations);
}

}  // namespace rtw::control::internal
