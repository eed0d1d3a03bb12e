// The hybrid two-port of the 1-DOF teleoperator for PERR, KFF and P+FF and
// the design measures of thesis 4.2-4.3 (rtw::teleop); spec sections 2-4.
// Units SI (m, N, s; stiffness N/m, damping N s/m); the H-inf measures
// (||W_u T||inf, ||S W_p||inf) are dimensionless, the fidelity (an H2 norm of
// a dimensionless system) s^-1/2. The computations run on the thesis's N/mm
// scale inside (teleop/design_scale.h).
#ifndef RTW_TELEOP_TWO_PORT_H_
#define RTW_TELEOP_TWO_PORT_H_

#include <complex>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "rtwin/control/transfer_function.h"
#include "rtwin/teleop/model.h"

namespace rtw::teleop {

namespace core {
class PeakEstimator;
}  // namespace core

enum class Architecture { kPerr, kKff, kPff };
const char* ArchitectureName(Architecture a);  // "perr", "kff", "pff"
std::optional<Architecture> ParseArchitecture(const std::string& s);

// Slave position controller C = kp + kd s, force-feedback gain kf, blend
// alpha (0: PERR, 1: KFF). Units N/m, N s/m, -, -.
struct Gains {
  double kp = 0, kd = 0, kf = 0, alpha = 0;
};
// Throws std::invalid_argument naming the gain for negative or NaN values or
// alpha outside [0, 1].
void ValidateGains(const Gains& g);

// [F_h; x_s] = [h11 h12; h21 h22] [x_m; F_e] as rational functions: h11
// N/m, h12 and h21 dimensionless, h22 m/N.
struct HybridParameters {
  control::TransferFunction h11, h12, h21, h22;
};
HybridParameters ComputeHybrid(const Model& m, const Gains& g);

// Z_t = (h11 + (h11 h22 - h12 h21) Z_e) / (1 + h22 Z_e) and
// dZ_t/dZ_e = -h12 h21 / (1 + h22 Z_e)^2 at one point.
std::complex<double> TransmittedImpedance(const HybridParameters& h, std::complex<double> ze,
                                          std::complex<double> s);
// dZt/dZe as one reduced rational function: kf ((1-a) C + a Dn) C / (Dn + Ze)^2.
control::TransferFunction ImpedanceSensitivity(const Model& m, const Gains& g, const Impedance& ze);
// ||W_s dZt/dZe||_2 at Z_e.
double Fidelity(const Model& m, const Gains& g, const Impedance& ze);
// The K_e samples of the fidelity set (log-spaced), N/m.
std::vector<double> FidelitySetStiffnesses(const Model& m);

// Loop gain at the nominal impedances, T and the closed-loop polynomial
// (Dn * det of the 2x2 closed loop; see docs/teleop.md).
struct RobustStabilityParts {
  control::TransferFunction T;          // P^ / (1 + P^)
  control::Polynomial characteristic;   // closed-loop characteristic polynomial, (N/m)^3
  bool nominally_stable = false;
};
RobustStabilityParts ComputeRobustStabilityParts(const Model& m, const Gains& g);
// W_u T as a state-space system built from small blocks.
control::StateSpace WuT(const Model& m, const Gains& g);
// S W_p = (1 - h21) / b.
control::StateSpace SWp(const Model& m, const Gains& g);
// W_u = W_ue + W_uh + W_ue W_uh at one point (W_ue = Delta / (h22 Ze^)).
std::complex<double> Wu(const Model& m, const Gains& g, std::complex<double> s);

// Fast estimates of ||W_u T||inf and ||S W_p||inf for the design search: the
// peak of |G(jw)| on a fixed log grid (weights evaluated once) refined by a
// golden-section search around the largest grid values. A lower bound of the
// exact norm (HinfNorm), to within the refinement tolerance; the search
// verifies its answer with the exact norms.
class PeakEstimator {
 public:
  explicit PeakEstimator(const Model& m, int points = 400);
  ~PeakEstimator();
  double RobustStability(const Gains& g) const;  // +inf if not nominally stable
  double Tracking(const Gains& g) const;

 private:
  std::unique_ptr<core::PeakEstimator> core_;  // on the core's scale (design_scale.h)
};

struct Measures {
  bool nominally_stable = false;
  double robust_stability = 0;  // ||W_u T||inf (+inf when not nominally stable)
  double tracking = 0;          // ||S W_p||inf
  double fidelity_nominal = 0;  // at Z_e^
  double fidelity_worst = 0;    // min over the fidelity set
  double worst_K = 0;           // the K_e of the worst case, N/m
  bool feasible = false;
  // How far from feasible: sum of the constraint excesses (0 when feasible).
  double violation = 0;
};
Measures Evaluate(const Model& m, const Gains& g);
nlohmann::json MeasuresJson(const Measures& r);
// The unit of each number of MeasuresJson, by key (docs/formats.md, "Units"):
// the H-inf norms and the violation "1"; the fidelity, the H2 norm of the
// dimensionless W_s dZt/dZe, "s^-1/2"; fidelity_worst_K "N/m".
nlohmann::json MeasuresUnitsJson();

// The check of Fig. 4.9 on a frequency grid: |(Ze - Ze^)/(1/h22 + Ze)| <=
// |Delta| over the environment set and |(Zhop^ - Zhop)/(h11 + Zhop)| <= |W_uh|
// over the operator set. ratio = max |term| / |bound|; <= 1 means it bounds.
struct BoundCheck {
  // frequencies rad/s, K N/m, tau s
  double env_max_ratio = 0, env_frequency = 0, env_K = 0, env_tau = 0;
  double env_violated_fraction = 0;  // of grid points (w, Ze) with ratio > 1
  double hop_max_ratio = 0, hop_frequency = 0, hop_K = 0;
  double hop_violated_fraction = 0;
};
BoundCheck CheckUncertaintyBounds(const Model& m, const Gains& g, int frequencies = 200);
nlohmann::json BoundCheckJson(const BoundCheck& b);

// What `rtwin teleop evaluate --json` prints for one gain point: the
// measures, arch, alpha, gains {kp, kd, kf} (N/m, N s/m, -) and the bounds
// check (fidelity_worst_K and the bounds' K in N/m), with "units": "SI".
nlohmann::json EvaluationJson(const Model& m, Architecture arch, const Gains& g);

}  // namespace rtw::teleop

#endif  // RTW_TELEOP_TWO_PORT_H_
