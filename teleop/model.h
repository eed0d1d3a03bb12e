// The 1-DOF bilateral teleoperation model of thesis chapter 4 as fixed for
// rtwin (docs/teleop.md; rtw::teleop): plant, impedance sets, weights,
// Kalman sensor parameters. Units: N, mm, s, rad/s. Loads from a JSON model
// file (docs/formats.md); the spec's Phantom 1.5 model is the default.
#ifndef RTW_TELEOP_MODEL_H_
#define RTW_TELEOP_MODEL_H_

#include <complex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "control/state_space.h"
#include "control/transfer_function.h"

namespace rtw::teleop {

// A weight as gain * prod factor_i^power_i (each factor a low-order rational
// function). Kept factored so its realisation is a series of small blocks.
struct Weight {
  double gain = 1.0;
  std::vector<control::TransferFunction> factors;  // powers already expanded

  std::complex<double> operator()(std::complex<double> s) const;
  int NumeratorDegree() const;
  int DenominatorDegree() const;
  bool IsProper() const { return NumeratorDegree() <= DenominatorDegree(); }
  // Series realisation of the factors (throws for an improper weight).
  control::StateSpace ToStateSpace() const;
  // 1 / weight (factors inverted).
  Weight Inverse() const;
};

struct Axis {
  double M = 0, B = 0, K = 0;  // N s^2/mm, N s/mm, N/mm
  double Dx = 0;               // active damping (slave only), N s/mm
};

// Z(s) = K (tau s + 1).
struct Impedance {
  double K = 0, tau = 0;
  control::Polynomial Poly() const { return control::Polynomial::Linear(K, K * tau); }
};

struct KalmanParameters {
  double T = 1e-3;               // sampling time, s
  double lambda_env_hz = 100.0;  // bandwidth of F_env
  double lambda_hop_hz = 5.0;    // bandwidth of F_hop
  double sigma2_env = 1.0, sigma2_hop = 1.0;  // white-noise intensities
  double lambda_acc_hz = 200.0;  // accelerometer conditioning filter
  double d_pos = 0.03;           // encoder quantum, mm
  double rho = 24.06;            // accelerometer noise density
  double d_acc = 11.98;          // accelerometer quantum
  double d_F = 0.025;            // force-sensor quantum, N
};

struct Model {
  std::string name;
  Axis master, slave;
  Impedance env_nominal, hop_nominal;
  // Fidelity set: K_e log-spaced in [K_min, K_max], tau fixed.
  double fid_K_min = 0.2, fid_K_max = 0.5, fid_tau = 0.05;
  int fid_samples = 16;
  // Robust-stability sets (for the bound check of Fig. 4.9).
  double env_tau_max = 0.05, env_K_check_min = 1e-3, env_K_check_max = 1e3;
  double hop_K_min = 0.2, hop_K_max = 2.0;
  Weight Ws, Delta, Wuh, b;
  KalmanParameters kalman;
  // Design search box (N/mm, N s/mm, -).
  double kp_min = 0.01, kp_max = 10.0, kd_min = 1e-4, kd_max = 0.1, kf_min = 0.01, kf_max = 10.0;
};

// The spec's Phantom 1.5 model (thesis 4.47-4.54, 4.56-4.67).
Model PhantomModel();

// Reads a model file: every field optional (missing ones keep the Phantom
// default), unknown or wrong fields rejected. Throws std::invalid_argument
// "<path>: field <json/pointer>: <reason>" (or file:line:column for bad JSON).
Model LoadModel(const std::string& path);
// The same from parsed JSON; `source` names the file in messages.
Model ModelFromJson(const nlohmann::json& j, const std::string& source);
nlohmann::json ModelToJson(const Model& m);

}  // namespace rtw::teleop

#endif  // RTW_TELEOP_MODEL_H_
