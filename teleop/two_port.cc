#include "rtwin/teleop/two_port.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <tuple>

#include "rtwin/control/norms.h"
#include "rtwin/src/base/json_file.h"
#include "rtwin/teleop/design_scale.h"

namespace rtw::teleop {

using control::Polynomial;
using control::StateSpace;
using control::TransferFunction;
using Cx = std::complex<double>;

const char* ArchitectureName(Architecture a) {
  switch (a) {
    case Architecture::kPerr: return "perr";
    case Architecture::kKff: return "kff";
    case Architecture::kPff: return "pff";
  }
  return "?";
}

std::optional<Architecture> ParseArchitecture(const std::string& s) {
  if (s == "perr") return Architecture::kPerr;
  if (s == "kff") return Architecture::kKff;
  if (s == "pff") return Architecture::kPff;
  return std::nullopt;
}

void ValidateGains(const Gains& g) {
  auto check = [](double v, const char* name) {
    if (!std::isfinite(v)) throw std::invalid_argument(std::string(name) + " must be a finite number");
    if (v < 0.0) throw std::invalid_argument(std::string(name) + " must be >= 0");
  };
  check(g.kp, "kp");
  check(g.kd, "kd");
  check(g.kf, "kf");
  if (!std::isfinite(g.alpha) || g.alpha < 0.0 || g.alpha > 1.0) {
    throw std::invalid_argument("alpha must be in [0, 1]");
  }
}

// ---- core: the measures on the thesis's N/mm scale (design_scale.h) ------
namespace core {
namespace {

// The force sensor D = sn / sd (teleop/model.h) multiplies F_e in the force
// feedback: F_mc = kf[-(1 - a) C (x_m - x_s) + a D F_e]. With the ideal
// sensor sn = sd = 1 and every product below is the spec's, bit for bit.
struct Polys {
  Polynomial zm, zs, c, dn, sn, sd;
};

Polys MakePolys(const Model& m, const Gains& g) {
  Polys p;
  p.zm = Polynomial({m.master.K, m.master.B, m.master.M});
  p.zs = Polynomial({m.slave.K, m.slave.B + m.slave.Dx, m.slave.M});
  p.c = Polynomial::Linear(g.kp, g.kd);
  p.dn = p.zs + p.c;
  std::tie(p.sn, p.sd) = PadeDelay(m.force_sensor_delay, m.force_sensor_pade_order);
  return p;
}

// kf ((1 - a) C sd + a Dn sn) C: the numerator shared by dZt/dZe and the
// loop gain (whose denominators carry sd).
Polynomial ForceNumerator(const Polys& p, const Gains& g) {
  return g.kf * (((1.0 - g.alpha) * (p.c * p.sd) + g.alpha * (p.dn * p.sn)) * p.c);
}

// The closed loop's determinant times sd: the 2x2 closed loop
// [sd (Zm + Zhop + (1-a) kf C), -kf((1-a) C sd - a sn Ze); -C, Dn + Ze].
Polynomial LoopDeterminant(const Polys& p, const Gains& g, const Polynomial& ze, const Polynomial& zh) {
  const double a = g.alpha;
  return ((p.zm + zh + ((1.0 - a) * g.kf) * p.c) * p.sd) * (p.dn + ze) -
         g.kf * (p.c * ((1.0 - a) * (p.c * p.sd) - a * (p.sn * ze)));
}

bool RootsInLhp(const Polynomial& q) {
  for (const auto& r : q.Roots()) {
    if (!(r.real() < 0.0)) return false;
  }
  return true;
}

const control::HinfOptions kHinf{1e-8, 1e-7, 60};

}  // namespace

HybridParameters ComputeHybrid(const Model& m, const Gains& g) {
  const Polys p = MakePolys(m, g);
  const double a = g.alpha;
  HybridParameters h;
  h.h11 = TransferFunction(p.zm * p.dn + ((1.0 - a) * g.kf) * (p.c * p.zs), p.dn);
  h.h12 = TransferFunction(-1.0 * (((1.0 - a) * g.kf) * (p.c * p.sd) + (a * g.kf) * (p.dn * p.sn)), p.dn * p.sd);
  h.h21 = TransferFunction(p.c, p.dn);
  h.h22 = TransferFunction(Polynomial::Constant(1.0), p.dn);
  return h;
}

TransferFunction ImpedanceSensitivity(const Model& m, const Gains& g, const Impedance& ze) {
  const Polys p = MakePolys(m, g);
  const Polynomial d = p.dn + ze.Poly();
  return TransferFunction(ForceNumerator(p, g), (d * d) * p.sd);
}

double Fidelity(const Model& m, const Gains& g, const Impedance& ze) {
  const StateSpace f = control::Series(core::ImpedanceSensitivity(m, g, ze).ToStateSpace(), m.Ws.ToStateSpace());
  return control::H2Norm(f);
}

std::vector<double> FidelitySetStiffnesses(const Model& m) {
  std::vector<double> k;
  const int n = m.fid_samples;
  for (int i = 0; i < n; ++i) {
    const double t = n == 1 ? 0.0 : static_cast<double>(i) / (n - 1);
    k.push_back(m.fid_K_min * std::pow(m.fid_K_max / m.fid_K_min, t));
  }
  return k;
}

RobustStabilityParts ComputeRobustStabilityParts(const Model& m, const Gains& g) {
  const Polys p = MakePolys(m, g);
  const Polynomial ze = m.env_nominal.Poly(), zh = m.hop_nominal.Poly();
  const Polynomial det = LoopDeterminant(p, g, ze, zh);
  const Polynomial n = ForceNumerator(p, g) * ze;
  RobustStabilityParts r;
  r.characteristic = p.dn * det;  // = (h11 + Zhop)(1 + h22 Ze) Dn^2 sd (1 + P^)
  r.T = TransferFunction(n, r.characteristic);
  // sd is Hurwitz (a Pade denominator), so det's roots are the loop's.
  r.nominally_stable = RootsInLhp(p.dn) && RootsInLhp(det);
  return r;
}

StateSpace WuT(const Model& m, const Gains& g) {
  const Polys p = MakePolys(m, g);
  const RobustStabilityParts parts = core::ComputeRobustStabilityParts(m, g);
  // W_u T = Delta / Ze^ (1 + W_uh) (Dn T) + W_uh T, with Dn T = N / det proper.
  const Polynomial ze = m.env_nominal.Poly(), zh = m.hop_nominal.Poly();
  const Polynomial det = LoopDeterminant(p, g, ze, zh);
  const StateSpace dn_t = TransferFunction(parts.T.num(), det).ToStateSpace();
  const StateSpace t = parts.T.ToStateSpace();
  const StateSpace wuh = m.Wuh.ToStateSpace();
  const StateSpace one_plus_wuh = control::Parallel(wuh, StateSpace::Gain(Eigen::MatrixXd::Constant(1, 1, 1.0)));
  const StateSpace delta_over_ze =
      control::Series(m.Delta.ToStateSpace(), TransferFunction(Polynomial::Constant(1.0), ze).ToStateSpace());
  const StateSpace env_part = control::Series(control::Series(dn_t, delta_over_ze), one_plus_wuh);
  return control::Parallel(env_part, control::Series(t, wuh));
}

StateSpace SWp(const Model& m, const Gains& g) {
  const Polys p = MakePolys(m, g);
  return control::Series(TransferFunction(p.zs, p.dn).ToStateSpace(), m.b.Inverse().ToStateSpace());
}

Cx Wu(const Model& m, const Gains& g, Cx s) {
  const Polys p = MakePolys(m, g);
  const Cx wue = m.Delta(s) * p.dn(s) / m.env_nominal.Poly()(s);
  const Cx wuh = m.Wuh(s);
  return wue + wuh + wue * wuh;
}

Measures Evaluate(const Model& m, const Gains& g) {
  ValidateGains(g);
  Measures r;
  const RobustStabilityParts parts = core::ComputeRobustStabilityParts(m, g);
  r.nominally_stable = parts.nominally_stable;
  r.robust_stability = r.nominally_stable ? control::HinfNorm(core::WuT(m, g), kHinf).norm
                                          : std::numeric_limits<double>::infinity();
  r.tracking = control::HinfNorm(core::SWp(m, g), kHinf).norm;
  r.fidelity_nominal = core::Fidelity(m, g, m.env_nominal);
  r.fidelity_worst = std::numeric_limits<double>::infinity();
  for (double k : core::FidelitySetStiffnesses(m)) {
    const double f = core::Fidelity(m, g, Impedance{k, m.fid_tau});
    if (f < r.fidelity_worst) {
      r.fidelity_worst = f;
      r.worst_K = k;
    }
  }
  r.violation = std::max(0.0, r.tracking - 1.0) +
                (r.nominally_stable ? std::max(0.0, r.robust_stability - 1.0) : 10.0);
  r.feasible = r.violation == 0.0;
  return r;
}

PeakEstimator::PeakEstimator(const Model& core_model, int points) : m_(core_model) {
  const Model& m = m_;
  for (int i = 0; i < points; ++i) {
    const double w = 1e-2 * std::pow(1e7, static_cast<double>(i) / (points - 1));  // 0.01 .. 1e5 rad/s
    w_.push_back(w);
    delta_.push_back(m.Delta(Cx(0, w)));
    wuh_.push_back(m.Wuh(Cx(0, w)));
    wp_.push_back(1.0 / m.b(Cx(0, w)));
  }
}

template <typename F>
double PeakEstimator::Peak(F&& f) const {
  // f(i, s): |G| at grid point i (s = j w_i) or, with i < 0, at any s.
  const int n = static_cast<int>(w_.size());
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) v[i] = f(i, Cx(0, w_[i]));
  double best = 0.0;
  for (int i = 0; i < n; ++i) best = std::max(best, v[i]);
  // Refine the two largest local maxima.
  std::vector<int> maxima;
  for (int i = 0; i < n; ++i) {
    if ((i == 0 || v[i] >= v[i - 1]) && (i == n - 1 || v[i] >= v[i + 1])) maxima.push_back(i);
  }
  std::sort(maxima.begin(), maxima.end(), [&](int a, int b) { return v[a] > v[b]; });
  if (maxima.size() > 2) maxima.resize(2);
  const double gr = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int i : maxima) {
    if (i == 0 || i == n - 1) continue;
    double l = std::log(w_[i - 1]), u = std::log(w_[i + 1]);
    auto g = [&](double x) { return f(-1, Cx(0, std::exp(x))); };
    double x1 = u - gr * (u - l), x2 = l + gr * (u - l), v1 = g(x1), v2 = g(x2);
    for (int k = 0; k < 30; ++k) {
      if (v1 > v2) { u = x2; x2 = x1; v2 = v1; x1 = u - gr * (u - l); v1 = g(x1); }
      else { l = x1; x1 = x2; v1 = v2; x2 = l + gr * (u - l); v2 = g(x2); }
    }
    best = std::max({best, v1, v2});
  }
  return best;
}

