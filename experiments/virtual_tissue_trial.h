// A teleoperation trial on a tissue force model (docs/haptics.md, "Teleoperation
// on the multirate pad"): the RTW twin arm with the probe tool, alone in its
// model (mjcf/rtw/rtw_arm_probe.xml, no gel), is driven at 1 kHz on
// twin::SteppingLoop by the same master side as `rtwin teleop run`
// (teleop/teleoperator.h: operator, master device, channel, PERR/KFF/P+FF or
// probe), while the environment force at the probe tip comes from a
// ForceEnvironment instead of MuJoCo contacts: per period the tip goes into the
// model, its force is the raw sensor F_e of the bilateral controller (and of
// the sensor model), and it loads the arm (applied at the tip, qfrc_applied),
// as a contact would. World frame W, SI units.
#ifndef RTW_EXPERIMENTS_VIRTUAL_TISSUE_TRIAL_H_
#define RTW_EXPERIMENTS_VIRTUAL_TISSUE_TRIAL_H_

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "rtwin/src/geometry.h"
#include "rtwin/teleop/model.h"
#include "rtwin/experiments/palpation_trial.h"
#include "rtwin/teleop/teleoperator.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/palpation.h"
#include "rtwin/twin/stepping_loop.h"

namespace rtw::experiments {

// The environment a slave's probe touches, as a force model queried once per
// control period. Its frame T has the world's axes, its origin at the centre
// of the tissue's undeformed top surface (z up, out of the tissue).
class ForceEnvironment {
 public:
  virtual ~ForceEnvironment() = default;
  // The period that starts at t (s): the probe tip at p_ToTip_T (m) in, the
  // force of the tissue on the probe (N, T = W axes) out. Called at every
  // period in order; may throw twin::SimulationError (a MuJoCo model that
  // fails), which ends the trial as unstable.
  virtual Eigen::Vector3d Step(double t, const Eigen::Vector3d& p_ToTip_T) = 0;
};

// The probe arm alone: the model (RAII), arm and probe bindings, the arm's
// kinematic parameters and the home keyframe.
struct ProbeArmScene {
  std::string path;
  twin::ModelPtr model;
  twin::ArmBinding arm;
  SlaveGeometry geometry;
  twin::ProbeBinding probe;
  int key_home = -1;
};
// Loads mjcf/rtw/rtw_arm_probe.xml (or another model with one probe arm and
// a "home" key); std::invalid_argument naming the file and what is missing.
ProbeArmScene LoadProbeArmScene(const std::filesystem::path& xml);

struct VirtualTissueTrialOptions : teleop::TeleoperatorOptions {
  std::uint64_t seed = 1;
  // Where the tissue's surface centre is: this far below the probe tip at
  // the home keyframe (m).
  double surface_below_home = 0.015;
  // The scan (stroke) of the operator's plan: +- half_length (m) along the
  // world x axis over the surface centre, there and back (teleop::Operator).
  double stroke_half_length = 0.004;
  // Apply F_e to the probe at its tip (the arm's servo then carries it).
  bool load_arm = true;
  // Stop rule (teleop::TeleoperatorFailure).
  double max_tracking_error = 0.03, max_force = 40.0;
};
// Throws std::invalid_argument naming the bad field.
void ValidateVirtualTissueTrialOptions(const VirtualTissueTrialOptions& o);

struct VirtualTissueTrialResult {
  // How the run ended (twin::SteppingLoop::Run; StopReasonText for reports).
  twin::RunStatus run;
  bool stable() const { return run.reached_end(); }
  double simulated = 0;           // s
  Eigen::Vector3d p_WoSurface_W = Eigen::Vector3d::Zero();  // the tissue frame's origin in W
  std::vector<TrialSample> samples;   // every period (contact: F_e != 0)
  int unreachable_periods = 0;
  // This thread's CPU and wall time of the trial, and the CPU time inside
  // ForceEnvironment::Step (included in cpu_seconds).
  double wall_seconds = 0, cpu_seconds = 0, environment_cpu_seconds = 0;
};

// The trial's Controller on the stepping-loop seam.
class VirtualTissueTrialController : public twin::Controller {
 public:
  VirtualTissueTrialController(const ProbeArmScene& scene, const teleop::Model& model, ForceEnvironment* environment,
                               const VirtualTissueTrialOptions& o, const mjData* start_data);
  void Update(const mjModel* model, const mjData* data, double t, std::span<twin::ServoTarget> targets) override;
  // Applies the period's F_e at the probe tip (qfrc_applied) when load_arm.
  void AfterServo(const mjModel* model, mjData* data, double t) override;
  // Set when the run must stop (the stop rule); SteppingLoop::Run stops on it.
  std::string StopRequest() const override { return failure_; }
  const std::vector<TrialSample>& samples() const { return samples_; }
  const Eigen::Vector3d& p_WoSurface_W() const { return surface_W_; }
  int unreachable() const { return unreachable_; }
  double environment_cpu_seconds() const { return env_cpu_; }

 private:
  const ProbeArmScene& scene_;
  ForceEnvironment* env_;
  VirtualTissueTrialOptions opt_;
  Eigen::Vector3d surface_W_;
  twin::CartesianSlave slave_;
  std::optional<teleop::Teleoperator> teleop_;
  std::vector<TrialSample> samples_;
  Eigen::Vector3d fe_ = Eigen::Vector3d::Zero(), tip_ = Eigen::Vector3d::Zero();
  std::string failure_;
  int unreachable_ = 0;
  double env_cpu_ = 0;
};

// Runs one trial of o.op.duration from the home keyframe (its own mjData).
// Never throws for an unstable run: a MuJoCo warning (arm or environment) or
// the stop rule ends it, with `run` saying why (stable() false).
VirtualTissueTrialResult RunVirtualTissueTrial(const ProbeArmScene& scene, const teleop::Model& model,
                                               ForceEnvironment* environment, const VirtualTissueTrialOptions& o);

}  // namespace rtw::experiments

#endif  // RTW_EXPERIMENTS_VIRTUAL_TISSUE_TRIAL_H_
