// Robot recordings for calibration (format: docs/calibration.md): time
// stamps, joint readings (leg lengths or lead-screw encoder counts, gross
// rotation, the three wrist motor angles), and optionally an externally
// tracked marker pose, a measured force and the actuator commands.
//
// Readings are what the robot's sensors report. The calibrated model adds
// joint offsets to them (joint = reading + offset, calibration/kinematic_model.h).
#ifndef RTW_CALIBRATION_RECORDING_H_
#define RTW_CALIBRATION_RECORDING_H_

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "rtwin/src/se3.h"

namespace rtw::calibration {

// How the leg readings are given in the file.
enum class LegUnits {
  kMeters,  // columns l1, l2, l3: leg length (m)
  kCounts,  // columns leg1_counts..leg3_counts: encoder counts; length =
            // leg_zero_m[i] + counts * leg_m_per_count
};

// One row of a recording. All values SI (m, rad, s, N, N m).
struct RecordingSample {
  int line = 0;                   // line in the file (0 for synthetic data)
  double t = 0;                   // s, strictly increasing
  std::array<double, 3> leg{};    // leg length readings (m), after the
                                  // count-to-length conversion
  double gross_rotation = 0;      // th_t6 reading (rad)
  std::array<double, 3> motor{};  // wrist motor angle readings (rad)
  // Tracked pose X_XM of the tool marker M in the tracker frame X; absent
  // when the tracker lost the marker (all pose fields empty).
  std::optional<Pose<double>> X_XM;
  std::optional<Eigen::Vector3d> force;  // tool force in X (N)
  // Actuator commands: legs 1-3 (N), gross rotation, wrist motors 1-3 (N m).
  std::optional<std::array<double, 7>> command;
  // Wrist yaw and roll measured at the joint side (rad), when available
  // (dynamic identification).
  std::optional<std::array<double, 2>> wrist;
};

struct Recording {
  std::string source;  // file name, for messages
  LegUnits leg_units = LegUnits::kMeters;
  double leg_m_per_count = 0;          // with kCounts
  std::array<double, 3> leg_zero_m{};  // with kCounts
  bool has_orientation = true;         // tracker gives orientation too
  // Tracker noise (standard deviation per axis) if the file states it.
  std::optional<double> sigma_position;     // m
  std::optional<double> sigma_orientation;  // rad
  // Which robot and arm recorded it ("" when the file does not say):
  // metadata "robot: <name>" (free text, e.g. a serial number) and "arm:
  // left|right". The calibrations refuse a model stating another robot or
  // arm (jobs.h, CheckSameRobot).
  std::string robot;
  std::string arm;
  std::vector<RecordingSample> samples;
};

// Reads and validates a recording. Throws rtw::InputError naming
// file:line:column and the column for: a missing file, unknown format
// version, missing required columns, a non-number, non-increasing time,
// a partially filled tracker pose, a quaternion off unit by more than 1e-3
// (smaller errors are normalised), or bad metadata.
Recording ReadRecording(const std::string& path);

// The recording as CSV text in the format ReadRecording reads (leg readings
// as counts when leg_units is kCounts); `lines`, when given, receives the
// 1-based file line of every sample.
std::string RecordingCsv(const Recording& recording, std::vector<int>* lines = nullptr);

// Writes RecordingCsv atomically (temporary file + rename).
void WriteRecording(const Recording& recording, const std::string& path);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_RECORDING_H_