double PeakEstimator::RobustStability(const Gains& g) const {
  if (!core::ComputeRobustStabilityParts(m_, g).nominally_stable) return std::numeric_limits<double>::infinity();
  const Polys p = MakePolys(m_, g);
  const Polynomial ze = m_.env_nominal.Poly(), zh = m_.hop_nominal.Poly();
  const double a = g.alpha;
  const bool ideal_sensor = m_.force_sensor_delay == 0.0;
  return Peak([&](int i, Cx s) {
    const Cx zm = p.zm(s), c = p.c(s), dn = p.dn(s), zes = ze(s), zhs = zh(s);
    // The ideal sensor's expressions kept apart: the spec's designs to the bit.
    const Cx sn = ideal_sensor ? Cx(1.0) : p.sn(s), sd = ideal_sensor ? Cx(1.0) : p.sd(s);
    const Cx det = ideal_sensor
                       ? (zm + zhs + (1.0 - a) * g.kf * c) * (dn + zes) - g.kf * c * ((1.0 - a) * c - a * zes)
                       : (zm + zhs + (1.0 - a) * g.kf * c) * sd * (dn + zes) -
                             g.kf * c * ((1.0 - a) * c * sd - a * sn * zes);
    const Cx n = ideal_sensor ? g.kf * ((1.0 - a) * c + a * dn) * c * zes
                              : g.kf * ((1.0 - a) * c * sd + a * dn * sn) * c * zes;
    const Cx t = n / (dn * det);
    const Cx delta = i >= 0 ? delta_[i] : m_.Delta(s), wuh = i >= 0 ? wuh_[i] : m_.Wuh(s);
    const Cx wue = delta * dn / zes;
    return std::abs((wue + wuh + wue * wuh) * t);
  });
}

