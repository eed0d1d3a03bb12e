// The multirate haptic loop of thesis 6.5 over the twin's MuJoCo flex pad.
//
// The tissue is the pad of the training-box scenes (mjcf/rtw, flexcomp "pad":
// trilinear dofs on a grid of cells, bonded at its bottom and sides, latex
// E = 60 kPa, nu = 0.45) in a scene of its own with a rigid sphere (a mocap
// body) as the instrument; the force on the instrument is the sum of the
// sphere's contact forces with the flex (as twin::ProbeForce).
//
// Full model at the haptic rate (the reference): the pad stepped by MuJoCo
// at 1/haptic_rate. Multirate: a second copy of the pad whose timestep is
// 1/model_rate, stepped once per update (the cost a pad too heavy for 1 kHz
// can afford); between updates the haptic loop outputs its last force held
// (zoh), low-pass filtered (lpf), or corrected by the local tangent (local):
// f = f_k + K_k (p - p_k), K_k = dF/dp of the slow model's step at its
// current state by MuJoCo finite differences (three extra steps from a copy
// of mjData, mj_copyData). Why not mjd_transitionFD: it differentiates with
// respect to ctrl, qpos, qvel and act, not a mocap pose, and its state
// columns cost 2 nv + na steps per update (0.9 s for the 294-dof pad); a
// probe on actuated slide joints (so that B = dx'/du is the tangent) adds a
// stiff coupling mode that steps of 10-100 ms do not resolve.
#ifndef RTW_HAPTICS_FLEX_TISSUE_H_
#define RTW_HAPTICS_FLEX_TISSUE_H_

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <mujoco/mujoco.h>

#include "haptics/multirate.h"
#include "haptics/paradigms.h"
#include "twin/model.h"

namespace rtw::haptics {

// The pad's geometry and material. Defaults: the twin's pad (scene
// training_box: 8 x 8 x 2 trilinear cells, 2 vertices per cell in the plane,
// 17 x 17 x 3 = 867 vertices, 294 dofs, 24 x 24 x 10 mm, 57.6 g). cells = 12
// with 3 vertices per cell: 37 x 37 x 3 = 4,107 vertices (4.7x), 726 dofs.
// (Finer cells at 2 layers, e.g. 17 x 17 x 2, make M + h^2 K too
// ill-conditioned for MuJoCo at 20-100 ms steps: "inertia too small".)
struct FlexPadOptions {
  int cells = 8;                 // trilinear cells per side (2 layers of cells)
  int vertices_per_cell = 2;     // in the plane; the vertex grid is cells * this + 1 per side
  double side_m = 0.024;         // square, centred at the origin, top surface z = 0
  double thickness_m = 0.010;
  double mass_kg = 0.0576;
  double young_pa = 60000, poisson = 0.45, damping = 0.01;
  double probe_radius_m = 0.005;
};
void ValidateFlexPadOptions(const FlexPadOptions& o);  // throws "field: ..."

// The MJCF of the pad and the probe, with the given timestep; the contact
// is the scene pad's (solref 0.002 s, ratio 1) as direct stiffness and
// damping, so that it does not soften with the timestep, with an impedance
// rising from 0.5 at touch to 0.999 at 0.1 mm (the scene pad's is 0.99 from
// zero penetration, which chattered on unloading).
std::string FlexPadXml(const FlexPadOptions& o, double timestep_s);

// One compiled pad with its data (RAII). Stepping goes through
// twin::StepChecked (a MuJoCo warning throws twin::SimulationError).
class FlexPad {
 public:
  FlexPad(const FlexPadOptions& o, double timestep_s);
  // Moves the sphere's centre to p (m, world; the undeformed surface is
  // z = 0, so p.z() = radius - depth) and steps once. Returns the force of
  // the tissue on the sphere (N, world).
  Eigen::Vector3d Step(const Eigen::Vector3d& p);
  Eigen::Vector3d Force() const;
  // dF/dp (N/m) of one Step to p from the current state, by forward
  // differences of step eps (m) on a scratch copy; the state is unchanged.
  Eigen::Matrix3d TangentStiffness(const Eigen::Vector3d& p, double eps = 1e-4);
  int vertices() const { return model_->nflexvert; }
  int dofs() const { return model_->nv; }
  double timestep() const { return model_->opt.timestep; }
  const mjModel* model() const { return model_.get(); }
  const mjData* data() const { return data_.get(); }

 private:
  twin::ModelPtr model_;
  twin::DataPtr data_, scratch_;
  int geom_ = -1, flex_ = -1, mocap_ = -1;
};

// The force model a teleoperation controller queries at the haptic rate:
// Step(p) once per haptic period with the instrument's position returns the
// force to display. Inside, the slow pad steps every haptic_rate/model_rate
// calls and the paradigm fills the periods between (zoh, lpf, local; reduced
// throws std::invalid_argument: no reduced model of the flex pad).
class FlexMultirateModel {
 public:
  FlexMultirateModel(const FlexPadOptions& pad, double haptic_rate_hz, double model_rate_hz,
                     MultirateParadigm paradigm);
  Eigen::Vector3d Step(const Eigen::Vector3d& p);
  int updates() const { return updates_; }
  const Eigen::Vector3d& model_force() const { return f_model_; }
  const FlexPad& pad() const { return slow_; }
  double update_cpu_s() const { return update_s_; }  // thread CPU time in the updates, total

 private:
  FlexPad slow_;
  MultirateParadigm paradigm_;
  int per_update_ = 1, n_ = 0, updates_ = 0;
  Eigen::Vector3d f_model_ = Eigen::Vector3d::Zero(), p_update_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d k_ = Eigen::Matrix3d::Zero();
  std::vector<Butterworth2> lpf_;
  double update_s_ = 0;
};

// The stimulus of RunMultirate on the pad: the sphere starts touching the
// surface at its centre and indents along -z with o's depth, amplitude,
// frequency and tangential (x) motion. Runs the 1 kHz reference once and
// every paradigm in `paradigms` alongside; forces are stored as
// (tangential x, normal z). progress(done, total) as RunMultirate.
std::vector<MultirateRun> RunFlexMultirate(const FlexPadOptions& pad, const MultirateOptions& o,
                                           const std::vector<MultirateParadigm>& paradigms,
                                           const std::function<void(int, int)>& progress = {});

// Thread CPU time (s), for loops timed on a shared machine.
double ThreadCpuSeconds();

}  // namespace rtw::haptics

#endif  // RTW_HAPTICS_FLEX_TISSUE_H_
