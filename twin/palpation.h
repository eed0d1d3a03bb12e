// The palpation experiment's scene (thesis 4.6, spec teleop.md 7): one RTW
// arm with the 20 mm hemisphere probe and its 6-axis force/torque sensor
// (mjcf/rtw/rtw_arm_probe.xml) above a silicone gel sample with a steel rod
// inclusion (mjcf/rtw/scene_palpation_{8,10,12,14}.xml). Everything is read
// from the compiled model by name (the MJCF is the source of truth); world
// frame W, SI units. docs/palpation.md describes the scene.
#ifndef RTW_TWIN_PALPATION_H_
#define RTW_TWIN_PALPATION_H_

#include <array>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <mujoco/mujoco.h>

#include "rtwin/src/geometry.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/servo.h"

namespace rtw::twin {

// The four samples of the experiment: depth of the rod's top (mm).
inline constexpr std::array<int, 4> kPalpationDepthsMm = {8, 10, 12, 14};
inline constexpr int kDefaultPalpationDepthMm = 10;  // scene_palpation.xml

// The gel sample as built, world frame, m.
struct GelGeometry {
  Eigen::Vector3d p_WoGel_W = Eigen::Vector3d::Zero();  // centre of the gel's top surface
  Eigen::Vector3d long_axis_W = Eigen::Vector3d::UnitX();  // unit, along the 120 mm side
  Eigen::Vector3d normal_W = Eigen::Vector3d::UnitZ();     // unit, out of the gel (up)
  double length = 0, width = 0, depth = 0;  // m
  Eigen::Vector3d p_WoRod_W = Eigen::Vector3d::Zero();  // a point on the rod axis
  Eigen::Vector3d rod_axis_W = Eigen::Vector3d::UnitY();  // unit, across the width
  double rod_radius = 0;     // m
  double rod_top_depth = 0;  // m, top of the rod below the gel surface
  int rod_side = -1;         // -1 or +1: the half (along long_axis_W) holding the rod
  // The rod's position along the long axis, from the centre (m; negative in
  // the -1 half).
  double rod_offset = 0;
  // The gel's material: Young's modulus (Pa), Poisson ratio, Rayleigh damping (s).
  double young = 0, poisson = 0, damping = 0;
  // The flex's element modulus (Pa, numeric gel_flex_young; young when the
  // scene has none): the material's modulus over the stiffening of the
  // flex's coarse cells (docs/palpation.md). Forces are compared with the
  // bonded layer of `young`, never of this.
  double flex_young = 0;
};

// Ids of the probe in a compiled model (prefix of its arm, "right_" in the
// scenes, "" for rtw_arm_probe.xml alone).
struct ProbeBinding {
  std::string prefix;
  int site_tip = -1;      // <prefix>tool_tip: the hemisphere's lowest point
  int site_sensor = -1;   // <prefix>probe_sensor: the sensor frame
  int body = -1;          // <prefix>probe
  int geom = -1;          // <prefix>probe: the collision sphere
  int sensor_force = -1, sensor_torque = -1;  // <prefix>probe_force / _torque
  int sensor_contact = -1;                    // <prefix>probe_contact (net contact force)
  int force_adr = -1, torque_adr = -1, contact_adr = -1;  // sensor_adr of each
  double radius = 0;      // m, the hemisphere's radius
  double mass = 0;        // kg, the probe body's mass (the sensor's tare)
};

// Finds the probe of the arm with `prefix`; throws std::invalid_argument
// naming the first missing element.
ProbeBinding BindProbe(const mjModel* model, const std::string& prefix);
// The prefix of the (first) arm carrying a probe force sensor; throws
// std::invalid_argument when there is none.
std::string ProbePrefix(const mjModel* model);

// A loaded palpation scene: the model (RAII), the probe arm's binding, its
// kinematic parameters, the probe and the gel.
struct PalpationScene {
  std::string path;
  ModelPtr model;
  ArmBinding arm;
  SlaveGeometry geometry;  // GeometryFromModel of the probe arm
  ProbeBinding probe;
  GelGeometry gel;
  int flex = -1;     // the gel flex ("gel")
  int key_home = -1;  // keyframe "home"
};

// Loads and binds a palpation scene. Throws std::invalid_argument (file and
// the missing element) when it does not load or is not a palpation scene.
PalpationScene LoadPalpationScene(const std::filesystem::path& scene_xml);
// mjcf_dir / "scene_palpation_<depth>.xml"; throws std::invalid_argument
// unless depth_mm is one of kPalpationDepthsMm.
std::filesystem::path PalpationScenePath(const std::filesystem::path& mjcf_dir, int depth_mm);
// The gel and rod from the compiled model: the site gel_top (frame), the
// custom numerics gel_size, rod_top_depth, rod_radius, the body rod, and the
// flex gel (material; its vertices must span gel_size, checked). Throws
// std::invalid_argument when an element is missing or inconsistent.
GelGeometry ReadGelGeometry(const mjModel* model);

// Resets `data` to the scene's home keyframe (arm above the gel, nothing
// touching) and runs mj_forward.
void ResetPalpation(const PalpationScene& scene, mjData* data);

// Position of the probe tip (the hemisphere's lowest point when it points
// down), p_WoTip_W, m.
Eigen::Vector3d ProbeTipPosition(const mjModel* model, const mjData* data);
Eigen::Vector3d ProbeTipPosition(const ProbeBinding& probe, const mjData* data);
// The force the environment applies on the probe, N, world frame, from the
// MuJoCo sensors between probe and tool (raw: noise-free, the current step),
// tared for the probe's weight: f = m_probe (-g) - R_WS f_sensor, with the
// gel's contact force (sensor <prefix>probe_contact) added to f_sensor: MuJoCo
// 4.0.1 leaves flex contacts out of the force sensor (cfrc_ext). The probe's
// inertial force (2.5 g times its acceleration) remains, as in a real sensor.
Eigen::Vector3d ProbeForce(const mjModel* model, const mjData* data);
Eigen::Vector3d ProbeForce(const mjModel* model, const ProbeBinding& probe, const mjData* data);
// Torque on the probe about the sensor site, N m, world frame, same
// convention (the gel's contact moments from the contacts themselves).
Eigen::Vector3d ProbeTorque(const mjModel* model, const ProbeBinding& probe, int flex,
                            const mjData* data);
// Sum of the gel's contact forces on the probe geom, N, world frame (the
// reference the sensor is checked against); `contacts` gets their number.
Eigen::Vector3d ProbeContactForce(const mjModel* model, const ProbeBinding& probe, int flex,
                                  const mjData* data, int* contacts = nullptr);

// Cartesian command of the slave, as the real RTW: a desired probe-tip
// position goes through the closed-form IK (the probe points down the tool
// axis: wrist yaw 0, the tool's roll kept from the previous command) to the
// joint servo's targets. Keeps the last reachable command: an unreachable
// tip (IK failure, a leg stroke or the gross rotation beyond its MJCF range)
// leaves the targets at it and returns the status.
class CartesianSlave {
 public:
  explicit CartesianSlave(const PalpationScene& scene);
  CartesianSlave(const mjModel* model, const ArmBinding& arm, const SlaveGeometry& geometry);

