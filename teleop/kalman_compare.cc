#include "rtwin/teleop/kalman_compare.h"

#include <fmt/format.h>

#include <algorithm>
#include <utility>

#include <cmath>
#include <numbers>

#include "rtwin/control/discrete.h"
#include "rtwin/src/base/json_file.h"
#include "rtwin/teleop/design_scale.h"

namespace rtw::teleop {

std::string SensorConfig::Name() const {
  auto side = [](const SensorSide& s) {
    std::string n = "pos";
    if (s.acc) n += "+acc";
    if (s.force) n += "+F";
    return n;
  };
  return side(master) + "/" + side(slave);
}

std::vector<SensorConfig> ThesisSensorConfigs() {
  std::vector<SensorConfig> c;
  for (bool acc : {false, true}) {
    c.push_back({{acc, false}, {acc, false}});
    c.push_back({{acc, true}, {acc, false}});
    c.push_back({{acc, false}, {acc, true}});
    c.push_back({{acc, true}, {acc, true}});
  }
  return c;
}

KalmanComparison CompareSensorConfig(const Model& m_si, const SensorConfig& cfg) {
  // The filter on the core's scale (design_scale.h: mm, mm/s, N), P+ back to SI.
  const Model m = core::ToCore(m_si);
  const KalmanParameters& k = m.kalman;
  const double two_pi = 2.0 * std::numbers::pi;
  const double l_env = two_pi * k.lambda_env_hz, l_hop = two_pi * k.lambda_hop_hz;
  const double l_acc = two_pi * k.lambda_acc_hz;
  const double qf = k.d_F * k.d_F / 12.0;
  // Build the state list per side: x, v, [F], [a].
  struct Side {
    const Axis* axis;
    SensorSide s;
    double l_force, sigma2;
    int x = -1, v = -1, f = -1, a = -1;
  };
  Side sides[2] = {{&m.slave, cfg.slave, l_env, k.sigma2_env}, {&m.master, cfg.master, l_hop, k.sigma2_hop}};
  int n = 0;
  for (Side& sd : sides) {
    sd.x = n++;
    sd.v = n++;
    if (!sd.s.force) sd.f = n++;
    if (sd.s.acc) sd.a = n++;
  }
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n), g = Eigen::MatrixXd::Zero(n, 2);
  Eigen::MatrixXd qc = Eigen::MatrixXd::Zero(2, 2);
  std::vector<Eigen::RowVectorXd> rows;
  std::vector<double> rdiag;
  for (int side = 0; side < 2; ++side) {
    const Side& sd = sides[side];
    // Spec 6: B_s = B_m = B, no D_x.
    const double M = sd.axis->M, B = sd.axis->B, K = sd.axis->K;
    a(sd.x, sd.v) = 1.0;
    // dv/dt = (-K x - B v + F) / M (+ quantisation noise of a sensed force)
    Eigen::RowVectorXd dv = Eigen::RowVectorXd::Zero(n);
    dv(sd.x) = -K / M;
    dv(sd.v) = -B / M;
    Eigen::VectorXd noise_dv = Eigen::VectorXd::Zero(2);  // how w enters dv/dt
    if (sd.s.force) {
      noise_dv(side) = 1.0 / M;
      qc(side, side) = qf;
    } else {
      dv(sd.f) = 1.0 / M;
      a(sd.f, sd.f) = -sd.l_force;
      g(sd.f, side) = sd.l_force;
      qc(side, side) = sd.sigma2;
    }
    a.row(sd.v) = dv;
    g(sd.v, side) += noise_dv(side);
    if (sd.s.acc) {
      // da/dt = -l_acc a + l_acc dv/dt
      a.row(sd.a) = l_acc * dv;
      a(sd.a, sd.a) -= l_acc;
      g(sd.a, side) += l_acc * noise_dv(side);
    }
    Eigen::RowVectorXd cx = Eigen::RowVectorXd::Zero(n);
    cx(sd.x) = 1.0;
    rows.push_back(cx);
    rdiag.push_back(k.d_pos * k.d_pos / 12.0);
    if (sd.s.acc) {
      Eigen::RowVectorXd ca = Eigen::RowVectorXd::Zero(n);
      ca(sd.a) = 1.0;
      rows.push_back(ca);
      rdiag.push_back(k.rho * k.rho / k.T + k.d_acc * k.d_acc / 12.0);
    }
  }
  Eigen::MatrixXd c(rows.size(), n), r = Eigen::MatrixXd::Zero(rows.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    c.row(i) = rows[i];
    r(i, i) = rdiag[i];
  }
  control::KalmanResult kf;
  try {
    const control::VanLoanResult d = control::VanLoanDiscretize(a, g, qc, k.T);
    kf = control::SteadyKalman(d.ad, c, d.qd, r);
  } catch (const std::exception& e) {
    // The numerics name their routine; the user needs the model's part.
    throw std::invalid_argument(fmt::format(
        "teleop kalman: sensor scheme {}: the model's steady-state Kalman filter cannot be computed ({}); "
        "check the model's kalman block (T, lambda_*_hz, sigma2_*) and the master and slave axes (M, B, K)",
        cfg.Name(), e.what()));
  }
  KalmanComparison out;
  out.config = cfg;
  out.states = n;
  // Map to (x_s, v_s, F_env, x_m, v_m, F_hop).
  const int idx[6] = {sides[0].x, sides[0].v, sides[0].f, sides[1].x, sides[1].v, sides[1].f};
  out.p_post.setZero();
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      if (idx[i] >= 0 && idx[j] >= 0) out.p_post(i, j) = kf.p_post(idx[i], idx[j]);
    }
    if (idx[i] < 0) out.p_post(i, i) = qf;
  }
  auto spec = [](const Eigen::MatrixXd& x) { return Eigen::JacobiSVD<Eigen::MatrixXd>(x).singularValues()(0); };
  out.norm_mm = spec(out.p_post);
  out.slave_norm_mm = spec(out.p_post.topLeftCorner(3, 3));
  out.master_norm_mm = spec(out.p_post.bottomRightCorner(3, 3));
  // P+ to SI: positions and velocities mm -> m, forces N.
  const double to_si[6] = {1.0 / core::kLengthPerM, 1.0 / core::kLengthPerM, 1.0,
                           1.0 / core::kLengthPerM, 1.0 / core::kLengthPerM, 1.0};
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) out.p_post(i, j) *= to_si[i] * to_si[j];
  }
  return out;
}

