#include "rtwin/calibration/synthetic_recording.h"

#include <cmath>
#include <fstream>
#include <random>
#include <stdexcept>

#include <Eigen/LU>
#include <fmt/format.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/json_file.h"
#include "rtwin/src/base/text.h"

#include "rtwin/calibration/kinematic_calibration.h"
#include "rtwin/src/workspace_sampling.h"

namespace rtw::calibration {
namespace {

double Quantize(double x, double step) { return step > 0 ? step * std::round(x / step) : x; }

Eigen::Matrix3d ExpRotation(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

// Draws of a distribution into a vector, in a fixed order. The arguments of
// one constructor call are evaluated in an order the compiler picks (GCC: last
// first, clang: first first), so `Vector3d(n(rng), n(rng), n(rng))` made a
// different recording under each. The order is the one GCC used, which keeps
// the recordings made so far.
template <int N, typename Distribution>
Eigen::Matrix<double, N, 1> DrawLastFirst(Distribution& d, std::mt19937_64& rng) {
  Eigen::Matrix<double, N, 1> v;
  for (int k = N - 1; k >= 0; --k) v[k] = d(rng);
  return v;
}

Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  return DrawLastFirst<3>(n, rng).normalized();
}

}  // namespace

std::map<std::string, double> DefaultPerturbation() {
  std::map<std::string, double> s;
  for (const TangentParameter& t : TangentParameters()) s[t.name] = 0;
  for (const char* n : {"d1", "d2", "d3", "d4"}) s[n] = 1e-3;
  for (const char* p : {"A", "U"}) {
    for (int i = 1; i <= 3; ++i) {
      for (const char* a : {"x", "y", "z"}) s[fmt::format("{}{}.{}", p, i, a)] = 1e-3;
    }
  }
  s["U1.y"] = 0;  // gauge: the base rotation about z_B
  for (const char* a : {"x", "y", "z"}) s[std::string("fulcrum.") + a] = 2e-3;
  for (int i = 1; i <= 3; ++i) s[fmt::format("offset.leg{}", i)] = 1e-3;
  s["offset.gross_rotation"] = 0.01;
  s["offset.motor1"] = 0.02;  // motors 2 and 3: gauge
  for (const char* r : {"yaw", "roll"}) {
    for (int k = 1; k <= 3; ++k) {
      s[fmt::format("coupling.{}.motor{}", r, k)] = k == 3 ? 0.002 : 0.005;
    }
  }
  s["tool.x"] = s["tool.y"] = 1e-3;
  s["tool.z"] = 2e-3;
  s["tool.rx"] = s["tool.ry"] = s["tool.rz"] = 0.02;
  return s;
}

std::map<std::string, double> LoadPerturbation(const std::string& path) {
  const nlohmann::json j = ReadJsonFile(path, "perturbation");
  if (!j.is_object()) {
    throw std::invalid_argument(path + ": expected a JSON object {\"name\": sigma, ...}");
  }
  std::map<std::string, double> s = DefaultPerturbation();
  for (const auto& [key, value] : j.items()) {
    if (key == "comment") {
      JsonString(value, path, key);
      continue;
    }
    // At most 1 (m, rad, or a coupling ratio): a sigma of 1e300 made the
    // perturbed twin's poses NaN and was written as a "recording".
    if (!value.is_number() || !std::isfinite(value.get<double>()) || value.get<double>() < 0 ||
        value.get<double>() > 1) {
      throw std::invalid_argument(
          fmt::format("{}: key '{}': expected a sigma >= 0 and at most 1 (SI units: m, rad), got {}", path,
                      Clip(key), JsonPreview(value)));
    }
    std::vector<int> cols;
    try {
      cols = MatchParameters(key);
    } catch (const std::invalid_argument&) {
      throw std::invalid_argument(
          fmt::format("{}: key '{}' matches no calibration parameter", path, Clip(key)));
    }
    for (int c : cols) s[TangentParameters()[c].name] = value.get<double>();
  }
  return s;
}

KinematicParameters NormalizeGauge(const KinematicParameters& p,
                                   const KinematicParameters& nominal) {
  KinematicParameters q = p;
  // Base rotation about z_B: U1 back to its nominal azimuth.
  const Eigen::Vector3d& U1 = p.geometry.p_BoU_B[0];
  const Eigen::Vector3d& U1n = nominal.geometry.p_BoU_B[0];
  const double alpha = std::atan2(U1.y(), U1.x()) - std::atan2(U1n.y(), U1n.x());
  const Eigen::Matrix3d Rz = RotZ(-alpha);
  for (int i = 0; i < 3; ++i) q.geometry.p_BoU_B[i] = Rz * p.geometry.p_BoU_B[i];
  q.geometry.X_BF.p = Rz * p.geometry.X_BF.p;
  q.X_XB = p.X_XB * Pose<double>::Make(Rz.transpose(), Eigen::Vector3d::Zero());
  // Motor offsets: only the yaw offset is observable; carry it by motor 1
  // and move the resulting roll difference into the marker.
  const Eigen::Vector3d o(p.motor_offset[0], p.motor_offset[1], p.motor_offset[2]);
  const double yaw = p.coupling.row(0).dot(o);
  const double roll = p.coupling.row(1).dot(o);
  const double o1 = yaw / p.coupling(0, 0);
  const double delta = roll - p.coupling(1, 0) * o1;
  q.motor_offset = {o1, 0.0, 0.0};
  const Pose<double> X_rot = Pose<double>::Make(RotZ(-delta), Eigen::Vector3d::Zero());
  q.X_EM = X_rot * p.X_EM;
  return q;
}

SynthResult SynthesizeRecording(const SynthOptions& o) {
  if (o.samples < 12 || o.samples > 1000000) {
    throw OptionError("samples", fmt::format("must be in [12, 1000000] (got {})", o.samples));
  }
  if (!(o.sigma_position >= 0) || !(o.sigma_orientation >= 0)) {
    throw std::invalid_argument("synth-recording: tracker noise must be >= 0");
  }
  SynthResult res;
  res.perturbation = o.perturbation.empty() ? DefaultPerturbation() : o.perturbation;
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> normal(0, 1);
  std::uniform_real_distribution<double> uniform(0, 1);

  // Truth: perturbed nominal, random tracker placement.
  ParameterBlocks b = ToBlocks(o.nominal);
  for (const TangentParameter& t : TangentParameters()) {
    if (t.block == kRegistrationP || t.block == kRegistrationQ) continue;
    const auto it = res.perturbation.find(t.name);
    const double sigma = it == res.perturbation.end() ? 0.0 : it->second;
    b.block(t.block)[t.index] += sigma * normal(rng);
  }
  const Eigen::Vector4d wxyz = DrawLastFirst<4>(normal, rng);
  Eigen::Quaterniond q(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
  q.normalize();
  b.registration_q = {q.x(), q.y(), q.z(), q.w()};
  for (int k = 0; k < 3; ++k) b.registration_p[k] = uniform(rng) - 0.5;
  b.registration_p[2] += 1.0;
  const KinematicParameters raw = FromBlocks(b, o.nominal);
  res.truth = NormalizeGauge(raw, o.nominal);

  // The full true coupling: calibrated rows over the nominal grip row.
  Eigen::Matrix3d C = o.coupling;
  C.topRows<2>() = raw.coupling;
  const Eigen::Matrix3d C_inv = C.inverse();

  Recording& rec = res.recording;
  rec.source = "synthetic";
  rec.leg_units = o.leg_units;
  rec.leg_m_per_count = o.leg_m_per_count;
  for (int i = 0; i < 3; ++i) rec.leg_zero_m[i] = o.nominal.geometry.stroke[i].lo;
  rec.has_orientation = o.orientation;
  rec.sigma_position = std::max(o.sigma_position, 1e-9);
  rec.sigma_orientation = std::max(o.sigma_orientation, 1e-9);
  const double leg_step = o.leg_units == LegUnits::kCounts ? o.leg_m_per_count : 0.0;

  IkOptions ik_options;
  while (static_cast<int>(rec.samples.size()) < o.samples) {
    // A pose of the working region, reached with the true robot by IK.
    const Configuration c = SampleConfiguration(o.nominal.geometry, rng);
    const IkSolution<double> ik = SolveIk(raw.geometry, c.fk.X_FE, ik_options);
    if (ik.status != Status::kOk) continue;
    const double random_grip = 0.012 * uniform(rng);
    const double grip = o.fixed_grip.value_or(random_grip);
    const Eigen::Vector3d motors = C_inv * Eigen::Vector3d(ik.q.m5, ik.q.m6, grip);
    RecordingSample s;
    s.t = 0.5 * static_cast<double>(rec.samples.size());
    for (int i = 0; i < 3; ++i) {
      const double reading = ik.q.l[i] - raw.leg_offset[i];
      s.leg[i] = rec.leg_zero_m[i] + Quantize(reading - rec.leg_zero_m[i], leg_step);
    }
    s.gross_rotation = Quantize(ik.q.t[5] - raw.gross_rotation_offset, o.gross_rad_per_count);
    for (int k = 0; k < 3; ++k) {
      s.motor[k] = Quantize(motors[k] - raw.motor_offset[k], o.motor_rad_per_count);
    }
    // The tracker sees the true pose (unquantised joints).
    const Pose<double> X_BE = raw.geometry.X_BF * c.fk.X_FE;
    Pose<double> X_XM = raw.X_XB * X_BE * raw.X_EM;
    const Eigen::Vector3d dp = DrawLastFirst<3>(normal, rng);
    const Eigen::Vector3d dr = DrawLastFirst<3>(normal, rng);
    X_XM.p += o.sigma_position * dp;
    X_XM.R = X_XM.R * ExpRotation(o.sigma_orientation * dr);
    s.X_XM = X_XM;
    rec.samples.push_back(s);
  }

  // Check: the gauge-normalised truth predicts what the raw truth does.
  {
    std::array<double, 3> w1{0, 0, 0}, w2{0, 0, 0};
    for (std::size_t k = 0; k < rec.samples.size(); k += 7) {
      Pose<double> a, c;
      if (!PredictMarker(raw, rec.samples[k], &a, &w1) ||
          !PredictMarker(res.truth, rec.samples[k], &c, &w2) || (a.p - c.p).norm() > 1e-9 ||
          RotationDistance(a.R, c.R) > 1e-9) {
        throw std::logic_error("synth-recording: gauge normalisation changed a prediction");
      }
    }
  }

  // Outliers: gross tracker errors of 5-20 mm and 2-10 deg.
  const int n = static_cast<int>(rec.samples.size());
  int n_out = static_cast<int>(std::round(o.outlier_fraction * n));
  if (o.outlier_fraction > 0 && n >= 50) n_out = std::max(n_out, 1);
  std::vector<int> order(n);
  for (int k = 0; k < n; ++k) order[k] = k;
  std::shuffle(order.begin(), order.end(), rng);
  for (int k = 0; k < n_out; ++k) {
    Pose<double>& X = *rec.samples[order[k]].X_XM;
    // Direction first, then size: the order GCC evaluated `size * direction`
    // in (see DrawLastFirst).
    const Eigen::Vector3d dp = RandomUnit(rng);
    X.p += (0.005 + 0.015 * uniform(rng)) * dp;
    if (o.orientation) {
      const Eigen::Vector3d axis = RandomUnit(rng);
      X.R = X.R * ExpRotation((2.0 + 8.0 * uniform(rng)) * kPi / 180 * axis);
    }
    res.outlier_samples.push_back(order[k]);
  }
  std::sort(res.outlier_samples.begin(), res.outlier_samples.end());
  // The file lines the samples will have (RecordingCsv), so that reports on
  // the in-memory recording name the same lines as on the written file.
  std::vector<int> lines;
  RecordingCsv(rec, &lines);
  for (int k = 0; k < n; ++k) rec.samples[k].line = lines[k];
  return res;
}

std::map<std::string, std::vector<double>> ReportedValues(const KinematicParameters& p) {
  std::map<std::string, std::vector<double>> out;
  const ParameterBlocks b = ToBlocks(p);
  for (const TangentParameter& t : TangentParameters()) {
    if (t.block == kRegistrationQ) continue;
    out[t.name] = {b.block(t.block)[t.index]};
  }
  Eigen::Quaterniond q(p.X_XB.R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  out["registration.rotation"] = {q.w(), q.x(), q.y(), q.z()};
  return out;
}

nlohmann::json TruthJson(const SynthResult& r, const SynthOptions& o) {
  using nlohmann::json;
  json j;
  j["command"] = "rtwin synth-recording";
  j["seed"] = o.seed;
  j["samples"] = r.recording.samples.size();
  // Per field (docs/formats.md, "Units"); parameters by name (ParameterUnit).
  json units = {{"noise.sigma_position", "m"},
                {"noise.sigma_orientation", "rad"},
                {"outlier_times", "s"},
                {"outlier_lines", "line number in recording.csv"}};
  for (const auto& [name, v] : ReportedValues(r.truth)) units["parameters." + name] = ParameterUnit(name);
  for (const auto& [name, sigma] : r.perturbation) {
    units["perturbation_sigma." + name] = ParameterUnit(name);
  }
  j["units"] = units;
  j["noise"] = {{"sigma_position", o.sigma_position},
                {"sigma_orientation", o.sigma_orientation},
                {"orientation_tracked", o.orientation},
                {"leg_m_per_count", o.leg_units == LegUnits::kCounts ? o.leg_m_per_count : 0.0},
                {"motor_rad_per_count", o.motor_rad_per_count},
                {"gross_rad_per_count", o.gross_rad_per_count}};
  json times = json::array();
  for (int k : r.outlier_samples) times.push_back(r.recording.samples[k].t);
  j["outlier_samples"] = r.outlier_samples;
  j["outlier_times"] = times;
  json params = json::object();
  for (const auto& [name, v] : ReportedValues(r.truth)) {
    params[name] = v.size() == 1 ? json(v[0]) : json(v);
  }
  j["parameters"] = params;
  j["perturbation_sigma"] = r.perturbation;
  j["gauge"] =
      "Truth in the calibration's conventions: base rotation about z_B fixed by U1.y at its "
      "nominal azimuth; offset.motor2 = offset.motor3 = 0 with the roll part of the motor "
      "offsets carried by the tool marker (docs/calibration.md).";
  return j;
}

}  // namespace rtw::calibration
