#include "rtwin/replay/placement.h"

#include <cmath>
#include <set>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/json_file.h"
#include "rtwin/src/se3.h"

namespace rtw::replay {
namespace {

using nlohmann::json;


Arm ArmFromWord(const json& j, const std::string& source, const std::string& field) {
  if (j == "left") return Arm::kLeft;
  if (j == "right") return Arm::kRight;
  JsonFieldError(source, field, "expected \"left\" or \"right\", got " + JsonPreview(j));
}

// Smallest rotation taking unit a onto unit b.
Eigen::Matrix3d Align(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
}

}  // namespace

Placement DefaultPlacement() {
  Placement p;
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    p.arms[static_cast<int>(arm)].X_SF = PortFrameInTarget(arm);
  }
  return p;
}

Placement JigsawsPlacement() {
  // R_SX = Rz(14.01) Ry(0.78) Rx(-150.13) deg: the rows x_S = (0.970, 0.203,
  // -0.132), y_S = (0.242, -0.843, 0.480), z_S = (-0.014, -0.498, -0.867) in X.
  static const json kJson = json::parse(R"json({
    "comment": "JIGSAWS: both tips in one camera-like frame (docs/replay.md)",
    "limits": "as_built",
    "X_SX": {"p": [0, 0, 0], "rpy_deg": [-150.13, 0.78, 14.01]},
    "streams": {
      "left": {"centre": {"mode": "translate", "point": [-0.025, 0, 0.02]}},
      "right": {"centre": {"mode": "translate", "point": [0.025, 0, 0.02]}}
    },
    "arms": {
      "left": {"stream": "left", "X_tool_E": {"p": [0, 0, -0.05], "rpy_deg": [180, 0, 0]}},
      "right": {"stream": "right", "X_tool_E": {"p": [0, 0, -0.05], "rpy_deg": [180, 0, 0]}}
    }
  })json");
  return PlacementFromJson(kJson, kJigsawsPlacementSource);
}

json PoseToJson(const Pose<double>& X) {
  json R = json::array();
  for (int r = 0; r < 3; ++r) R.push_back({X.R(r, 0), X.R(r, 1), X.R(r, 2)});
  return {{"p", {X.p.x(), X.p.y(), X.p.z()}}, {"R", R}};
}

Pose<double> PoseFromJson(const json& j, const std::string& source,
                          const std::string& field) {
  JsonObject(j, source, field);
  JsonRejectUnknown(j, {"p", "R", "q", "rpy_deg"}, source, field);
  Pose<double> X;
  if (j.contains("p")) X.p = JsonVector3(j["p"], source, JsonFieldPath(field, "p"));
  const int rotations = j.contains("R") + j.contains("q") + j.contains("rpy_deg");
  if (rotations > 1) JsonFieldError(source, field, "give at most one of R, q, rpy_deg");
  if (j.contains("R")) {
    const json& R = j["R"];
    const std::string f = JsonFieldPath(field, "R");
    if (!R.is_array() || R.size() != 3) {
      JsonFieldError(source, f, "expected 3 rows of 3 numbers (row-major), got " + JsonPreview(R));
    }
    for (int r = 0; r < 3; ++r) {
      X.R.row(r) = JsonVector3(R[r], source, fmt::format("{}[{}]", f, r)).transpose();
    }
    const double error = (X.R.transpose() * X.R - Eigen::Matrix3d::Identity()).norm();
    if (error > 1e-6 || X.R.determinant() < 0) {
      JsonFieldError(source, f,
           fmt::format("not a rotation: |R^T R - I| = {:.3g}, det = {:.6g}", error,
                       X.R.determinant()));
    }
  } else if (j.contains("q")) {
    const json& q = j["q"];
    const std::string f = JsonFieldPath(field, "q");
    if (!q.is_array() || q.size() != 4) {
      JsonFieldError(source, f, "expected [w, x, y, z], got " + JsonPreview(q));
    }
    Eigen::Quaterniond quat(JsonNumber(q[0], source, f + "[0]"), JsonNumber(q[1], source, f + "[1]"),
                            JsonNumber(q[2], source, f + "[2]"), JsonNumber(q[3], source, f + "[3]"));
    if (std::abs(quat.norm() - 1.0) > kQuaternionNormTolerance) {
      JsonFieldError(source, f, fmt::format("quaternion norm {:.9g} is off unit by more than {:g}",
                                  quat.norm(), kQuaternionNormTolerance));
    }
    X.R = quat.normalized().toRotationMatrix();
  } else if (j.contains("rpy_deg")) {
    const Eigen::Vector3d rpy = JsonVector3(j["rpy_deg"], source, JsonFieldPath(field, "rpy_deg")) * kDeg;
    X.R = RotZ(rpy.z()) * RotY(rpy.y()) * RotX(rpy.x());
  }
  return X;
}

