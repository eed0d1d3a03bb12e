// Kalman-filter comparison of sensor schemes (thesis 4.4.2; spec section 6).
#ifndef RTW_TELEOP_KALMAN_COMPARE_H_
#define RTW_TELEOP_KALMAN_COMPARE_H_

#include <array>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "rtwin/teleop/model.h"

namespace rtw::teleop {

struct SensorSide {
  bool acc = false;    // accelerometer (with its conditioning filter state)
  bool force = false;  // force sensor
};
struct SensorConfig {
  SensorSide master, slave;
  std::string Name() const;  // "pos+acc+F/pos" (master/slave)
};
// The eight configurations of the thesis table, in its order.
std::vector<SensorConfig> ThesisSensorConfigs();

struct KalmanComparison {
  SensorConfig config;
  // P+ for (x_s, v_s, F_env, x_m, v_m, F_hop), SI (m^2, (m/s)^2, N^2 on the
  // diagonal); a sensed force: d_F^2/12, no cross-covariance.
  Eigen::Matrix<double, 6, 6> p_post;
  // Spectral norms of P+ (6x6, slave and master 3x3) with lengths in mm
  // (mm^2, (mm/s)^2, N^2): the thesis's measure. A norm of a matrix of mixed
  // units depends on the units; in SI the force variances would dominate.
  double norm_mm = 0, slave_norm_mm = 0, master_norm_mm = 0;
  int states = 0;  // of the filter model
};
// The continuous model, Van Loan discretisation, DARE and P+ of one config.
KalmanComparison CompareSensorConfig(const Model& m, const SensorConfig& c);
nlohmann::json KalmanJson(const std::vector<KalmanComparison>& r);
// The report of `rtwin teleop kalman` (kalman.json) for model `m`: the eight
// configurations of ThesisSensorConfigs, KalmanJson of them, plus "model"
// (its name) and "ranking" (configuration names, smallest norm_mm first,
// stable). `comparisons`, when given, receives the comparisons.
nlohmann::json KalmanReport(const Model& m, std::vector<KalmanComparison>* comparisons = nullptr);

}  // namespace rtw::teleop

#endif  // RTW_TELEOP_KALMAN_COMPARE_H_
