// The 1-DOF bilateral teleoperation model of thesis chapter 4 as fixed for
// rtwin (docs/teleop.md; rtw::teleop): plant, impedance sets, weights,
// Kalman sensor parameters. Units SI: m, kg, s, N, N/m, N s/m, rad/s (Hz
// only where a name ends in _hz); the weights are dimensionless. Loads from a
// JSON model file (docs/formats.md: "units": "SI", or the thesis's
// "N, mm, s", converted on load); the spec's Phantom 1.5 model is the default.
#ifndef RTW_TELEOP_MODEL_H_
#define RTW_TELEOP_MODEL_H_

#include <complex>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtwin/src/base/errors.h"
#include "rtwin/control/state_space.h"
#include "rtwin/control/transfer_function.h"

namespace rtw::teleop {

// Millimetres per metre: for values shown in the thesis's mm and N/mm
// (stdout, report fields whose names say _mm or _N_per_mm, the options of
// the command line that are given in them).
inline constexpr double kMm = 1e3;

// A weight as gain * prod factor_i^power_i (each factor a low-order rational
// function). Kept factored so its realisation is a series of small blocks.
// Dimensionless (the same in every unit system).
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
  double M = 0, B = 0, K = 0;  // kg, N s/m, N/m
  double Dx = 0;               // active damping (slave only), N s/m
};

// Z(s) = K (tau s + 1): K N/m, tau s.
struct Impedance {
  double K = 0, tau = 0;
  control::Polynomial Poly() const { return control::Polynomial::Linear(K, K * tau); }
};

struct KalmanParameters {
  double T = 1e-3;               // sampling time, s
  double lambda_env_hz = 100.0;  // bandwidth of F_env
  double lambda_hop_hz = 5.0;    // bandwidth of F_hop
  double sigma2_env = 1.0, sigma2_hop = 1.0;  // white-noise intensities, N^2 s
  double lambda_acc_hz = 200.0;  // accelerometer conditioning filter
  // The thesis's 0.03 mm, 24.06 mm/s^2 sqrt(s) and 11.98 mm/s^2 divided by
  // 1e3, which multiply back to those exactly (the Kalman comparison runs on
  // the mm scale: teleop/design_scale.h).
  double d_pos = 0.03 / kMm;     // encoder quantum, m
  double rho = 24.06 / kMm;      // accelerometer noise density, m/s^2 sqrt(s)
  double d_acc = 11.98 / kMm;    // accelerometer quantum, m/s^2
  double d_F = 0.025;            // force-sensor quantum, N
};

struct Model {
  std::string name;
  Axis master, slave;
  Impedance env_nominal, hop_nominal;
  // Fidelity set: K_e log-spaced in [K_min, K_max] (N/m), tau fixed (s).
  double fid_K_min = 200.0, fid_K_max = 500.0, fid_tau = 0.05;
  int fid_samples = 16;
  // Robust-stability sets (for the bound check of Fig. 4.9): s, N/m.
  double env_tau_max = 0.05, env_K_check_min = 1.0, env_K_check_max = 1e6;
  double hop_K_min = 200.0, hop_K_max = 2000.0;
  Weight Ws, Delta, Wuh, b;
  KalmanParameters kalman;
  // The slave force sensor's dynamics seen by the force feedback of KFF and
  // P+FF: a pure delay (s; the spec's sensor: 6 ms, plus half its 1/540 s
  // sample period for the hold), realised by a Pade approximant of order
  // force_sensor_pade_order. 0 (the default) is the ideal sensor of the spec.
  double force_sensor_delay = 0.0;
  int force_sensor_pade_order = 4;
  // Design search box (N/m, N s/m, -).
  double kp_min = 10.0, kp_max = 1e4, kd_min = 0.1, kd_max = 100.0, kf_min = 0.01, kf_max = 10.0;
};

// The spec's Phantom 1.5 model (thesis 4.47-4.54, 4.56-4.67).
Model PhantomModel();

// The (n, n) Pade approximant of exp(-delay s): {numerator, denominator},
// ascending in s (rad/s). Both are the constant 1 when delay is 0.
std::pair<control::Polynomial, control::Polynomial> PadeDelay(double delay, int order);

// Reads a model file: every field optional (missing ones keep the Phantom
// default), unknown or wrong fields rejected. "units": "SI" files are read
// as they are; "N, mm, s" files (and files without "units", the format's
// first version) are converted to SI on load. Throws std::invalid_argument
// "<path>: field <json/pointer>: <reason>" (or file:line:column for bad JSON).
Model LoadModel(const std::string& path);
// The same from parsed JSON; `source` names the file in messages.
Model ModelFromJson(const nlohmann::json& j, const std::string& source);
// The model as the JSON of an SI model file ("units": "SI").
nlohmann::json ModelToJson(const Model& m);

// Runs `analysis` of a model from `source` (the file's path, or the name of
// the front end's argument). Every field can be in its range and their
// combination still leave the numerics (Lyapunov, DARE, polynomial products)
// without an answer; only they can tell, and their message names their
// routine, not the input: rethrown as InputError naming `source`. An empty
// source (the default model, no user input), errors that already name the
// input (InputError, OptionError) and std::bad_alloc pass unchanged.
template <typename F>
auto AnalyseModel(const std::string& source, F&& analysis) -> decltype(analysis()) {
  if (source.empty()) return analysis();
  try {
    return analysis();
  } catch (const InputError&) {
    throw;
  } catch (const OptionError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(source, 0, 0, std::string("the teleoperator model cannot be analysed: ") + e.what());
  }
}

}  // namespace rtw::teleop

#endif  // RTW_TELEOP_MODEL_H_
