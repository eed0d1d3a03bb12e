// Sphere indentation of a scene's tissue (the flex named "pad", or "gel" in
// the palpation scenes, whose site "gel_top" then stands for "target"): a rigid,
// frictionless sphere (a mocap body added to the scene) is pressed along the
// suturing target's normal into the pad, slowly (quasi-static), while the arms
// are servoed at `home`; the force is the sum of the sphere's contact forces
// with the flex along the normal. The analytic reference is the bonded elastic
// layer of the pad's own modulus (haptics::BondedLayerForce,
// haptics/contact_mechanics.h).
#ifndef RTW_EXPERIMENTS_INDENTATION_H_
#define RTW_EXPERIMENTS_INDENTATION_H_

#include <functional>
#include <memory>
#include <ostream>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <mujoco/mujoco.h>
#include <nlohmann/json.hpp>

#include "rtwin/haptics/contact_mechanics.h"
#include "rtwin/src/base/output.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/servo.h"
#include "rtwin/twin/stepping_loop.h"

namespace rtw::experiments {

// A bad value throws rtw::OptionError naming its field (the CLI shows its
// flag, `--max-depth`; Python the keyword, `max_depth`).
// The most steps a measurement simulates (the default ramp is 2,300 steps of
// a 1 ms timestep, 0.3 s settle + 4 mm at 2 mm/s): a slower or deeper ramp
// is refused (OptionError "speed") before any step.
inline constexpr double kMaxIndentationSteps = 20000;

struct IndentationOptions {
  double radius = 0.005;     // sphere radius (m), (0, 0.05]
  double max_depth = 0.003;  // m below the undeformed surface, (0, the pad's thickness)
  double speed = 0.002;      // m/s, constant after a 1 mm approach, (0, 0.1]
  // Where on the pad, in the target frame S (x, y on the surface), m, each
  // within [-0.06, 0.06].
  Eigen::Vector2d at = Eigen::Vector2d::Zero();
  // Depths at which the table is reported (m).
  std::vector<double> report_depths = {0.0005, 0.001, 0.0015, 0.002, 0.0025, 0.003};
};

struct IndentationSample {
  double depth = 0;     // m, sphere displacement below the undeformed surface
  double force = 0;     // N, along the target normal
  double analytic = 0;  // N, haptics::BondedLayerForce
  double hertz = 0;     // N, haptics::HertzForce
};

struct IndentationResult {
  std::string scene;
  double young = 0, poisson = 0;  // the pad's material, from the MJCF
  double thickness = 0;           // m, the pad's extent along the normal
  double radius = 0;
  std::vector<IndentationSample> curve;   // every step of the ramp below the surface
  std::vector<IndentationSample> table;   // at report_depths
  bool monotone = true;       // the force never dropped by more than 1% of its peak
  double max_drop = 0;        // N, largest drop of the force while going deeper
  int steps = 0;
  double seconds = 0;         // wall time of the stepping
};

// The indenter on the stepping-loop seam: holds every arm at `home` and puts
// the sphere's centre (mocap body) at path(t), or at the set target, in the
// target frame S.
class IndenterController : public twin::Controller {
 public:
  IndenterController(std::vector<twin::ServoTarget> home, int mocap, const Eigen::Matrix3d& R_WS,
                     const Eigen::Vector3d& p_WS)
      : home_(std::move(home)), mocap_(mocap), R_WS_(R_WS), p_WS_(p_WS) {}
  void Update(const mjModel* model, const mjData* data, double t, std::span<twin::ServoTarget> targets) override;
  void AfterServo(const mjModel* model, mjData* data, double t) override;
  // The sphere's centre in S from now on: fixed, or a function of the loop's time (s).
  void set_target(const Eigen::Vector3d& p_S) {
    p_S_ = p_S;
    path_ = nullptr;
  }
  void set_path(std::function<Eigen::Vector3d(double t)> path) { path_ = std::move(path); }
  // The centre commanded for the last period (S, m).
  const Eigen::Vector3d& target() const { return p_S_; }

 private:
  std::vector<twin::ServoTarget> home_;
  int mocap_;
  Eigen::Matrix3d R_WS_;
  Eigen::Vector3d p_WS_;
  Eigen::Vector3d p_S_ = Eigen::Vector3d::Zero();
  std::function<Eigen::Vector3d(double)> path_;
};

// A scene with a rigid sphere (mocap body "indentation_probe",
// touching the tissue and the box, not the arms) and its arms servoed at
// `home`, on one stepping loop. Built by MakeProbeScene; stepped by StepProbe
// or loop->Run.
struct ProbeScene {
  twin::ModelPtr model;
  twin::DataPtr data;
  int geom = -1, mocap = -1, flex = -1;
  Eigen::Matrix3d R_WS;    // target frame S in the world at home
  Eigen::Vector3d p_WS;
  double young = 0, poisson = 0, thickness = 0, radius = 0;
  // The tissue's vertices at home in the target frame S: their in-plane
  // extent (m; x, y) and the smallest in-plane spacing between two of them (m).
  Eigen::Vector2d extent_lo = Eigen::Vector2d::Zero(), extent_hi = Eigen::Vector2d::Zero();
  double spacing = 0;
  std::vector<twin::ArmBinding> arms;
  // Heap-held: the loop keeps pointers to the model, data and controller.
  std::unique_ptr<IndenterController> controller;
  std::unique_ptr<twin::SteppingLoop> loop;
};

// Loads the scene and adds the probe (radius in (0, 0.05] m; friction 0:
// frictionless, else its sliding friction coefficient); throws
// std::invalid_argument without a flex "pad" and site "target" (or a flex
// "gel" and site "gel_top").
ProbeScene MakeProbeScene(const std::string& scene_path, double radius, double friction = 0);
// Puts the sphere's centre at p_S (target frame) and steps the loop once
// (SimulationError on a MuJoCo warning), the arms held at home.
void StepProbe(ProbeScene* scene, const Eigen::Vector3d& p_S);
// Total contact force of the flex on the sphere, in the target frame S (N);
// `contacts` receives the number of sphere-flex contacts.
Eigen::Vector3d IndenterForce(const ProbeScene& scene, int* contacts = nullptr);

// Runs the indentation on the scene file. Throws rtw::OptionError for an
// option out of range, std::invalid_argument when the scene has no flex "pad"
// or site "target" (or "gel" and "gel_top"), SimulationError on any MuJoCo
// warning.
IndentationResult MeasureIndentation(const std::string& scene_path,
                                     const IndentationOptions& options);

// indentation.json of `rtwin model indent` (m, N, Pa): the material, the
// table against the bonded layer, monotone, steps and the timing "seconds".
nlohmann::json IndentationReport(const IndentationResult& result);
// indentation.csv: every 10th sample of the curve (depth_m, force_N,
// bonded_layer_N, hertz_N) under a comment naming the scene and material.
void WriteIndentationCsv(const IndentationResult& result, std::ostream& out);
// Writes indentation.csv and indentation.json into `folder`, not committed
// (the CLI adds its plot first).
void WriteIndentationFiles(const IndentationResult& result, OutputFolder* folder);

}  // namespace rtw::experiments

#endif  // RTW_EXPERIMENTS_INDENTATION_H_
