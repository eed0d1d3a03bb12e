// The multirate haptic loop of thesis 6.2 and 6.5 (Fig. 6.1 (d)) over a
// nonlinear lumped element tissue: the full model is updated at a slow model
// rate (one linearly implicit Euler step per update, the step a model too
// heavy for 1 kHz can afford); between updates the haptic loop at 1 kHz
// outputs the last full force held (zoh), low-pass filtered (lpf), or
// corrected by a low-order linear model rebuilt at each update around the
// full model's state (local: BuildLocalModel; reduced: a given reduced model,
// e.g. the balanced truncation of the rest linearisation). The reference is
// the same full model stepped at the haptic rate. The instrument drives the
// contact node along a smooth indentation with a tangential wiggle.
#ifndef RTW_HAPTICS_MULTIRATE_H_
#define RTW_HAPTICS_MULTIRATE_H_

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "rtwin/haptics/lem.h"
#include "rtwin/haptics/linear_model.h"
#include "rtwin/haptics/local_model.h"

namespace rtw::haptics {

// The full nonlinear model's mutable state: positions and velocities (dim*n).
struct LemState {
  Eigen::VectorXd x, v;
};
LemState RestState(const LemMesh& mesh);

// One linearly implicit Euler step of length h with the contact node moved to
// p_contact (dim) over the step; fixed nodes stay at rest. Returns the force
// of the tissue on the instrument (the internal force on the contact node, N)
// at the end of the step. Sparse factorisation: O(nodes) per step.
Eigen::VectorXd StepLem(const LemMesh& mesh, int contact, const Eigen::VectorXd& p_contact,
                        double h, LemState* state);
// The tissue force on the instrument at the current state.
Eigen::VectorXd ContactForce(const LemMesh& mesh, int contact, const LemState& state);

enum class MultirateParadigm { kZoh, kLpf, kLocal, kReduced };
// "zoh", "lpf", "local", "reduced"; throws std::invalid_argument otherwise.
MultirateParadigm ParseMultirateParadigm(const std::string& s);
std::string ToString(MultirateParadigm p);

struct MultirateOptions {
  double haptic_rate_hz = 1000.0;
  double model_rate_hz = 20.0;
  MultirateParadigm paradigm = MultirateParadigm::kLocal;
  LocalModelOptions local;                // for kLocal
  const TissueLti* reduced = nullptr;     // for kReduced (inputs/outputs as the full model)
  // Stimulus: indentation (along -normal) depth(t) = r(t) (depth + amplitude
  // sin 2 pi f t), r a 0.25 s smooth ramp; tangential offset tangential_m
  // sin(2 pi 0.7 f t).
  double depth_m = 3e-3, amplitude_m = 2e-3, frequency_hz = 2.0, tangential_m = 1e-3;
  double duration_s = 2.0;
  Eigen::Vector2d normal = Eigen::Vector2d(0, 1);  // outward surface normal (2-D)
  bool push_only = true;  // thesis 6.5: no pulling force from the tissue
};
void ValidateMultirateOptions(const MultirateOptions& o);  // throws "field: ..."

struct MultirateRun {
  std::vector<double> time_s;
  std::vector<Eigen::Vector2d> position_m;    // contact node displacement
  std::vector<Eigen::Vector2d> reference_n;   // full model at the haptic rate
  std::vector<Eigen::Vector2d> multirate_n;   // the paradigm's haptic output
  std::vector<Eigen::Vector2d> model_n;       // the slow full model's last force
  double snr_normal_db = 0, lag_normal_ms = 0, snr_tangential_db = 0, lag_tangential_ms = 0;
  int full_updates = 0;
  int local_states = 0;  // order of the intersample model (0 for zoh/lpf)
  int linearizations = 0;   // flex reduced: linearisations of the 1 kHz pad
  int rejected_linearizations = 0;  // of those, not stable enough to reduce (the last model kept)
  double linearize_s = 0;   // their mean CPU time with the reduction (also in full_update_s)
  double full_update_s = 0, haptic_step_s = 0, reference_step_s = 0;  // mean wall times
};

// 2-D meshes. progress(done, total) is called now and then when given.
MultirateRun RunMultirate(const LemMesh& mesh, int contact, const MultirateOptions& o,
                          const std::function<void(int, int)>& progress = {});

}  // namespace rtw::haptics

#endif  // RTW_HAPTICS_MULTIRATE_H_