double PeakEstimator::Tracking(const Gains& g) const {
  const Polys p = MakePolys(m_, g);
  return Peak([&](int i, Cx s) {
    const Cx wp = i >= 0 ? wp_[i] : 1.0 / m_.b(s);
    return std::abs(p.zs(s) / p.dn(s) * wp);
  });
}

BoundCheck CheckUncertaintyBounds(const Model& m, const Gains& g, int nf) {
  ValidateGains(g);
  const HybridParameters h = core::ComputeHybrid(m, g);
  BoundCheck b;
  const Polynomial ze_hat = m.env_nominal.Poly(), zh_hat = m.hop_nominal.Poly();
  std::vector<double> ks = {0.0};
  for (int i = 0; i < 41; ++i) {
    ks.push_back(m.env_K_check_min * std::pow(m.env_K_check_max / m.env_K_check_min, i / 40.0));
  }
  long env_total = 0, env_bad = 0, hop_total = 0, hop_bad = 0;
  for (int i = 0; i < nf; ++i) {
    const double w = 0.1 * std::pow(1e5, static_cast<double>(i) / (nf - 1));  // 0.1 .. 1e4 rad/s
    const Cx s(0.0, w);
    const Cx inv_h22 = 1.0 / h.h22(s), h11 = h.h11(s);
    const double delta = std::abs(m.Delta(s)), wuh = std::abs(m.Wuh(s));
    for (int it = 0; it <= 4; ++it) {
      const double tau = m.env_tau_max * it / 4.0;
      for (double k : ks) {
        const Cx ze = k * (1.0 + tau * s);
        const double ratio = std::abs((ze - ze_hat(s)) / (inv_h22 + ze)) / delta;
        ++env_total;
        if (ratio > 1.0) ++env_bad;
        if (ratio > b.env_max_ratio) {
          b.env_max_ratio = ratio;
          b.env_frequency = w;
          b.env_K = k;
          b.env_tau = tau;
        }
      }
    }
    for (int ik = 0; ik <= 20; ++ik) {
      const double k = m.hop_K_min + (m.hop_K_max - m.hop_K_min) * ik / 20.0;
      const Cx zh = k * (1.0 + m.hop_nominal.tau * s);
      const double ratio = std::abs((zh_hat(s) - zh) / (h11 + zh)) / wuh;
      ++hop_total;
      if (ratio > 1.0) ++hop_bad;
      if (ratio > b.hop_max_ratio) {
        b.hop_max_ratio = ratio;
        b.hop_frequency = w;
        b.hop_K = k;
      }
    }
  }
  b.env_violated_fraction = static_cast<double>(env_bad) / env_total;
  b.hop_violated_fraction = static_cast<double>(hop_bad) / hop_total;
  return b;
}

}  // namespace core