Placement PlacementFromJson(const json& j, const std::string& source) {
  Placement p = DefaultPlacement();
  p.source = source;
  JsonObject(j, source, "(top level)");
  // "provenance": a placement_best.json of `rtwin ports` (src/base/provenance.h).
  JsonRejectUnknown(j, {"comment", "units", "limits", "X_SX", "streams", "arms", "provenance"}, source, "");
  if (j.contains("limits")) {
    const json& l = j["limits"];
    if (l == "geometry") {
      p.limits.reset();
    } else if (l == "as_built") {
      p.limits = LimitSet::kAsBuilt;
    } else if (l == "next_generation") {
      p.limits = LimitSet::kNextGeneration;
    } else {
      JsonFieldError(source, "limits",
           "expected \"as_built\", \"next_generation\" or \"geometry\", got " + JsonPreview(l));
    }
  }
  if (j.contains("X_SX")) p.X_SX = PoseFromJson(j["X_SX"], source, "X_SX");
  if (j.contains("streams")) {
    for (const auto& [name, s] : JsonObject(j["streams"], source, "streams").items()) {
      const std::string path = "streams." + name;
      JsonObject(s, source, path);
      JsonRejectUnknown(s, {"comment", "X_SX", "centre"}, source, path);
      StreamPlacement sp;
      if (s.contains("X_SX")) sp.X_SX = PoseFromJson(s["X_SX"], source, path + ".X_SX");
      if (s.contains("centre")) {
        const std::string cp = path + ".centre";
        const json& c = JsonObject(s["centre"], source, cp);
        JsonRejectUnknown(c, {"mode", "point", "arm", "spin_deg"}, source, cp);
        if (!c.contains("mode")) JsonFieldError(source, cp + ".mode", "missing");
        if (c["mode"] == "translate") {
          sp.centring.mode = Centring::Mode::kTranslate;
        } else if (c["mode"] == "port") {
          sp.centring.mode = Centring::Mode::kPort;
        } else if (c["mode"] == "none") {
          sp.centring.mode = Centring::Mode::kNone;
        } else {
          JsonFieldError(source, cp + ".mode",
               "expected \"none\", \"translate\" or \"port\", got " + JsonPreview(c["mode"]));
        }
        if (c.contains("point")) sp.centring.point = JsonVector3(c["point"], source, cp + ".point");
        if (c.contains("arm")) sp.centring.arm = ArmFromWord(c["arm"], source, cp + ".arm");
        if (c.contains("spin_deg")) {
          sp.centring.spin = JsonNumber(c["spin_deg"], source, cp + ".spin_deg") * kDeg;
        }
        if (sp.centring.mode == Centring::Mode::kPort && !c.contains("arm")) {
          JsonFieldError(source, cp + ".arm", "missing (mode \"port\" needs the arm whose port to use)");
        }
      }
      p.streams[name] = sp;
    }
  }
  if (j.contains("arms")) {
    const json& arms = JsonObject(j["arms"], source, "arms");
    JsonRejectUnknown(arms, {"left", "right"}, source, "arms");
    for (Arm arm : {Arm::kLeft, Arm::kRight}) {
      if (!arms.contains(ArmName(arm))) continue;
      const std::string path = std::string("arms.") + ArmName(arm);
      const json& a = JsonObject(arms[ArmName(arm)], source, path);
      JsonRejectUnknown(a, {"comment", "stream", "X_SF", "X_tool_E", "enabled"}, source, path);
      ArmPlacement& ap = p.arms[static_cast<int>(arm)];
      if (a.contains("stream")) {
        if (!a["stream"].is_string() || a["stream"].get<std::string>().empty()) {
          JsonFieldError(source, path + ".stream", "expected a stream name, got " + JsonPreview(a["stream"]));
        }
        ap.stream = a["stream"].get<std::string>();
      }
      if (a.contains("X_SF")) ap.X_SF = PoseFromJson(a["X_SF"], source, path + ".X_SF");
      if (a.contains("X_tool_E")) {
        const json& t = a["X_tool_E"];
        if (t == "tip") {
          ap.X_tool_E.reset();
        } else if (t == "identity") {
          ap.X_tool_E = Pose<double>::Identity();
        } else {
          ap.X_tool_E = PoseFromJson(t, source, path + ".X_tool_E");
        }
      }
      if (a.contains("enabled")) {
        if (!a["enabled"].is_boolean()) {
          JsonFieldError(source, path + ".enabled", "expected true or false, got " + JsonPreview(a["enabled"]));
        }
        ap.enabled = a["enabled"].get<bool>();
      }
    }
  }
  return p;
}

