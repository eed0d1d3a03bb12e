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
// of mjData, mj_copyData), or a balanced truncation of the pad's 1 kHz
// dynamics (reduced): the pad linearised at the slow model's state with
// mjd_transitionFD (FlexPad::Linearize), reduced through the bilinear
// transform (ReduceFlexLinearization) and run at the haptic rate on the
// displacement since the update. The linearisation costs 2 nv + 3 steps of
// the 1 kHz pad (0.7 s of CPU for the 294-dof pad, and about 1 s more for
// the reduction), so it is rebuilt every few updates (FlexReducedOptions),
// or once.
#ifndef RTW_EXPERIMENTS_FLEX_TISSUE_H_
#define RTW_EXPERIMENTS_FLEX_TISSUE_H_

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <mujoco/mujoco.h>

#include "rtwin/control/state_space.h"
#include "rtwin/haptics/multirate.h"
#include "rtwin/haptics/paradigms.h"
#include "rtwin/twin/model.h"

namespace rtw::experiments {

// The pad's geometry and material. Defaults: the training box's former,
// trilinear pad (CHANGELOG.md; 8 x 8 x 2 trilinear cells, 2 vertices
// per cell in the plane, 17 x 17 x 3 = 867 vertices, 294 dofs, 24 x 24 x 10
// mm, 57.6 g; the scene's is now 3 x 3 x 1 quadratic cells, 150 dofs, 20 mm).
// The haptics studies (docs/haptics.md) were measured on this pad and keep it. cells = 12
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
// The pad's size is bounded by what MuJoCo compiles and steps in bounded
// work: its compile time grows with the square of the trilinear nodes
// ((cells + 1)^2 x 3; 16 cells, 867 nodes, take about 10 s here), the 1 kHz
// step with the vertices (about 2 us per vertex; the default pad's 867
// vertices 1.8 ms; docs/benchmarks.md).
inline constexpr int kMaxFlexPadCells = 16;
inline constexpr int kMaxFlexPadGrid = 49;  // vertices per side: cells x vertices_per_cell <= 48
// A run steps the pad at most this many vertex-steps (vertices x steps; the
// default pad for 57 s at 1 kHz, about two minutes here).
inline constexpr double kMaxFlexPadVertexSteps = 5e7;
int FlexPadVertices(const FlexPadOptions& o);
void ValidateFlexPadOptions(const FlexPadOptions& o);  // throws OptionError naming the field
// OptionError "duration" when stepping the pad for duration_s at rate_hz
// exceeds kMaxFlexPadVertexSteps.
void CheckFlexPadWork(const FlexPadOptions& o, double duration_s, double rate_hz);

// The model of the pad and the probe, with the given timestep, as an mjSpec
// (the pad by twin::AddTrilinearGrid). The contact is the scene pad's
// (solref 0.002 s, ratio 1) as direct stiffness and damping, so that it does
// not soften with the timestep, with an impedance rising from 0.5 at touch to
// 0.999 at 0.1 mm (the scene pad's is 0.99 from zero penetration, which
// chattered on unloading). Throws std::invalid_argument naming the option.
twin::SpecPtr FlexPadSpec(const FlexPadOptions& o, double timestep_s);

// The pad's one-step map linearised at an operating point (state x*, probe
// at p*), a discrete system at the pad's timestep h:
//   x[k+1] = A x[k] + B u[k],  y[k] = C x[k] + D u[k],
// x = the deviation of the pad's vertex dofs and velocities (2 nv, MuJoCo's
// tangent-space convention, as mjd_transitionFD), u = the probe's
// displacement from p* (m, world), y = the change of the tissue's force on
// the probe (N, world) in the step (the force of Step). A and C by
// mjd_transitionFD (the force read by the pad's contact sensor); B and D by
// forward differences of the mocap position, which mjd_transitionFD does not
// differentiate. Only the contacts active at the operating point are in it.
struct FlexLinearization {
  control::StateSpace system;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();  // y at the operating point (N)
  int contacts = 0;                                  // probe-pad contacts there
  double cpu_s = 0;                                  // thread CPU time
};

// Balanced truncation of a FlexLinearization: the bilinear image
// (control::BilinearToContinuous) is truncated and transformed back, which is
// the discrete balanced truncation with the same HSVs and bound. order > 0:
// that order (clamped to the non-zero HSVs); 0: the smallest order whose
// bound 2 sum(tail) <= rel_tol * max(|G(1)|, |G(-1)|) (the static and the
// Nyquist gain, lower bounds of the H-inf norm, so the test is conservative).
// A model without contact (C = D = 0) reduces to order 0. A linearisation
// with poles on or outside the unit circle (loading with friction: |z| up to
// 1.005) is reduced as G(rho z) with rho just above its spectral radius, and
// the bound then holds on |z| = rho. A pole beyond |z| = 1.1 is reported
// (ok = false), not reduced.
struct FlexReduction {
  control::StateSpace reduced;  // discrete at the linearisation's timestep
  Eigen::VectorXd hsv;          // all 2 nv, descending
  double error_bound = 0;       // 2 sum of the discarded HSVs (N/m)
  double gain = 0;              // max(|G(1)|, |G(-1)|, and |G(rho)| when shifted) (N/m)
  double shift = 1;             // rho: 1, or just above the spectral radius
  double spectral_radius = 0;   // of the full linearisation
  int full_order = 0;
  double cpu_s = 0;
  // False when a pole lies beyond |z| = 1.1 (contacts switched on or off
  // within a finite-difference step): nothing was reduced (reduced = D).
  bool ok = true;
};
FlexReduction ReduceFlexLinearization(const FlexLinearization& lin, int order, double rel_tol);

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
  // The linearisation of one Step to p from the current state (above), on a
  // scratch copy; the state is unchanged.
  FlexLinearization Linearize(const Eigen::Vector3d& p, double eps = 1e-6);
  // Copies the state (positions, velocities, warm start, probe, time) of a
  // pad of the same options, e.g. a pad with another timestep. Throws
  // std::invalid_argument when the pads differ in size.
  void CopyStateFrom(const FlexPad& other);
  int vertices() const { return model_->nflexvert; }
  int dofs() const { return model_->nv; }
  double timestep() const { return model_->opt.timestep; }
  const mjModel* model() const { return model_.get(); }
  const mjData* data() const { return data_.get(); }

