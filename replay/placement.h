// Placement of a tracked trial in the training box (docs/replay.md):
//
//   X_FE(t) = X_FS * X_SX * X_X,tool(t) * X_tool,E
//
// X_SX: tracker frame X in the suturing frame S (per stream when the streams
// were recorded in different frames, as d-lfd's two dVRK bases are);
// X_SF: port (fulcrum) frame of each arm in S; X_tool,E: the wrist centre E
// in the tracked frame. The placement also says which stream drives which
// arm and which joint-limit set applies.
#ifndef RTW_REPLAY_PLACEMENT_H_
#define RTW_REPLAY_PLACEMENT_H_

#include <array>
#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "rtwin/replay/trial.h"
#include "rtwin/src/geometry.h"
#include "rtwin/src/training_box.h"

namespace rtw::replay {

// How to move a stream recorded elsewhere onto the target.
struct Centring {
  enum class Mode {
    kNone,
    // Keep R_SX; choose p_SX so that the mean tracked position lands on
    // `point` (in S).
    kTranslate,
    // The tracker origin is a remote centre of motion (the dVRK base frame):
    // put it at the port of `arm`, rotated by the smallest rotation that
    // aims the mean tracked position at `point`, then by `spin` (rad) about
    // that aim line.
    kPort,
  };
  Mode mode = Mode::kNone;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // in S (m)
  Arm arm = Arm::kRight;
  double spin = 0;  // rad
};

struct StreamPlacement {
  std::optional<Pose<double>> X_SX;  // default: Placement::X_SX
  Centring centring;
};

struct ArmPlacement {
  // Stream that drives this arm; empty: the format's default (left/right;
  // d-lfd: arm1 drives the right arm (needle), arm2 the left).
  std::string stream;
  Pose<double> X_SF;  // default PortFrameInTarget(arm)
  // nullopt: the tracked frame is the grasper tip T with E's axes, so
  // X_tool,E = [I, (0, 0, wrist_to_tip)].
  std::optional<Pose<double>> X_tool_E;
  bool enabled = true;
};

struct Placement {
  std::string source = "(default placement)";
  Pose<double> X_SX;                               // default for every stream
  std::map<std::string, StreamPlacement> streams;  // per-stream overrides
  std::array<ArmPlacement, 2> arms;                // indexed by Arm
  // The joint-limit set; nullopt: the geometry's own limits (as built for
  // the reference geometry).
  std::optional<LimitSet> limits;
};

// X_SX = I, the training-box ports, tip-frame tools, the geometry's limits.
Placement DefaultPlacement();

// The placement for JIGSAWS trials (docs/replay.md, "The JIGSAWS
// placement"), used when a JIGSAWS trial is replayed without --placement.
// JIGSAWS gives both tool tips in one camera-like frame X (x right, y down,
// z into the scene); R_SX was worked out from sampled JIGSAWS kinematics:
// z_S is minus the bisector of the two tools' mean jaw directions, x_S their
// mirror axis. Each stream is translated so that its mean tip lands 2 cm
// above the target, 5 cm apart (the da Vinci's per-arm offsets in X are
// centimetres); the tool frames are da Vinci tip frames (z along the jaws),
// turned into E as for d-lfd. Source name: kJigsawsPlacementSource.
Placement JigsawsPlacement();
inline constexpr char kJigsawsPlacementSource[] = "(JIGSAWS default)";

// Parses a placement object (schema in docs/replay.md). Unknown fields are
// rejected. Throws std::invalid_argument "source: field 'a.b': what".
Placement PlacementFromJson(const nlohmann::json& json, const std::string& source);
// Reads a placement file; JSON syntax errors name file:line:column.
Placement LoadPlacement(const std::string& path);

// A pose in the placement schema: {"p": [3], "R": [[3],[3],[3]]} (or "q":
// [w, x, y, z], or "rpy_deg": [roll, pitch, yaw] with R = Rz Ry Rx).
nlohmann::json PoseToJson(const Pose<double>& X);
Pose<double> PoseFromJson(const nlohmann::json& json, const std::string& source,
                          const std::string& field);

// The placement applied to one trial: every frame fixed, centring done.
struct ResolvedArm {
  bool active = false;  // false: disabled or its stream is not in the trial
  std::string stream;
  Pose<double> X_SX, X_SF, X_tool_E;
  // X_FE(t) = X_FX * X_X,tool(t) * X_tool,E, with X_FX = X_FS * X_SX.
  Pose<double> X_FX() const { return X_SF.inverse() * X_SX; }
};

// Throws std::invalid_argument when a stream named in the placement is
// missing from the trial while the arm is enabled explicitly.
std::array<ResolvedArm, 2> ResolvePlacement(const Placement& placement,
                                            const Trial& trial,
                                            const SlaveGeometry& geometry);

nlohmann::json ResolvedToJson(const ResolvedArm& arm);

}  // namespace rtw::replay

#endif  // RTW_REPLAY_PLACEMENT_H_
