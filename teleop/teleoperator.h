// The master side of a teleoperation trial, one control period at a time
// (docs/teleop.md, "Teleoperation in the twin"): the operator, the force-sensor
// signal model, the channel and bilateral controller of teleop/bilateral.h
// and the clutch, between the slave's measured probe tip and environment
// force (in) and the slave's Cartesian command (out). Pure (no MuJoCo): the
// trial controllers on the stepping-loop seam hold one and differ only in
// where the environment force comes from (experiments/palpation_trial.h: the MuJoCo
// gel through the probe's force sensor; experiments/virtual_tissue_trial.h: a
// ForceEnvironment at the probe tip).
//
// SI (m, N, s): the world frame W outside, the master frame (the world's
// axes) of teleop/bilateral.h inside.
#ifndef RTW_TELEOP_TELEOPERATOR_H_
#define RTW_TELEOP_TELEOPERATOR_H_

#include <cstdint>
#include <optional>
#include <string>

#include "rtwin/teleop/bilateral.h"
#include "rtwin/teleop/model.h"

namespace rtw::teleop {

// The options of the master side (the fields teleop run's TrialOptions
// shares with every trial).
struct TeleoperatorOptions {
  ControllerKind controller = ControllerKind::kPff;
  Gains gains;  // ignored for kProbe
  BilateralOptions bilateral;
  OperatorOptions op;
  ForceSensorOptions sensor;
  double scale = 1.0;  // slave m per master m
};

// An independent seed stream `salt` of a trial's seed (splitmix64): the
// bilateral channel 1, the sensor 2, the scan direction 3, the operator 4,
// the observer 5.
std::uint64_t MixSeed(std::uint64_t seed, std::uint64_t salt);

// The signals of one period (W, SI).
struct TeleoperatorPeriod {
  OperatorPhase phase = OperatorPhase::kFree;
  Vec3 master_W = Vec3::Zero();        // x_m before the period, mapped to the slave (m)
  Vec3 command_prev_W = Vec3::Zero();  // the slave command before the period (m)
  Vec3 command_W = Vec3::Zero();       // the slave command for the period (m)
  Vec3 hand_force = Vec3::Zero();      // F_h of the period (N)
  Vec3 sensed_force = Vec3::Zero();    // the sensor model's reading of F_e (N)
};

// The operator's plan in the world (m) for a scan over a surface: from the
// probe's start a free-space excursion (a waypoint 15 mm to the side of the
// scan axis and 8 mm up) to 10 mm above the scan start, then the scan line
// `surface_W` -+ half_length along `axis_W` (unit), in `direction` (+1, -1).
ScanPlan MakeScanPlan(const Vec3& tip0_W, const Vec3& surface_W, const Vec3& axis_W, double half_length,
                      int direction);

// The master side of a trial as the slave's controller sees it: in one
// process the simulated operator and master (Teleoperator), or a master over
// the network (experiments/teleop_serve.h).
class MasterSide {
 public:
  virtual ~MasterSide() = default;
  // One period at t: the measured probe tip and the true environment force on
  // the probe in; the period's signals (the slave's command among them) out.
  virtual const TeleoperatorPeriod& Step(double t, const Vec3& tip_W, const Vec3& env_force_W) = 0;
  virtual const TeleoperatorPeriod& last() const = 0;
  // The master's position after the period, m, in the master frame whose
  // origin (the neutral) maps to the trial's surface point: its depth below
  // the neutral is -z.
  virtual const Vec3& master_position() const = 0;
};

// The stop rule of a trial, checked once per period after Step: the probe
// tip more than max_tracking_error (m) from the command before the period,
// a force (environment or hand) beyond max_force (N), or a diverged master.
// Empty when none holds; otherwise "unstable: ... at t = ... s".
std::string TeleoperatorFailure(const MasterSide& master, double t, const Vec3& tip_W, const Vec3& env_force_W,
                                double max_tracking_error, double max_force);

class Teleoperator : public MasterSide {
 public:
  // The clutch engages once, the master's neutral (the origin of its springs)
  // on `neutral_W`; master and slave start at rest at the probe tip
  // `tip0_W`; `plan_W` is the operator's plan in the world (m), mapped to
  // the master frame through the clutch. Seed streams MixSeed(seed, 1, 2, 4).
  Teleoperator(const Model& model, const TeleoperatorOptions& o, std::uint64_t seed, const Vec3& neutral_W,
               const Vec3& tip0_W, const ScanPlan& plan_W);
  // One period at t: the measured probe tip and the true environment force on
  // the probe (the raw sensor) in; the operator's intent, the sensor model,
  // the channel and the controller advance; the slave's command out.
  const TeleoperatorPeriod& Step(double t, const Vec3& tip_W, const Vec3& env_force_W) override;
  const TeleoperatorPeriod& last() const override { return last_; }
  const Vec3& master_position() const override { return bilateral_.master_position(); }
  const Bilateral& bilateral() const { return bilateral_; }
  const Clutch& clutch() const { return clutch_; }
  const Operator& op() const { return *operator_; }

 private:
  Bilateral bilateral_;
  ForceSensorModel sensor_;
  Clutch clutch_;
  std::optional<Operator> operator_;
  Vec3 last_hand_force_ = Vec3::Zero();
  TeleoperatorPeriod last_;
};

}  // namespace rtw::teleop

#endif  // RTW_TELEOP_TELEOPERATOR_H_
