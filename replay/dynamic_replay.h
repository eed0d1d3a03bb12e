// Dynamic replay (`rtwin replay --sim`): the joint trajectory of a kinematic
// replay drives the MuJoCo twin through its 1 kHz servo; reports how well the
// simulated tool tips follow the analytic ones, how closed the kinematic loops
// stay, and contacts between the arms and with the box.
#ifndef RTW_REPLAY_DYNAMIC_REPLAY_H_
#define RTW_REPLAY_DYNAMIC_REPLAY_H_

#include <array>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "rtwin/replay/report.h"
#include "rtwin/twin/model.h"

namespace rtw::replay {

struct ArmSimResult {
  bool active = false;
  int samples = 0;                   // control steps compared
  double tip_rms = 0, tip_max = 0;   // |simulated - analytic tool tip| (m), all samples
  // Samples whose command the servo clamped to the MJCF joint ranges (the
  // twin cannot follow them there), and the tip error over the others.
  int clamped_samples = 0;
  int reachable_samples = 0;
  double tip_rms_reachable = 0, tip_max_reachable = 0;  // m
  // Samples where a geom of this arm touches a rigid body (the other arm, the
  // box, its own links, the needle, the laparoscope; tissue contacts do not
  // count): the twin stops where the recorded motion went through something.
  // The tip error over the reachable samples free of such contact.
  int contact_samples = 0;
  int free_samples = 0;
  double tip_rms_free = 0, tip_max_free = 0;  // m
  double max_equality_residual = 0;  // largest loop residual (m or rad)
};

// Control steps (1 ms each) in which a geom of one arm touches a rigid body,
// by what it touches (a step may count under several kinds; `any` once).
struct ContactSteps {
  int any = 0;
  int self = 0;       // two of the arm's own links (self-contact)
  int other_arm = 0;  // the other arm
  int box = 0;        // the box (walls, floor)
  int other = 0;      // anything else rigid: the needle, the laparoscope, the world
};

struct SimResult {
  std::array<ArmSimResult, 2> arms;  // indexed by Arm
  double duration = 0;               // simulated seconds
  int steps = 0;
  // Control steps with a contact between the two arms, and between an arm and
  // the box (walls, floor); first times, -1 if never.
  int arm_arm_contact_steps = 0, arm_box_contact_steps = 0;
  double first_arm_arm_contact = -1, first_arm_box_contact = -1;
  std::array<ContactSteps, 2> contact_steps;  // indexed by Arm; active arms only
  // Set when a MuJoCo warning or an unstable state stopped the run: the
  // figures above then cover the steps before it (steps, duration up to it).
  std::optional<twin::Fault> fault;
};

// Simulates one trial's replay in `scene` (its arms are `left_`/`right_`).
// The twin's ports must be those the replay used (within 1 mm and 1e-3 rad);
// otherwise throws rtw::OptionError naming the field `sim` (of
// ReplayRunOptions, replay/run.h); an unreachable first sample throws
// std::invalid_argument (twin::Simulate). A MuJoCo warning or unstable state stops the run: the
// result then holds the figures up to it and `fault` (never a silent success).
SimResult SimulateTrial(const std::string& scene, const TrialResult& trial);

// The "sim" object of a trial in report.json, with "complete" and, after a
// fault, "fault": {"time_s", "cause"} (docs/formats.md).
nlohmann::json SimToJson(const SimResult& result);

// The terminal line of a trial's contacts, from its "sim" object (the same
// numbers, in control steps of 1 ms): between the arms, with the box, and per
// arm any contact, self-contacts, box and other rigid bodies.
std::string SimContactLine(const std::string& trial, const nlohmann::json& sim);

}  // namespace rtw::replay

#endif  // RTW_REPLAY_DYNAMIC_REPLAY_H_