// ---- the SI API ------------------------------------------------------------
namespace core {

Gains ToCore(const Gains& si) { return {PerLengthToCore(si.kp), PerLengthToCore(si.kd), si.kf, si.alpha}; }
Gains FromCore(const Gains& c) { return {PerLengthFromCore(c.kp), PerLengthFromCore(c.kd), c.kf, c.alpha}; }
Impedance ToCore(const Impedance& si) { return {PerLengthToCore(si.K), si.tau}; }
Measures FromCore(const Measures& c) {
  Measures r = c;
  r.worst_K = PerLengthFromCore(c.worst_K);
  return r;
}

}  // namespace core

namespace {
// A polynomial times a scalar (the unit changes of the public results).
Polynomial Scaled(double f, const Polynomial& p) { return f * p; }
}  // namespace

HybridParameters ComputeHybrid(const Model& m, const Gains& g) {
  HybridParameters h = core::ComputeHybrid(core::ToCore(m), core::ToCore(g));
  // h11 N/mm -> N/m, h22 mm/N -> m/N; h12 and h21 are dimensionless.
  h.h11 = TransferFunction(Scaled(core::kLengthPerM, h.h11.num()), h.h11.den());
  h.h22 = TransferFunction(Scaled(1.0 / core::kLengthPerM, h.h22.num()), h.h22.den());
  return h;
}

Cx TransmittedImpedance(const HybridParameters& h, Cx ze, Cx s) {
  const Cx h11 = h.h11(s), h12 = h.h12(s), h21 = h.h21(s), h22 = h.h22(s);
  return (h11 + (h11 * h22 - h12 * h21) * ze) / (1.0 + h22 * ze);
}

TransferFunction ImpedanceSensitivity(const Model& m, const Gains& g, const Impedance& ze) {
  return core::ImpedanceSensitivity(core::ToCore(m), core::ToCore(g), core::ToCore(ze));  // dimensionless
}

double Fidelity(const Model& m, const Gains& g, const Impedance& ze) {
  return core::Fidelity(core::ToCore(m), core::ToCore(g), core::ToCore(ze));
}

