// Eigen copies of MuJoCo's arrays: 3-vectors (xpos, site_xpos, ...) and
// row-major 3x3 matrices (xmat, site_xmat, ...).
#ifndef RTW_TWIN_MJ_EIGEN_H_
#define RTW_TWIN_MJ_EIGEN_H_

#include <Eigen/Dense>

namespace rtw::twin {

inline Eigen::Vector3d Vec3At(const double* p) { return Eigen::Vector3d(p[0], p[1], p[2]); }
inline Eigen::Matrix3d Mat3At(const double* p) {
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(p);
}

}  // namespace rtw::twin

#endif  // RTW_TWIN_MJ_EIGEN_H_
