#include "rtwin/teleop/model.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <set>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/json_file.h"
#include "rtwin/teleop/design_scale.h"

namespace rtw::teleop {

using control::Polynomial;
using control::StateSpace;
using control::TransferFunction;

std::complex<double> Weight::operator()(std::complex<double> s) const {
  std::complex<double> v = gain;
  for (const auto& f : factors) v *= f(s);
  return v;
}

int Weight::NumeratorDegree() const {
  int d = 0;
  for (const auto& f : factors) d += f.num().degree();
  return d;
}

int Weight::DenominatorDegree() const {
  int d = 0;
  for (const auto& f : factors) d += f.den().degree();
  return d;
}

StateSpace Weight::ToStateSpace() const {
  if (!IsProper()) throw std::invalid_argument("Weight: improper");
  // Pair the factors so that each block is proper: improper ones are
  // absorbed by multiplying with strictly proper neighbours.
  std::vector<TransferFunction> blocks;
  TransferFunction pending = TransferFunction::Constant(gain);
  for (const auto& f : factors) {
    pending = pending * f;
    if (pending.IsProper()) {
      blocks.push_back(pending);
      pending = TransferFunction::Constant(1.0);
    }
  }
  StateSpace ss = StateSpace::Gain(Eigen::MatrixXd::Constant(1, 1, 1.0));
  for (const auto& bl : blocks) ss = control::Series(ss, bl.ToStateSpace());
  if (pending.num().degree() > 0 || pending.den().degree() > 0) {
    ss = control::Series(ss, pending.ToStateSpace());
  } else {
    ss = control::Scale(ss, pending.num()[0] / pending.den()[0]);
  }
  return ss;
}

Weight Weight::Inverse() const {
  Weight w;
  w.gain = 1.0 / gain;
  for (const auto& f : factors) w.factors.push_back(TransferFunction(f.den(), f.num()));
  return w;
}

namespace {

TransferFunction Lead(double z, double p) {  // (s/z + 1) / (s/p + 1)
  return TransferFunction(Polynomial::Linear(1.0, 1.0 / z), Polynomial::Linear(1.0, 1.0 / p));
}

void AddPower(Weight* w, const TransferFunction& f, int k) {
  for (int i = 0; i < k; ++i) w->factors.push_back(f);
}

// ---- JSON reading with field paths (on the base readers) ------------------
// The bounds of a weight in a model file: factors listed, and its order.
constexpr int kMaxWeightFactors = 64;
constexpr int kMaxWeightOrder = 64;
// Largest magnitude of a weight's coefficient (and the smallest of a leading one).
constexpr double kMaxCoefficient = 1e30;
// The frequencies a weight's poles and non-zero zeros may have (rad/s), and
// the band and bound of its magnitude: the defaults' roots lie within 19-300
// rad/s and their gains within 1e-3-1e3. Beyond them the design's
// realisation is singular to working precision (a pole at 1e-30 rad/s or
// 1e30 rad/s, or a gain of 1e300, made its Lyapunov solve fail).
constexpr double kMinRootFrequency = 1e-4;
constexpr double kMaxRootFrequency = 1e8;
constexpr double kMaxWeightMagnitude = 1e12;

// Fields are named as in every rtwin file: "weights.Ws.factors[0].den".
struct Reader {
  std::string source;
  [[noreturn]] void Fail(const std::string& field, const std::string& why) const {
    JsonFieldError(source, field, why);
  }
  void CheckKeys(const nlohmann::json& j, const std::string& path,
                 const std::set<std::string>& keys) const {
    JsonObject(j, source, path.empty() ? "(top level)" : path);
    JsonRejectUnknown(j, keys, source, path);
  }
  // A finite number; `positive`: > 0, else >= 0.
  void Number(const nlohmann::json& j, const std::string& path, const char* key, double* out,
              bool positive = true) const {
    if (!j.contains(key)) return;
    const std::string p = JsonFieldPath(path, key);
    const double d = JsonNumber(j.at(key), source, p);
    if (positive ? !(d > 0.0) : !(d >= 0.0)) Fail(p, positive ? "must be > 0" : "must be >= 0");
    *out = d;
  }
  std::vector<double> Coeffs(const nlohmann::json& j, const std::string& p) const {
    if (!j.is_array() || j.empty()) Fail(p, "must be a non-empty array of numbers (descending powers of s)");
    if (j.size() > static_cast<size_t>(kMaxWeightOrder) + 1) {
      Fail(p, fmt::format("at most {} coefficients, degree {} (got {})", kMaxWeightOrder + 1, kMaxWeightOrder,
                          j.size()));
    }
    std::vector<double> c;
    for (size_t i = 0; i < j.size(); ++i) {
      const std::string field = p + "[" + std::to_string(i) + "]";
      c.push_back(JsonNumber(j[i], source, field));
      // Bounded so that the weight's realisation stays finite (a 1e308
      // coefficient overflowed it: "StateSpace: B is not finite").
      if (std::abs(c.back()) > kMaxCoefficient) {
        Fail(field, fmt::format("must be in [-{:g}, {:g}] (got {:g})", kMaxCoefficient, kMaxCoefficient, c.back()));
      }
    }
    for (size_t i = 0; i < c.size(); ++i) {
      if (c[i] == 0.0) continue;
      if (std::abs(c[i]) < 1 / kMaxCoefficient) {
        Fail(p + "[" + std::to_string(i) + "]",
             fmt::format("the leading non-zero coefficient must be at least {:g} in magnitude (got {:g})",
                         1 / kMaxCoefficient, c[i]));
      }
      break;
    }
    bool nonzero = false;
    for (double v : c) nonzero = nonzero || v != 0.0;
    if (!nonzero) Fail(p, "is the zero polynomial");
    return c;
  }
  Weight ReadWeight(const nlohmann::json& j, const std::string& path) const {
    CheckKeys(j, path, {"gain", "factors"});
    Weight w;
    if (j.contains("gain")) {
      w.gain = JsonNumber(j["gain"], source, path + ".gain");
      if (w.gain == 0.0) Fail(path + ".gain", "must be non-zero");
    }
    const nlohmann::json& factors = JsonMember(j, "factors", source, path);
    if (!factors.is_array()) Fail(path + ".factors", "expected an array, got " + JsonPreview(factors));
    // Bounded so that a file cannot make the design's state space (one state
    // per order of every weight) grow without limit; the defaults' largest
    // weight, b, has 17 factors of order 18 in all.
    if (factors.size() > static_cast<size_t>(kMaxWeightFactors)) {
      Fail(path + ".factors", fmt::format("at most {} factors (got {})", kMaxWeightFactors, factors.size()));
    }
    int order = 0;
    for (size_t i = 0; i < factors.size(); ++i) {
      const auto& f = factors[i];
      const std::string fp = path + ".factors[" + std::to_string(i) + "]";
      CheckKeys(f, fp, {"num", "den", "power"});
      const int power = f.contains("power") ? static_cast<int>(JsonInteger(f["power"], source, fp + ".power", 1, 32)) : 1;
      const TransferFunction tf(Polynomial::FromDescending(Coeffs(JsonMember(f, "num", source, fp), fp + ".num")),
                                Polynomial::FromDescending(Coeffs(JsonMember(f, "den", source, fp), fp + ".den")));
      order += power * std::max(tf.num().degree(), tf.den().degree());
      if (order > kMaxWeightOrder) {
        Fail(fp, fmt::format("the weight's order (sum of power x degree of its factors) must be at most {} (got {} "
                             "with this factor)", kMaxWeightOrder, order));
      }
      if (!tf.IsStable()) Fail(fp + ".den", "has a pole in the closed right half-plane (weights must be stable)");
      CheckRoots(tf.Poles(), fp + ".den", "pole", false);
      CheckRoots(tf.Zeros(), fp + ".num", "zero", true);
      AddPower(&w, tf, power);
    }
    if (!w.IsProper()) {
      Fail(path, "improper weight (numerator degree " + std::to_string(w.NumeratorDegree()) +
                     " > denominator degree " + std::to_string(w.DenominatorDegree()) + ")");
    }
    // The magnitude over the band of the roots, 5 points a decade: its peak
    // within [1/kMaxWeightMagnitude, kMaxWeightMagnitude].
    double peak = 0.0;
    for (double lg = std::log10(kMinRootFrequency); lg <= std::log10(kMaxRootFrequency) + 1e-9; lg += 0.2) {
      peak = std::max(peak, std::abs(w(std::complex<double>(0.0, std::pow(10.0, lg)))));
    }
    if (!(peak <= kMaxWeightMagnitude && peak >= 1 / kMaxWeightMagnitude)) {
      Fail(path, fmt::format("the peak of |W(jw)| over [{:g}, {:g}] rad/s must be in [{:g}, {:g}] (got {:.3g}; "
                             "scale its gain or coefficients)",
                             kMinRootFrequency, kMaxRootFrequency, 1 / kMaxWeightMagnitude, kMaxWeightMagnitude,
                             peak));
    }
    return w;
  }
  // Poles (and non-zero zeros; `zero_ok`: a zero at s = 0 is a weight's
  // differentiator) within [kMinRootFrequency, kMaxRootFrequency] rad/s.
  void CheckRoots(const Eigen::VectorXcd& roots, const std::string& p, const char* what, bool zero_ok) const {
    for (const auto& z : roots) {
      const double f = std::abs(z);
      if (zero_ok && f == 0.0) continue;
      if (!(f >= kMinRootFrequency && f <= kMaxRootFrequency)) {
        Fail(p, fmt::format("has a {} at {:.3g} rad/s; a weight's {}s must lie within [{:g}, {:g}] rad/s{}", what, f,
                            what, kMinRootFrequency, kMaxRootFrequency, zero_ok ? " (or at s = 0)" : ""));
      }
    }
  }
};

}  // namespace

Model PhantomModel() {
  Model m;
  m.name = "Phantom 1.5, vertical axis (thesis 4.5)";
  // SI: kg, N s/m, N/m (the thesis's 9.641e-5 N s^2/mm, 0.002665 N s/mm,
  // 0.0322 N/mm; each divides by 1e3 back to those exactly).
  m.master = {0.09641, 2.665, 32.2, 0.0};
  m.slave = {0.09641, 2.665, 32.2, 0.5};
  m.env_nominal = {350.0, 0.05};   // 0.35 N/mm
  m.hop_nominal = {1510.0, 0.0219};  // 1.51 N/mm
  const double w40 = 2.0 * std::numbers::pi * 40.0;
  m.Ws.factors = {TransferFunction(Polynomial::Constant(1.0), Polynomial::Linear(1.0, 1.0 / w40))};
  m.Delta.gain = std::pow(10.0, 3.8 / 20.0);
  AddPower(&m.Delta, Lead(19.0, 80.0), 2);
  AddPower(&m.Delta, Lead(125.0, 75.0), 3);
  m.Wuh.gain = std::pow(10.0, 15.3 / 20.0);
  m.Wuh.factors = {TransferFunction(Polynomial::Linear(1.0, 1.0 / 60.0),
                                    Polynomial::FromDescending({1.0 / 3600.0, 2.0 * 0.7 / 60.0, 1.0}))};
  // The weights are dimensionless: b's factor is a ratio of two polynomials
  // of the thesis's N/mm scale, the same function in SI.
  m.b.factors = {TransferFunction(Polynomial::FromDescending({9.64e-5, 3.66e-3, 0.032}),
                                  Polynomial::FromDescending({9.64e-5, 3.66e-3, 0.232}))};
  AddPower(&m.b, Lead(70.0, 100.0), 8);
  AddPower(&m.b, Lead(138.0, 100.0), 8);
  return m;
}

namespace core {
namespace {
// Applies `per_length` to every quantity of force per length (stiffness,
// damping, mass: N/m, N s/m, kg) and `length` to lengths and accelerations.
template <typename F, typename G>
Model Rescale(Model m, F&& per_length, G&& length) {
  for (Axis* a : {&m.master, &m.slave}) {
    a->M = per_length(a->M);
    a->B = per_length(a->B);
    a->K = per_length(a->K);
    a->Dx = per_length(a->Dx);
  }
  m.env_nominal.K = per_length(m.env_nominal.K);
  m.hop_nominal.K = per_length(m.hop_nominal.K);
  for (double* k : {&m.fid_K_min, &m.fid_K_max, &m.env_K_check_min, &m.env_K_check_max, &m.hop_K_min, &m.hop_K_max,
                    &m.kp_min, &m.kp_max, &m.kd_min, &m.kd_max}) {
    *k = per_length(*k);
  }
  m.kalman.d_pos = length(m.kalman.d_pos);
  m.kalman.rho = length(m.kalman.rho);
  m.kalman.d_acc = length(m.kalman.d_acc);
  return m;
}
}  // namespace

Model ToCore(const Model& si) { return Rescale(si, PerLengthToCore, LengthToCore); }
Model FromCore(const Model& c) { return Rescale(c, PerLengthFromCore, LengthFromCore); }

}  // namespace core

namespace {

// The physical ranges of a model's fields, SI (docs/formats.md): a device of
// grams to 100 kg, stiffness up to bone-on-steel contact, times from 10 us
// to 10 s. Values outside them are no teleoperator the design tools or the
// Kalman filter can work on (a 1e-300 s sample time overflows its
// discretisation): refused, naming the field, before any work.
void CheckModelRanges(const Model& m, const std::string& source, bool thesis_units) {
  auto in = [&](double v, double lo, double hi, bool lo_open, const std::string& field, const char* unit) {
    const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
    if (!ok) {
      JsonFieldError(source, field,
                     fmt::format("must be in {}{:g}, {:g}] {} (got {:g}{})", lo_open ? "(" : "[", lo, hi, unit, v,
                                 thesis_units ? " after conversion to SI" : ""));
    }
  };
  for (const auto& [name, a] : {std::pair<const char*, const Axis*>{"master", &m.master}, {"slave", &m.slave}}) {
    const std::string p = name;
    in(a->M, 1e-6, 100.0, false, p + ".M", "kg");
    in(a->B, 0.0, 1e5, false, p + ".B", "N s/m");
    in(a->K, 0.0, 1e7, false, p + ".K", "N/m");
    in(a->Dx, 0.0, 1e5, false, p + ".Dx", "N s/m");
  }
  in(m.env_nominal.K, 0.0, 1e9, true, "environment.nominal.K", "N/m");
  in(m.env_nominal.tau, 0.0, 10.0, false, "environment.nominal.tau", "s");
  in(m.fid_K_min, 0.0, 1e9, true, "environment.fidelity_set.K_min", "N/m");
  in(m.fid_K_max, 0.0, 1e9, true, "environment.fidelity_set.K_max", "N/m");
  in(m.fid_tau, 0.0, 10.0, false, "environment.fidelity_set.tau", "s");
  in(m.env_tau_max, 0.0, 10.0, false, "environment.stability_set.tau_max", "s");
  in(m.env_K_check_min, 0.0, 1e12, true, "environment.stability_set.K_check_min", "N/m");
  in(m.env_K_check_max, 0.0, 1e12, true, "environment.stability_set.K_check_max", "N/m");
  in(m.hop_nominal.K, 0.0, 1e7, true, "operator.nominal.K", "N/m");
  in(m.hop_nominal.tau, 0.0, 10.0, false, "operator.nominal.tau", "s");
  in(m.hop_K_min, 0.0, 1e7, true, "operator.stability_set.K_min", "N/m");
  in(m.hop_K_max, 0.0, 1e7, true, "operator.stability_set.K_max", "N/m");
  const KalmanParameters& k = m.kalman;
  in(k.T, 1e-5, 0.1, false, "kalman.T", "s");
  in(k.lambda_env_hz, 0.0, 1e5, true, "kalman.lambda_env_hz", "Hz");
  in(k.lambda_hop_hz, 0.0, 1e5, true, "kalman.lambda_hop_hz", "Hz");
  in(k.lambda_acc_hz, 0.0, 1e5, true, "kalman.lambda_acc_hz", "Hz");
  in(k.sigma2_env, 0.0, 1e6, true, "kalman.sigma2_env", "N^2 s");
  in(k.sigma2_hop, 0.0, 1e6, true, "kalman.sigma2_hop", "N^2 s");
  in(k.d_pos, 0.0, 0.01, true, "kalman.d_pos", "m");
  in(k.rho, 0.0, 1e3, false, "kalman.rho", "m/s^2 sqrt(s)");
  in(k.d_acc, 0.0, 1e3, false, "kalman.d_acc", "m/s^2");
  in(k.d_F, 0.0, 10.0, true, "kalman.d_F", "N");
  in(m.force_sensor_delay, 0.0, 0.05, false, "force_sensor.delay", "s");
  in(m.kp_max, 0.0, 1e9, true, "design.kp_range[1]", "N/m");
  in(m.kd_max, 0.0, 1e7, true, "design.kd_range[1]", "N s/m");
  in(m.kf_max, 0.0, 1e3, true, "design.kf_range[1]", "");
}

}  // namespace

Model LoadModel(const std::string& path) {
  return ModelFromJson(ReadJsonFile(path, "teleop model"), path);
}

Model ModelFromJson(const nlohmann::json& j, const std::string& source) {
  Reader r{source};
  Model m = PhantomModel();
  r.CheckKeys(j, "", {"name", "units", "master", "slave", "environment", "operator", "weights", "kalman",
                      "force_sensor", "design"});
  if (j.contains("name")) {
    m.name = JsonString(j["name"], source, "name");
  }
  // "units": "SI", or the thesis's "N, mm, s" (also a file without "units",
  // the format's first version): such a file is read onto the Phantom model
  // on the thesis's scale (design_scale.h, the same numbers as its N/mm
  // file) and converted to SI at the end.
  bool thesis_units = true;
  if (j.contains("units")) {
    const auto& u = j["units"];
    if (!u.is_string() || (u.get<std::string>() != "SI" && u.get<std::string>() != "N, mm, s")) {
      r.Fail("units", "must be \"SI\" or \"N, mm, s\" (the thesis's units, converted to SI on load)");
    }
    thesis_units = u.get<std::string>() == "N, mm, s";
  }
  if (thesis_units) m = core::ToCore(m);
  auto axis = [&](const char* key, Axis* a, bool slave) {
    if (!j.contains(key)) return;
    const std::string p = key;
    if (slave) r.CheckKeys(j[key], p, {"M", "B", "K", "Dx"});
    else r.CheckKeys(j[key], p, {"M", "B", "K"});
    r.Number(j[key], p, "M", &a->M);
    r.Number(j[key], p, "B", &a->B, false);
    r.Number(j[key], p, "K", &a->K, false);
    if (slave) r.Number(j[key], p, "Dx", &a->Dx, false);
  };
  axis("master", &m.master, false);
  axis("slave", &m.slave, true);
  if (j.contains("environment")) {
    const auto& e = j["environment"];
    r.CheckKeys(e, "environment", {"nominal", "fidelity_set", "stability_set"});
    if (e.contains("nominal")) {
      r.CheckKeys(e["nominal"], "environment.nominal", {"K", "tau"});
      r.Number(e["nominal"], "environment.nominal", "K", &m.env_nominal.K);
      r.Number(e["nominal"], "environment.nominal", "tau", &m.env_nominal.tau, false);
    }
    if (e.contains("fidelity_set")) {
      const auto& f = e["fidelity_set"];
      r.CheckKeys(f, "environment.fidelity_set", {"K_min", "K_max", "tau", "samples"});
      r.Number(f, "environment.fidelity_set", "K_min", &m.fid_K_min);
      r.Number(f, "environment.fidelity_set", "K_max", &m.fid_K_max);
      r.Number(f, "environment.fidelity_set", "tau", &m.fid_tau, false);
      if (f.contains("samples")) {
        m.fid_samples = static_cast<int>(JsonInteger(f["samples"], source, "environment.fidelity_set.samples", 1, 1000));
      }
      if (m.fid_K_max < m.fid_K_min) r.Fail("environment.fidelity_set.K_max", "must be >= K_min");
    }
    if (e.contains("stability_set")) {
      const auto& f = e["stability_set"];
      r.CheckKeys(f, "environment.stability_set", {"tau_max", "K_check_min", "K_check_max"});
      r.Number(f, "environment.stability_set", "tau_max", &m.env_tau_max, false);
      r.Number(f, "environment.stability_set", "K_check_min", &m.env_K_check_min);
      r.Number(f, "environment.stability_set", "K_check_max", &m.env_K_check_max);
      if (m.env_K_check_max < m.env_K_check_min) r.Fail("environment.stability_set.K_check_max", "must be >= K_check_min");
    }
  }
  if (j.contains("operator")) {
    const auto& o = j["operator"];
    r.CheckKeys(o, "operator", {"nominal", "stability_set"});
    if (o.contains("nominal")) {
      r.CheckKeys(o["nominal"], "operator.nominal", {"K", "tau"});
      r.Number(o["nominal"], "operator.nominal", "K", &m.hop_nominal.K);
      r.Number(o["nominal"], "operator.nominal", "tau", &m.hop_nominal.tau, false);
    }
    if (o.contains("stability_set")) {
      r.CheckKeys(o["stability_set"], "operator.stability_set", {"K_min", "K_max"});
      r.Number(o["stability_set"], "operator.stability_set", "K_min", &m.hop_K_min);
      r.Number(o["stability_set"], "operator.stability_set", "K_max", &m.hop_K_max);
      if (m.hop_K_max < m.hop_K_min) r.Fail("operator.stability_set.K_max", "must be >= K_min");
    }
  }
  if (j.contains("weights")) {
    const auto& w = j["weights"];
    r.CheckKeys(w, "weights", {"Ws", "Delta", "Wuh", "b"});
    if (w.contains("Ws")) m.Ws = r.ReadWeight(w["Ws"], "weights.Ws");
    if (w.contains("Delta")) m.Delta = r.ReadWeight(w["Delta"], "weights.Delta");
    if (w.contains("Wuh")) m.Wuh = r.ReadWeight(w["Wuh"], "weights.Wuh");
    if (w.contains("b")) {
      m.b = r.ReadWeight(w["b"], "weights.b");
      if (m.b.NumeratorDegree() != m.b.DenominatorDegree()) {
        r.Fail("weights.b", "must be biproper (W_p = 1/b must be proper)");
      }
      for (size_t i = 0; i < m.b.factors.size(); ++i) {
        if (!TransferFunction(m.b.factors[i].den(), m.b.factors[i].num()).IsStable()) {
          r.Fail("weights.b", "has a zero in the closed right half-plane (W_p = 1/b must be stable)");
        }
      }
    }
  }
  if (j.contains("kalman")) {
    const auto& k = j["kalman"];
    const std::string p = "kalman";
    r.CheckKeys(k, p, {"T", "lambda_env_hz", "lambda_hop_hz", "sigma2_env", "sigma2_hop", "lambda_acc_hz", "d_pos", "rho", "d_acc", "d_F"});
    KalmanParameters& kp = m.kalman;
    r.Number(k, p, "T", &kp.T);
    r.Number(k, p, "lambda_env_hz", &kp.lambda_env_hz);
    r.Number(k, p, "lambda_hop_hz", &kp.lambda_hop_hz);
    r.Number(k, p, "sigma2_env", &kp.sigma2_env);
    r.Number(k, p, "sigma2_hop", &kp.sigma2_hop);
    r.Number(k, p, "lambda_acc_hz", &kp.lambda_acc_hz);
    r.Number(k, p, "d_pos", &kp.d_pos);
    r.Number(k, p, "rho", &kp.rho, false);
    r.Number(k, p, "d_acc", &kp.d_acc, false);
    r.Number(k, p, "d_F", &kp.d_F);
  }
  if (j.contains("force_sensor")) {
    // Seconds in both unit systems.
    const auto& f = j["force_sensor"];
    r.CheckKeys(f, "force_sensor", {"delay", "pade_order"});
    r.Number(f, "force_sensor", "delay", &m.force_sensor_delay, false);
    if (f.contains("pade_order")) {
      const double n = JsonNumber(f["pade_order"], source, "force_sensor.pade_order");
      if (!(n >= 1 && n <= 8) || n != std::floor(n)) r.Fail("force_sensor.pade_order", "must be an integer in [1, 8]");
      m.force_sensor_pade_order = static_cast<int>(n);
    }
  }
  if (j.contains("design")) {
    const auto& d = j["design"];
    r.CheckKeys(d, "design", {"kp_range", "kd_range", "kf_range"});
    auto range = [&](const char* key, double* lo, double* hi) {
      if (!d.contains(key)) return;
      const std::string p = std::string("design.") + key;
      const auto& v = d[key];
      if (!v.is_array() || v.size() != 2) r.Fail(p, "expected [min, max], got " + JsonPreview(v));
      const double a = JsonNumber(v[0], source, p + "[0]"), b = JsonNumber(v[1], source, p + "[1]");
      if (!(a > 0.0) || !(b > a)) r.Fail(p, "must satisfy 0 < min < max");
      *lo = a;
      *hi = b;
    };
    range("kp_range", &m.kp_min, &m.kp_max);
    range("kd_range", &m.kd_min, &m.kd_max);
    range("kf_range", &m.kf_min, &m.kf_max);
  }
  Model si = thesis_units ? core::FromCore(m) : m;
  CheckModelRanges(si, source, thesis_units);
  return si;
}

namespace {
nlohmann::json WeightJson(const Weight& w) {
  nlohmann::json f = nlohmann::json::array();
  for (const auto& tf : w.factors) {
    std::vector<double> n = tf.num().coefficients(), d = tf.den().coefficients();
    std::reverse(n.begin(), n.end());
    std::reverse(d.begin(), d.end());
    f.push_back({{"num", n}, {"den", d}});
  }
  return {{"gain", w.gain}, {"factors", f}};
}
}  // namespace

nlohmann::json ModelToJson(const Model& m) {
  const KalmanParameters& k = m.kalman;
  return {
      {"name", m.name},
      {"units", "SI"},
      {"master", {{"M", m.master.M}, {"B", m.master.B}, {"K", m.master.K}}},
      {"slave", {{"M", m.slave.M}, {"B", m.slave.B}, {"K", m.slave.K}, {"Dx", m.slave.Dx}}},
      {"environment",
       {{"nominal", {{"K", m.env_nominal.K}, {"tau", m.env_nominal.tau}}},
        {"fidelity_set", {{"K_min", m.fid_K_min}, {"K_max", m.fid_K_max}, {"tau", m.fid_tau}, {"samples", m.fid_samples}}},
        {"stability_set", {{"tau_max", m.env_tau_max}, {"K_check_min", m.env_K_check_min}, {"K_check_max", m.env_K_check_max}}}}},
      {"operator",
       {{"nominal", {{"K", m.hop_nominal.K}, {"tau", m.hop_nominal.tau}}},
        {"stability_set", {{"K_min", m.hop_K_min}, {"K_max", m.hop_K_max}}}}},
      {"weights", {{"Ws", WeightJson(m.Ws)}, {"Delta", WeightJson(m.Delta)}, {"Wuh", WeightJson(m.Wuh)}, {"b", WeightJson(m.b)}}},
      {"kalman", {{"T", k.T}, {"lambda_env_hz", k.lambda_env_hz}, {"lambda_hop_hz", k.lambda_hop_hz},
                  {"sigma2_env", k.sigma2_env}, {"sigma2_hop", k.sigma2_hop}, {"lambda_acc_hz", k.lambda_acc_hz},
                  {"d_pos", k.d_pos}, {"rho", k.rho}, {"d_acc", k.d_acc}, {"d_F", k.d_F}}},
      {"force_sensor", {{"delay", m.force_sensor_delay}, {"pade_order", m.force_sensor_pade_order}}},
      {"design", {{"kp_range", {m.kp_min, m.kp_max}}, {"kd_range", {m.kd_min, m.kd_max}}, {"kf_range", {m.kf_min, m.kf_max}}}}};
}

std::pair<Polynomial, Polynomial> PadeDelay(double delay, int order) {
  if (!(delay >= 0.0) || !std::isfinite(delay)) throw std::invalid_argument("PadeDelay: delay must be finite and >= 0");
  if (order < 1 || order > 8) throw std::invalid_argument("PadeDelay: order must be in [1, 8]");
  if (delay == 0.0) return {Polynomial::Constant(1.0), Polynomial::Constant(1.0)};
  // c_k = (2n - k)! n! / ((2n)! k! (n - k)!), by the ratio c_k / c_{k-1}.
  std::vector<double> num(order + 1), den(order + 1);
  double c = 1.0, tk = 1.0;
  for (int k = 0; k <= order; ++k) {
    if (k > 0) {
      c *= static_cast<double>(order - k + 1) / (static_cast<double>(k) * (2 * order - k + 1));
      tk *= delay;
    }
    den[k] = c * tk;
    num[k] = (k % 2 == 0 ? 1.0 : -1.0) * c * tk;
  }
  return {Polynomial(num), Polynomial(den)};
}

}  // namespace rtw::teleop
