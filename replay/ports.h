// Port placement search (thesis 3.4.3: "move the robot with respect to the
// suturing site ... to find the entry port location and robot configuration
// for optimal performance"). For each arm independently (the arms do not
// interact kinematically), ports are tried on a grid over the box wall,
// modelled as a sphere around the target, and over approach directions
// tilted off the line to the target; each is scored by replaying all trials.
// Ranking: the fraction of samples reachable within the limits, then the
// smallest normalised limit margin (ArmStats::min_normalized_margin).
#ifndef RTW_REPLAY_PORTS_H_
#define RTW_REPLAY_PORTS_H_

#include <array>
#include <atomic>
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "rtwin/replay/placement.h"
#include "rtwin/replay/replay.h"
#include "rtwin/replay/trial.h"

namespace rtw::replay {

// One port: position on the sphere of radius `distance` about the target
// (elevation from the vertical z_S, azimuth from x_S about z_S), the tool
// axis z_F aimed at the target and then tilted by `tilt` towards the
// direction `tilt_direction` (about z_F, from x_F). x_F as in
// PortFrameInTarget: unit(y_S x z_F) for the left arm, unit(z_F x y_S) for the
// right (the arms mirrored on opposite sides). All angles rad, distance m.
struct PortSpec {
  double elevation = 0, azimuth = 0, distance = 0.2, tilt = 0, tilt_direction = 0;
};

Pose<double> PortFrame(const PortSpec& spec, Arm arm);
// The spec of the training-box port of `arm` (PortFrame(spec, arm) ==
// PortFrameInTarget(arm)).
PortSpec DefaultPortSpec(Arm arm);

struct PortSearchOptions {
  std::vector<double> elevations;       // rad from vertical
  std::vector<double> azimuth_offsets;  // rad, added to the arm's default azimuth
  std::vector<double> distances;        // m
  std::vector<double> tilts;            // rad; 0 is aimed at the target
  int tilt_directions = 4;              // evenly spaced, for each non-zero tilt
  int stride = 0;                       // use every stride-th sample; 0: ~20 Hz
  int top = 5;                          // best placements reported per arm
  int jobs = 1;
};

// Checks the grid before a search: distances in (0.02, 2) m, elevations in
// [0, 85] deg, azimuth offsets in [-180, 180] deg, tilts in [0, 60] deg,
// 1..72 tilt directions, stride >= 0, top >= 1. Throws std::invalid_argument naming the field (`elevation_deg`,
// ...). The CLI and the Python bindings call it on what the user gave.
void ValidatePortSearchOptions(const PortSearchOptions& options);

// The default grid: elevation 0..60 deg by 10, azimuth -60..60 deg by 15,
// distance 0.2 m, tilt 0 and 10 deg (4 directions).
PortSearchOptions DefaultPortSearchOptions();

struct PortScore {
  PortSpec spec;
  Pose<double> X_SF;
  double reachable_fraction = 0;
  double min_normalized_margin = 0;
  std::int64_t samples = 0;
  bool is_default = false;  // the training-box port
};

struct PortSearchResult {
  // Every candidate of each arm, best first (the default port included).
  std::array<std::vector<PortScore>, 2> scores;
  std::array<bool, 2> searched{};  // false: no trial has a stream for the arm
};

// `progress` (may be null) counts evaluated candidates.
PortSearchResult SearchPorts(const SlaveGeometry& geometry, const Placement& placement,
                             const std::vector<Trial>& trials, const ReplayOptions& replay,
                             const PortSearchOptions& options,
                             std::atomic<std::int64_t>* progress = nullptr);

// Number of candidates SearchPorts evaluates per arm.
std::int64_t PortCandidateCount(const PortSearchOptions& options);

nlohmann::json ToJson(const PortScore& score);

// The "units" map of ports.json, for the candidates (ToJson) under "arms"
// and the "grid" (python/rtwin/batch.py writes the same).
nlohmann::json PortsReportUnits();

// A placement file (LoadPlacement reads it back) with the given ports,
// with its "units" map.
nlohmann::json PlacementToJson(const Placement& placement);

}  // namespace rtw::replay

#endif  // RTW_REPLAY_PORTS_H_
