// A seeded kinematic model of open suturing in the training box, standing in
// for the tracked open-surgery trials of thesis 3.4 (Villanueva's miniBIRD
// recordings are not public). Documented in docs/replay.md.
//
// Task, both hands: the right needle driver picks up a 26 mm semicircular
// needle (radius 26/pi mm) lying on the surface, the left forceps helps load
// it; the driver drives it through entry and exit points 1 cm apart by
// rotating about the needle's centre (supination), the forceps steadies the
// tissue and the needle tip, the driver re-grasps and extracts the needle
// and pulls the suture; then an instrument tie: a surgeon's knot (two wraps)
// and two half hitches (one wrap each, alternating), the forceps wrapping
// the long strand around the driver, the driver pulling the tail through,
// the hands spreading to tighten. Idle rests at the start and the end.
//
// Motion: minimum-jerk moves (durations of human reaches, 0.3-2.5 s, so
// intentional motion stays well below 10 Hz), rotations about the needle
// centre and wraps about the driver tip with minimum-jerk profiles, a slow
// hand drift (a few sinusoids at 0.1-1.5 Hz, ~1 mm, ~1.2 deg RMS; a fifth of
// that while the hands rest), then white tracker noise. Every random choice comes from std::mt19937_64(seed).
//
// Frames: S is the training-box suturing frame of docs/kinematics.md (origin
// at the target, z up, x from the left port to the right one, y away from the
// surgeon along the laparoscope's optical axis). Each target k has a surface
// frame P_k (TargetSurfaceFrame): origin at the target, z the surface normal,
// x along the needle's rotation axis (the incision direction), y the stitch
// direction from entry to exit. Output poses are of the grasper tip T (E's
// axes: -z along the jaws, x the jaw hinge) in X = S.
#ifndef RTW_REPLAY_SYNTHETIC_TRIAL_H_
#define RTW_REPLAY_SYNTHETIC_TRIAL_H_

#include <cstdint>
#include <string>
#include <vector>

#include "rtwin/replay/trial.h"

namespace rtw::replay {

struct SynthOptions {
  std::uint64_t seed = 1;
  int target = 1;                       // 1..6 (kinematics.md)
  double duration = 60.0;               // s; 0: the model's nominal duration
  double rate = 100.0;                  // Hz
  double position_noise = 0.2e-3;       // m, tracker noise (1 sigma per axis)
  double rotation_noise = 0.1 * 3.14159265358979323846 / 180.0;  // rad (1 sigma per axis)
  bool drift = true;                    // slow hand drift
};

// X_SP of target 1..6: 1 horizontal, incision along the optical axis (y_S);
// 2 horizontal, incision across it (x_S); 3 and 4 the same on a surface tilted
// 45 deg towards the surgeon; 5 and 6 as 3, the tilted surface turned -45 and
// +45 deg about the vertical. Throws std::invalid_argument for other numbers.
Pose<double> TargetSurfaceFrame(int target);

// A phase of the task, for plots and tests.
struct SynthPhase {
  std::string name;  // "idle", "pickup", "load", "position", "drive", ...
  double t_start = 0, t_end = 0;
};

struct SynthResult {
  Trial trial;                     // streams "left" and "right", X = S
  std::vector<SynthPhase> phases;  // in time order
  double nominal_duration = 0;     // s, the task at natural speed
};

// Throws std::invalid_argument for a bad target, rate or a duration too
// short for the task (below 0.6 x nominal).
SynthResult SynthesizeTrial(const SynthOptions& options);

}  // namespace rtw::replay

#endif  // RTW_REPLAY_SYNTHETIC_TRIAL_H_