std::vector<double> FidelitySetStiffnesses(const Model& m) {
  std::vector<double> k = core::FidelitySetStiffnesses(core::ToCore(m));
  for (double& v : k) v = core::PerLengthFromCore(v);
  return k;
}

RobustStabilityParts ComputeRobustStabilityParts(const Model& m, const Gains& g) {
  RobustStabilityParts r = core::ComputeRobustStabilityParts(core::ToCore(m), core::ToCore(g));
  // The characteristic polynomial is of (N/mm)^3; T (dimensionless) keeps its value.
  const double f = core::kLengthPerM * core::kLengthPerM * core::kLengthPerM;
  r.characteristic = Scaled(f, r.characteristic);
  r.T = TransferFunction(Scaled(f, r.T.num()), r.characteristic);
  return r;
}

StateSpace WuT(const Model& m, const Gains& g) { return core::WuT(core::ToCore(m), core::ToCore(g)); }
StateSpace SWp(const Model& m, const Gains& g) { return core::SWp(core::ToCore(m), core::ToCore(g)); }
Cx Wu(const Model& m, const Gains& g, Cx s) { return core::Wu(core::ToCore(m), core::ToCore(g), s); }

Measures Evaluate(const Model& m, const Gains& g) {
  ValidateGains(g);
  return core::FromCore(core::Evaluate(core::ToCore(m), core::ToCore(g)));
}

PeakEstimator::PeakEstimator(const Model& m, int points)
    : core_(std::make_unique<core::PeakEstimator>(core::ToCore(m), points)) {}
PeakEstimator::~PeakEstimator() = default;
double PeakEstimator::RobustStability(const Gains& g) const { return core_->RobustStability(core::ToCore(g)); }
double PeakEstimator::Tracking(const Gains& g) const { return core_->Tracking(core::ToCore(g)); }

BoundCheck CheckUncertaintyBounds(const Model& m, const Gains& g, int nf) {
  ValidateGains(g);
  BoundCheck b = core::CheckUncertaintyBounds(core::ToCore(m), core::ToCore(g), nf);
  b.env_K = core::PerLengthFromCore(b.env_K);
  b.hop_K = core::PerLengthFromCore(b.hop_K);
  return b;
}

nlohmann::json MeasuresJson(const Measures& r) {
  auto num = [](double v) -> nlohmann::json { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"nominally_stable", r.nominally_stable},
          {"robust_stability", num(r.robust_stability)},
          {"tracking", num(r.tracking)},
          {"fidelity_nominal", num(r.fidelity_nominal)},
          {"fidelity_worst", num(r.fidelity_worst)},
          {"fidelity_worst_K", r.worst_K},
          {"feasible", r.feasible},
          {"violation", num(r.violation)}};
}

nlohmann::json MeasuresUnitsJson() {
  // ||G||_2 = sqrt(integral of |g(t)|^2 dt): a dimensionless G has g in 1/s.
  return {{"robust_stability", "1"}, {"tracking", "1"},         {"fidelity_nominal", "s^-1/2"},
          {"fidelity_worst", "s^-1/2"}, {"fidelity_worst_K", "N/m"}, {"violation", "1"}};
}

nlohmann::json BoundCheckJson(const BoundCheck& b) {
  return {{"environment", {{"max_ratio", b.env_max_ratio}, {"frequency", b.env_frequency}, {"K", b.env_K},
                           {"tau", b.env_tau}, {"violated_fraction", b.env_violated_fraction},
                           {"bounds", b.env_max_ratio <= 1.0}}},
          {"operator", {{"max_ratio", b.hop_max_ratio}, {"frequency", b.hop_frequency}, {"K", b.hop_K},
                        {"violated_fraction", b.hop_violated_fraction}, {"bounds", b.hop_max_ratio <= 1.0}}}};
}

nlohmann::json EvaluationJson(const Model& m, Architecture arch, const Gains& g) {
  nlohmann::json j = MeasuresJson(Evaluate(m, g));
  j["arch"] = ArchitectureName(arch);
  j["alpha"] = g.alpha;
  j["gains"] = {{"kp", g.kp}, {"kd", g.kd}, {"kf", g.kf}};
  j["units"] = "SI";
  j["bounds_check"] = BoundCheckJson(CheckUncertaintyBounds(m, g));
  RequireFiniteJson(j, "teleop evaluate");
  return j;
}

}  // namespace rtw::teleop
