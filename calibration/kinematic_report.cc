// report.json of rtwin calibrate kinematics (docs/calibration.md).
#include <cmath>
#include <string>
#include <vector>

#include <ceres/types.h>

#include "rtwin/calibration/kinematic_calibration.h"

namespace rtw::calibration {

nlohmann::json KinematicReportJson(const KinematicCalibrationResult& r,
                                   const std::string& data_path) {
  using nlohmann::json;
  const auto num = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  const auto arr = [&](const std::vector<double>& v) {
    if (v.size() == 1) return num(v[0]);
    json a = json::array();
    for (double x : v) a.push_back(num(x));
    return a;
  };
  const auto errors = [&](const ErrorStats& e, bool rms) {
    json j;
    j["position"] = rms ? e.rms_position : e.max_position;
    j["orientation"] = r.has_orientation ? num(rms ? e.rms_orientation : e.max_orientation)
                                         : json(nullptr);
    return j;
  };
  json j;
  j["command"] = "rtwin calibrate kinematics";
  j["data"] = data_path;
  // Per field (docs/formats.md, "Units"); a parameter's value, sigma and
  // nominal share its unit (ParameterUnit), but for the rotation quaternion.
  json units = {{"rms_*.position", "m"},
                {"rms_*.orientation", "rad"},
                {"max_*.position", "m"},
                {"max_*.orientation", "rad"},
                {"heldout.*.position", "m"},
                {"heldout.*.orientation", "rad"},
                {"samples.total", "count"},
                {"samples.tracked", "count"},
                {"samples.fit", "count"},
                {"samples.heldout", "count"},
                {"samples.unusable_lines", "line number in the data file"},
                {"samples.outlier_lines", "line number in the data file"},
                {"noise.sigma_position", "m"},
                {"noise.sigma_orientation", "rad"},
                {"condition_number", "1"},
                {"variance_factor", "1"},
                {"solver.seconds", "s"}};
  for (const ParameterEstimate& e : r.parameters) {
    if (e.name == "registration.rotation") {
      units["parameters.registration.rotation.value"] = "1";
      units["parameters.registration.rotation.nominal"] = "1";
      units["parameters.registration.rotation.sigma"] = "rad";
    } else {
      units["parameters." + e.name + ".*"] = ParameterUnit(e.name);
    }
  }
  j["units"] = units;
  AddFitStatusJson(r.fit, &j);
  // A reason's value is the estimate of its first parameter, in its unit.
  for (json& reason : j["reasons"]) {
    const json& names = reason["parameters"];
    if (reason["value"].is_null() || names.empty()) continue;
    const std::string name = names[0].get<std::string>();
    if (TangentIndex(name) >= 0) reason["units"] = {{"value", ParameterUnit(name)}};
  }
  j["samples"] = {{"total", r.samples_total},
                  {"tracked", r.samples_tracked},
                  {"fit", r.samples_fit},
                  {"heldout", r.samples_heldout},
                  {"unusable_lines", r.unusable_lines},
                  {"outlier_lines", r.outlier_lines}};
  j["noise"] = {{"sigma_position", r.sigma_position},
                {"sigma_orientation", r.sigma_orientation},
                {"source", r.noise_from_recording ? "recording" : "option"},
                {"orientation_tracked", r.has_orientation}};
  json params = json::object();
  for (const ParameterEstimate& e : r.parameters) {
    json p;
    p["value"] = arr(e.value);
    p["sigma"] = arr(e.sigma);
    p["nominal"] = arr(e.nominal);
    p["identifiable"] = e.identifiable;
    // registration.rotation is reported as one; its reasons name the
    // tangent directions.
    std::string unusable = e.name;
    if (e.name == "registration.rotation") {
      for (const char* t : {"registration.rx", "registration.ry", "registration.rz"}) {
        if (r.fit.Unusable(t)) unusable = t;
      }
    }
    p["status"] = ParameterStatusName(r.fit, unusable, e.identifiable, e.user_frozen);
    params[e.name] = p;
  }
  j["parameters"] = params;
  j["rms_before"] = errors(r.fit_before, true);
  j["max_before"] = errors(r.fit_before, false);
  j["rms_after"] = errors(r.fit_after, true);
  j["max_after"] = errors(r.fit_after, false);
  j["heldout"] = {{"samples", r.heldout_after.samples},
                  {"rms_before", errors(r.heldout_before, true)},
                  {"max_before", errors(r.heldout_before, false)},
                  {"rms_after", errors(r.heldout_after, true)},
                  {"max_after", errors(r.heldout_after, false)}};
  j["condition_number"] = num(r.identifiability.condition_number);
  std::vector<std::string> names;
  for (const TangentParameter& t : TangentParameters()) names.push_back(t.name);
  j["identifiability"] = IdentifiabilityToJson(r.identifiability, names);
  j["identifiability_at_solution"] = IdentifiabilityToJson(r.identifiability_solution, names);
  j["variance_factor"] = r.variance_factor;
  j["solver"] = {{"iterations", r.iterations},
                 {"seconds", r.solve_seconds},
                 {"termination", ceres::TerminationTypeToString(r.termination)},
                 {"converged", r.termination == ceres::CONVERGENCE}};
  return j;
}

}  // namespace rtw::calibration
