// The scale of the chapter-4 design numerics (rtw::teleop; docs/teleop.md,
// "Units"). The public types of teleop/ are SI (m, kg, s, N, N/m, N s/m).
// The numerical core of the design (two-port polynomials, the H-inf and H2
// measures, the design search, the Kalman comparison) works on the thesis's
// scale instead: the unit of length is 1 mm (stiffness N/mm, damping
// N s/mm, mass N s^2/mm), force N, time s. This is a nondimensionalisation
// at the entry and exit of the core (as Ceres scales its parameters), not a
// second unit system of the API: the search grids, the bisection and
// Nelder-Mead tolerances and the H-inf iteration were tuned on this scale,
// and keeping it keeps their results; no core-scaled value leaves teleop/.
//
// Internal header of rtw::teleop (two_port.cc, design.cc, kalman_compare.cc,
// model.cc use it).
#ifndef RTW_TELEOP_DESIGN_SCALE_H_
#define RTW_TELEOP_DESIGN_SCALE_H_

#include <vector>

#include "rtwin/teleop/model.h"
#include "rtwin/teleop/two_port.h"

namespace rtw::teleop::core {

// Core units of length per metre (1 core length unit = 1 mm).
inline constexpr double kLengthPerM = 1e3;

// Stiffness, damping and mass scale as force per length (N/m -> N/mm: / 1e3);
// lengths, velocities and accelerations as length (m -> mm: * 1e3).
inline double PerLengthToCore(double si) { return si / kLengthPerM; }
inline double PerLengthFromCore(double core) { return core * kLengthPerM; }
inline double LengthToCore(double si) { return si * kLengthPerM; }
inline double LengthFromCore(double core) { return core / kLengthPerM; }

Model ToCore(const Model& si);    // the model on the core's scale
Model FromCore(const Model& core);
Gains ToCore(const Gains& si);    // kp, kd scaled; kf, alpha dimensionless
Gains FromCore(const Gains& core);
Impedance ToCore(const Impedance& si);
// The stiffnesses of the measures (worst_K) back to SI.
Measures FromCore(const Measures& core);

// The two-port measures on the core's scale (model and gains from ToCore):
// the same functions as the public ones of two_port.h, which wrap these.
HybridParameters ComputeHybrid(const Model& m, const Gains& g);
control::TransferFunction ImpedanceSensitivity(const Model& m, const Gains& g, const Impedance& ze);
double Fidelity(const Model& m, const Gains& g, const Impedance& ze);
std::vector<double> FidelitySetStiffnesses(const Model& m);  // N/mm
RobustStabilityParts ComputeRobustStabilityParts(const Model& m, const Gains& g);
control::StateSpace WuT(const Model& m, const Gains& g);
control::StateSpace SWp(const Model& m, const Gains& g);
std::complex<double> Wu(const Model& m, const Gains& g, std::complex<double> s);
Measures Evaluate(const Model& m, const Gains& g);  // worst_K in N/mm
BoundCheck CheckUncertaintyBounds(const Model& m, const Gains& g, int frequencies);  // K in N/mm

// teleop::PeakEstimator on the core's scale (keeps its own copy of the model).
class PeakEstimator {
 public:
  explicit PeakEstimator(const Model& core_model, int points = 400);
  double RobustStability(const Gains& g) const;  // +inf if not nominally stable
  double Tracking(const Gains& g) const;

 private:
  template <typename F>
  double Peak(F&& f) const;
  Model m_;
  std::vector<double> w_;
  std::vector<std::complex<double>> delta_, wuh_, wp_;
};

}  // namespace rtw::teleop::core

#endif  // RTW_TELEOP_DESIGN_SCALE_H_