  // Fills targets[arm_index] (position; velocity feed-forward from the
  // previous command when it was one control period earlier). `targets` is
  // the stepping loop's span; arm_index defaults to 0 (the scenes' only arm).
  Status Command(const mjModel* model, const mjData* data, const Eigen::Vector3d& p_WoTip_W,
                 std::span<ServoTarget> targets, int arm_index = 0);

  // The joints for a tip position without changing the slave's state.
  Status Solve(const Eigen::Vector3d& p_WoTip_W, ActuatedJoints* joints) const;

  // The last reachable commanded tip (W) and its joints.
  const Eigen::Vector3d& last_tip() const { return last_tip_; }
  const ActuatedJoints& last_joints() const { return last_joints_; }
  bool has_command() const { return has_command_; }
  // Commands refused (unreachable) so far.
  int refused() const { return refused_; }

 private:
  Status SolveFrom(const Eigen::Vector3d& p_WoTip_W, const SlaveJoints<double>* previous,
                   const Eigen::Vector3d& x_hint_F, ActuatedJoints* joints,
                   SlaveJoints<double>* q, Eigen::Vector3d* x_F) const;

  const mjModel* model_;
  ArmBinding arm_;
  SlaveGeometry geometry_;
  Pose<double> X_FW_;  // world in the arm's fulcrum frame F
  Eigen::Vector3d last_tip_ = Eigen::Vector3d::Zero();
  ActuatedJoints last_joints_;
  SlaveJoints<double> last_q_;
  Eigen::Vector3d last_x_F_ = Eigen::Vector3d::UnitX();  // tool x axis, in F
  bool has_command_ = false;
  double last_time_ = -1;
  int refused_ = 0;
};

// Quasi-static indentation of the gel with the slave's own probe, through
// CartesianSlave and the servo on SteppingLoop: the tip is lowered along the
// gel normal at `offset` (m along the long axis from the centre) at `speed`
// to `max_depth` below the surface.
struct PalpationPressOptions {
  double offset = 0;        // m along long_axis_W from the gel centre
  double max_depth = 0.003;  // commanded tip depth below the surface (m)
  double speed = 0.01;      // m/s
  double hold = 0.25;       // s at max_depth before the last sample
  double approach = 0.002;  // m above the surface where the ramp starts
};
struct PalpationPressSample {
  double t = 0;
  double commanded_depth = 0;  // m
  double tip_depth = 0;        // m, measured tip below the surface
  double force = 0;            // N, ProbeForce along the gel normal
  double contact_force = 0;    // N, contact forces along the normal
};
struct PalpationPress {
  std::vector<PalpationPressSample> curve;  // every step
  double force_at_max = 0;  // N: mean over the hold's last 50 ms
  double tip_depth_at_max = 0;
  int refused = 0;          // CartesianSlave commands refused
  int steps = 0;
  double seconds = 0;       // wall time of the stepping
};
// Throws SimulationError on any MuJoCo warning.
PalpationPress PressProbe(const PalpationScene& scene, const PalpationPressOptions& options);

// The true local stiffness contrast of a sample: PressProbe to `depth` over
// the rod and at the mirror point in the other half (the same distance from
// the centre), forces and tip depths after the hold; `stiffness_*` is the
// secant force / tip depth (N/m).
struct StiffnessContrast {
  double depth = 0;  // commanded (m)
  double force_over = 0, force_away = 0;          // N
  double tip_depth_over = 0, tip_depth_away = 0;  // m
  double stiffness_over = 0, stiffness_away = 0;  // N/m
  double ratio = 0;  // force_over / force_away
};
StiffnessContrast MeasureStiffnessContrast(const PalpationScene& scene, double depth = 0.003);

}  // namespace rtw::twin

#endif  // RTW_TWIN_PALPATION_H_