Placement LoadPlacement(const std::string& path) {
  return PlacementFromJson(ReadJsonFile(path, "placement"), path);
}

std::array<ResolvedArm, 2> ResolvePlacement(const Placement& placement, const Trial& trial,
                                            const SlaveGeometry& geometry) {
  std::array<ResolvedArm, 2> out;
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const ArmPlacement& ap = placement.arms[static_cast<int>(arm)];
    ResolvedArm& r = out[static_cast<int>(arm)];
    r.X_SF = ap.X_SF;
    r.X_tool_E = ap.X_tool_E.value_or(
        Pose<double>::Translation(Eigen::Vector3d(0, 0, geometry.wrist_to_tip)));
    std::string stream = ap.stream;
    if (stream.empty()) {
      stream = trial.format == "dlfd" ? (arm == Arm::kRight ? "arm1" : "arm2") : ArmName(arm);
    }
    r.stream = stream;
    const Stream* s = trial.Find(stream);
    if (s == nullptr) {
      if (!ap.stream.empty() && ap.enabled) {
        std::string have;
        for (const Stream& t : trial.streams) have += (have.empty() ? "" : ", ") + t.name;
        JsonFieldError(placement.source, std::string("arms.") + ArmName(arm) + ".stream",
             fmt::format("stream '{}' is not in trial {} (it has: {})", stream, trial.name,
                         have));
      }
      continue;
    }
    r.active = ap.enabled && !s->t.empty();
    const auto it = placement.streams.find(stream);
    const StreamPlacement sp = it == placement.streams.end() ? StreamPlacement{} : it->second;
    r.X_SX = sp.X_SX.value_or(placement.X_SX);
    if (sp.centring.mode == Centring::Mode::kNone || s->t.empty()) continue;
    Eigen::Vector3d mean_X = Eigen::Vector3d::Zero();
    for (const Pose<double>& X : s->X) mean_X += X.p;
    mean_X /= static_cast<double>(s->X.size());
    if (sp.centring.mode == Centring::Mode::kTranslate) {
      r.X_SX.p = sp.centring.point - r.X_SX.R * mean_X;
    } else {
      // Remote centre of motion at the port, aimed at the point.
      const Pose<double> X_SF_c = placement.arms[static_cast<int>(sp.centring.arm)].X_SF;
      const Eigen::Vector3d aim_F = X_SF_c.inverse() * sp.centring.point;
      if (mean_X.norm() < 1e-9 || aim_F.norm() < 1e-9) {
        JsonFieldError(placement.source, "streams." + stream + ".centre",
             "mode \"port\" needs the mean tracked position and the point away from the "
             "tracker origin and the port");
      }
      const Eigen::Vector3d v = aim_F.normalized();
      const Eigen::Matrix3d R_FX =
          Eigen::AngleAxisd(sp.centring.spin, v).toRotationMatrix() *
          Align(mean_X.normalized(), v);
      r.X_SX = X_SF_c * Pose<double>::Make(R_FX, Eigen::Vector3d::Zero());
    }
  }
  return out;
}

json ResolvedToJson(const ResolvedArm& arm) {
  return {{"active", arm.active},
          {"stream", arm.stream},
          {"X_SX", PoseToJson(arm.X_SX)},
          {"X_SF", PoseToJson(arm.X_SF)},
          {"X_tool_E", PoseToJson(arm.X_tool_E)}};
}

}  // namespace rtw::replay
