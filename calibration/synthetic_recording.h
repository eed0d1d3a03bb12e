// Synthetic calibration recordings with known truth (rtwin synth-recording):
// the nominal twin's parameters perturbed by known amounts, poses reached by
// IK with the perturbed ("true") robot, encoder quantisation on the readings,
// tracker noise and a few gross outliers on the tracked marker poses.
//
// The truth is reported in the calibration's gauge conventions
// (docs/calibration.md): the base rotation about z_B is fixed by U1.y, and
// the wrist motor offsets 2 and 3 by zero (the roll part of their effect is
// carried by the tool marker). A perturbation outside these conventions is
// mapped onto an equivalent parameter set that predicts identical marker
// poses (checked to 1e-9 m).
#ifndef RTW_CALIBRATION_SYNTHETIC_RECORDING_H_
#define RTW_CALIBRATION_SYNTHETIC_RECORDING_H_

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "rtwin/calibration/kinematic_model.h"
#include "rtwin/calibration/recording.h"

namespace rtw::calibration {

struct SynthOptions {
  std::uint64_t seed = 1;
  int samples = 300;
  // Tracker noise, standard deviation per axis.
  double sigma_position = 2.5e-4;             // m
  double sigma_orientation = 0.25 * 3.14159265358979 / 180;  // rad
  double outlier_fraction = 0.02;  // of the samples (at least one from 50 on)
  bool orientation = true;         // the tracker reports orientation
  // Jaw opening of every pose (m); random in [0, 12 mm] when empty. A fixed
  // opening ties motor 3 to motors 1 and 2 (a deliberately poor design of
  // experiment: the coupling's motor-3 column becomes unidentifiable).
  std::optional<double> fixed_grip;
  LegUnits leg_units = LegUnits::kCounts;
  double leg_m_per_count = 0.002 / 2048;  // 2 mm lead, 2048 counts per turn
  double motor_rad_per_count = 2 * 3.14159265358979 / 4096;
  double gross_rad_per_count = 2 * 3.14159265358979 / 40960;
  // Standard deviation of each parameter's perturbation (SI), by tangent
  // name; DefaultPerturbation() when empty.
  std::map<std::string, double> perturbation;
  KinematicParameters nominal;   // the twin (NominalParameters)
  Eigen::Matrix3d coupling;      // the twin's full 3x3 wrist coupling
};

struct SynthResult {
  Recording recording;
  KinematicParameters truth;         // in the calibration's gauge
  std::vector<int> outlier_samples;  // indices into recording.samples
  std::map<std::string, double> perturbation;  // the sigmas used
};

// Default perturbation sigmas: lengths 1 mm (fulcrum 2 mm), leg offsets
// 1 mm, gross-rotation offset 0.01 rad, motor-1 offset 0.02 rad, coupling
// 0.005 (0.002 for the motor-3 column), tool marker 1-2 mm and 0.02 rad; the
// gauge-fixed U1.y, offset.motor2, offset.motor3 are not perturbed.
std::map<std::string, double> DefaultPerturbation();

// Reads a perturbation file: a JSON object {key: sigma} with keys as in
// --freeze (names or group prefixes, later keys win) and sigmas >= 0 in SI
// units, applied over DefaultPerturbation(). Throws std::invalid_argument
// naming the file and key.
std::map<std::string, double> LoadPerturbation(const std::string& path);

// Throws std::invalid_argument for samples < 12 or a bad noise level.
SynthResult SynthesizeRecording(const SynthOptions& options);

// Maps a parameter set onto the calibration's gauge (see above); predictions
// are unchanged.
KinematicParameters NormalizeGauge(const KinematicParameters& p,
                                   const KinematicParameters& nominal);

// truth.json: seed, noise, outliers (sample indices and times) and
// parameters.<name> by the names of report.json (registration.rotation as
// [w, x, y, z]).
nlohmann::json TruthJson(const SynthResult& result, const SynthOptions& options);

// The reported form of every parameter of `p` (name -> values).
std::map<std::string, std::vector<double>> ReportedValues(const KinematicParameters& p);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_SYNTHETIC_RECORDING_H_