 private:
  // The scratch data at the current state with the probe at q.
  mjData* ScratchAt(const Eigen::Vector3d& q);

  twin::ModelPtr model_;
  twin::DataPtr data_, scratch_;
  int geom_ = -1, flex_ = -1, mocap_ = -1, sensor_adr_ = -1;
};

// The reduced paradigm's settings: the 1 kHz pad is linearised at the first
// update with the probe in contact and again every relinearize_every updates
// (0: never again), then reduced to `order` (0: by rel_tol).
struct FlexReducedOptions {
  int order = 0;
  double rel_tol = 1e-3;
  int relinearize_every = 5;
  int settle_steps = 10;  // 1 kHz steps from the slow pad's state before linearising
};
// Throws rtw::OptionError naming the field ("rel_tol: must be in (0, 1) ...").
void ValidateFlexReducedOptions(const FlexReducedOptions& o);

// The force model a teleoperation controller queries at the haptic rate:
// Step(p) once per haptic period with the instrument's position returns the
// force to display. Inside, the slow pad steps every haptic_rate/model_rate
// calls and the paradigm fills the periods between (zoh, lpf, local,
// reduced: FlexReducedOptions).
class FlexMultirateModel {
 public:
  FlexMultirateModel(const FlexPadOptions& pad, double haptic_rate_hz, double model_rate_hz,
                     haptics::MultirateParadigm paradigm, const FlexReducedOptions& reduced = {});
  Eigen::Vector3d Step(const Eigen::Vector3d& p);
  int updates() const { return updates_; }
  const Eigen::Vector3d& model_force() const { return f_model_; }
  const FlexPad& pad() const { return slow_; }
  double update_cpu_s() const { return update_s_; }  // thread CPU time in the updates, total
  // reduced: linearisations so far, their CPU time with the reductions
  // (total, also in update_cpu_s), and the last one's orders and bound.
  int linearizations() const { return linearizations_; }
  int rejected_linearizations() const { return rejected_; }  // not stable enough (FlexReduction::ok)
  double linearize_cpu_s() const { return linearize_s_; }
  int reduced_order() const { return reduced_.states(); }
  const FlexReduction* last_reduction() const { return last_.full_order > 0 ? &last_ : nullptr; }

 private:
  void Relinearize(const Eigen::Vector3d& p);

  FlexPad slow_;
  std::unique_ptr<FlexPad> fast_;  // reduced: the pad at the haptic rate, linearised
  FlexReducedOptions reduced_options_;
  control::StateSpace reduced_;
  FlexReduction last_;
  Eigen::VectorXd z_;
  bool linearized_in_contact_ = false;
  int linearizations_ = 0, since_linearization_ = 0, rejected_ = 0;
  double linearize_s_ = 0;
  haptics::MultirateParadigm paradigm_;
  int per_update_ = 1, n_ = 0, updates_ = 0;
  Eigen::Vector3d f_model_ = Eigen::Vector3d::Zero(), p_update_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d k_ = Eigen::Matrix3d::Zero();
  std::vector<haptics::Butterworth2> lpf_;
  double update_s_ = 0;
};

// The stimulus of RunMultirate on the pad: the sphere starts touching the
// surface at its centre and indents along -z with o's depth, amplitude,
// frequency and tangential (x) motion. Runs the 1 kHz reference once and
// every paradigm in `paradigms` alongside; forces are stored as
// (tangential x, normal z). progress(done, total) as RunMultirate.
std::vector<haptics::MultirateRun> RunFlexMultirate(const FlexPadOptions& pad, const haptics::MultirateOptions& o,
                                           const std::vector<haptics::MultirateParadigm>& paradigms,
                                           const std::function<void(int, int)>& progress = {},
                                           const FlexReducedOptions& reduced = {});

}  // namespace rtw::experiments

#endif  // RTW_EXPERIMENTS_FLEX_TISSUE_H_