nlohmann::json KalmanJson(const std::vector<KalmanComparison>& r) {
  nlohmann::json cfgs = nlohmann::json::object();
  nlohmann::json order = nlohmann::json::array();
  for (const auto& c : r) {
    std::vector<double> diag(6);
    for (int i = 0; i < 6; ++i) diag[i] = c.p_post(i, i);
    cfgs[c.config.Name()] = {{"norm_mm", c.norm_mm}, {"slave_norm_mm", c.slave_norm_mm},
                             {"master_norm_mm", c.master_norm_mm}, {"diag", diag},
                             {"diag_units", {"m^2", "(m/s)^2", "N^2", "m^2", "(m/s)^2", "N^2"}},
                             {"filter_states", c.states}};
    order.push_back(c.config.Name());
  }
  return {{"configs", cfgs},
          {"order", order},
          {"diag_states", {"x_s [m^2]", "v_s [(m/s)^2]", "F_env [N^2]", "x_m [m^2]", "v_m [(m/s)^2]", "F_hop [N^2]"}},
          {"convention", "P+ = steady a-posteriori error covariance (thesis 4.33), diag in SI; norm_mm, "
                         "slave_norm_mm, master_norm_mm are spectral norms of P+ with lengths in mm (mm^2, "
                         "(mm/s)^2, N^2: the thesis's measure, which ranks the configurations)"}};
}

nlohmann::json KalmanReport(const Model& m, std::vector<KalmanComparison>* comparisons) {
  std::vector<KalmanComparison> r;
  for (const auto& c : ThesisSensorConfigs()) r.push_back(CompareSensorConfig(m, c));
  nlohmann::json j = KalmanJson(r);
  j["model"] = m.name;
  std::vector<std::pair<double, std::string>> rank;
  for (const auto& c : r) rank.push_back({c.norm_mm, c.config.Name()});
  std::stable_sort(rank.begin(), rank.end());
  nlohmann::json ranking = nlohmann::json::array();
  for (const auto& [n, name] : rank) ranking.push_back(name);
  j["ranking"] = ranking;
  RequireFiniteJson(j, "teleop kalman");
  if (comparisons) *comparisons = std::move(r);
  return j;
}

}  // namespace rtw::teleop
