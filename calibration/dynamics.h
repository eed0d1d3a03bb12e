// Dynamic identification with the MuJoCo twin in the loop
// (docs/calibration.md): from recorded joint trajectories under recorded
// actuator commands, fit a few dynamic parameters of one arm by replaying the
// commands in simulation. The recording is cut into short segments, each
// started from the recorded state (multiple shooting: open-loop drift stays
// small); the Jacobian is finite differences over whole rollouts, run in
// parallel threads that each own a copy of the model and their mjData.
//
// Parameters (shared by the three legs and by the three wrist motors):
//   leg.damping        N s/m    joint damping of the lead-screw legs
//   leg.frictionloss   N        dry friction of the legs
//   leg.armature       kg       reflected rotor inertia of the legs
//   leg.gear           -        actuator gain of the leg motors (force per
//                               unit command)
//   motor.damping      N m s/rad joint damping of the wrist motors
//   cable.timeconst    s        solref time constant of the wrist cable
//                               equalities (the cables' stiffness)
#ifndef RTW_CALIBRATION_DYNAMICS_H_
#define RTW_CALIBRATION_DYNAMICS_H_

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <ceres/types.h>
#include <mujoco/mujoco.h>
#include <nlohmann/json.hpp>

#include "rtwin/calibration/fit_status.h"
#include "rtwin/calibration/identifiability.h"
#include "rtwin/calibration/recording.h"
#include "rtwin/twin/arm_binding.h"

namespace rtw::calibration {

inline constexpr int kNumDynamic = 6;

struct DynamicParameters {
  double leg_damping = 0, leg_frictionloss = 0, leg_armature = 0, leg_gear = 1;
  double motor_damping = 0, cable_timeconst = 0;
  std::array<double, kNumDynamic> ToArray() const;
  static DynamicParameters FromArray(const std::array<double, kNumDynamic>& v);
};

// "leg.damping", ... in DynamicParameters order.
const std::array<const char*, kNumDynamic>& DynamicNames();
// Their units, in DynamicNames() order ("N s/m", ..., "1" for the gear).
const std::array<const char*, kNumDynamic>& DynamicUnits();

// The values in the model (leg 1 and wrist motor 1, the yaw cable).
DynamicParameters ReadDynamics(const mjModel* model, const twin::ArmBinding& arm);
// Writes them into a model (all three legs, motors and cables).
void ApplyDynamics(mjModel* model, const twin::ArmBinding& arm, const DynamicParameters& p);

struct DynamicsOptions {
  double segment = 0.1;  // s, length of one shooting segment
  int residual_stride = 5;  // compare every n-th sample
  int threads = 2;          // parallel rollouts
  // Residual scales (standard deviations): leg length (m), gross rotation
  // and wrist joint angles, wrist motor angles (rad). The motors' scale is
  // larger: open-loop replay of a light rotor drifts (measured with the true
  // parameters: ~2 mrad over 0.1 s), whatever the parameters.
  double sigma_leg = 1e-5, sigma_angle = 1e-3, sigma_motor = 3e-3;
  double rank_tolerance = 1e-6;
  // Names from DynamicNames() or their groups; an unknown one is an
  // rtw::OptionError naming the field "freeze".
  std::vector<std::string> freeze;
  int max_iterations = 30;
  bool verbose = false;
  std::function<void(const std::string&)> progress;
};

struct DynamicsEstimate {
  std::string name;
  double value = 0, nominal = 0;
  double sigma = 0;  // NaN when not estimated
  bool identifiable = false;
  bool user_frozen = false;
};

struct DynamicsResult {
  DynamicParameters nominal, calibrated;
  std::vector<DynamicsEstimate> parameters;
  IdentifiabilityReport identifiability;  // at the nominal point
  // Of the estimated set at the solution (the others excluded).
  IdentifiabilityReport identifiability_solution;
  ceres::TerminationType termination = ceres::FAILURE;
  // Whether the answer is usable: Ceres' termination, the rank at the
  // solution and the covariance, the estimates against DynamicRanges.
  FitAssessment fit;
  // RMS of the residuals by group before and after: legs (m), gross
  // rotation, wrist motors, wrist joints (rad).
  std::array<double, 4> rms_before{}, rms_after{};
  double variance_factor = 1;
  // Integrated autocorrelation time of the residuals (samples): the
  // covariance is inflated by it.
  double correlation_time = 1;
  int segments = 0, residuals = 0, iterations = 0, rollouts = 0;
  double seconds = 0;
  std::string ceres_report;
};

// The physical ranges of the parameters, in DynamicNames() order
// (docs/calibration.md, "Fit status"), for the arm of `model` whose values
// are `nominal` and whose fitted leg gain is `fitted_gear`:
//   leg.damping, leg.armature, leg.gear, motor.damping: within a factor 10 of
//     the model's value (none when it is not positive);
//   leg.frictionloss: at least 0 (the solver's bound, which it must not sit
//     on) and below the leg actuator's largest force (|ctrl| max x fitted
//     gear), which the recorded motion could not overcome;
//   cable.timeconst: from 2 timesteps (MuJoCo's refsafe clamps anything
//     shorter to that) to 1 / (2 pi 5 Hz), beyond which the cables' own mode
//     is below the 5 Hz bandwidth of thesis Table 2.1.
std::array<ParameterRange, kNumDynamic> DynamicRanges(const mjModel* model,
                                                      const twin::ArmBinding& arm,
                                                      const DynamicParameters& nominal,
                                                      double fitted_gear);

// Identifies the parameters of arm `prefix` of `model` (not modified) from
// a recording with commands. Throws std::invalid_argument when the recording
// has no commands, a sample interval that is not a multiple of the model's
// timestep, or fewer than two segments.
DynamicsResult IdentifyDynamics(const mjModel* model, const std::string& prefix,
                                const Recording& recording, const DynamicsOptions& options);

// report.json of rtwin calibrate dynamics.
nlohmann::json DynamicsReportJson(const DynamicsResult& result, const std::string& data_path);

// A synthetic dynamic recording: the arm with `truth` follows a seeded
// excitation (legs, gross rotation, yaw, roll, grip around the zero
// configuration) through the twin's PID servo for `duration` s at the model
// timestep; commands and joint readings (encoder-quantised) are recorded.
Recording SynthesizeDynamicsRecording(const mjModel* model, const std::string& prefix,
                                      const DynamicParameters& truth, std::uint64_t seed,
                                      double duration);

// A seeded perturbation of `nominal` (5-20% on every parameter, friction
// loss 1-5 N) for synthetic truth.
DynamicParameters PerturbDynamics(const DynamicParameters& nominal, std::uint64_t seed);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_DYNAMICS_H_
