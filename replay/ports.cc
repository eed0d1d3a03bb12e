#include "rtwin/replay/ports.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "rtwin/src/base/parallel.h"
#include "rtwin/src/se3.h"

namespace rtw::replay {
namespace {

bool Better(const PortScore& a, const PortScore& b) {
  if (a.reachable_fraction != b.reachable_fraction) {
    return a.reachable_fraction > b.reachable_fraction;
  }
  return a.min_normalized_margin > b.min_normalized_margin;
}

std::vector<PortSpec> Candidates(Arm arm, const PortSearchOptions& o) {
  const PortSpec base = DefaultPortSpec(arm);
  std::vector<PortSpec> out;
  for (double el : o.elevations) {
    for (double az : o.azimuth_offsets) {
      if (el < 1e-9 && az != o.azimuth_offsets.front()) continue;  // the pole: one azimuth
      for (double d : o.distances) {
        for (double tilt : o.tilts) {
          const int dirs = tilt > 0 ? std::max(1, o.tilt_directions) : 1;
          for (int k = 0; k < dirs; ++k) {
            PortSpec s;
            s.elevation = el;
            s.azimuth = base.azimuth + (el < 1e-9 ? 0.0 : az);
            s.distance = d;
            s.tilt = tilt;
            s.tilt_direction = 2.0 * kPi * k / dirs;
            out.push_back(s);
          }
        }
      }
    }
  }
  return out;
}

Stream Subsample(const Stream& s, int stride) {
  Stream out;
  out.name = s.name;
  for (std::size_t i = 0; i < s.t.size(); i += stride) {
    out.t.push_back(s.t[i]);
    out.X.push_back(s.X[i]);
  }
  return out;
}

}  // namespace

Pose<double> PortFrame(const PortSpec& s, Arm arm) {
  const Eigen::Vector3d p =
      s.distance * Eigen::Vector3d(std::sin(s.elevation) * std::cos(s.azimuth),
                                   std::sin(s.elevation) * std::sin(s.azimuth),
                                   std::cos(s.elevation));
  const double side = arm == Arm::kLeft ? 1.0 : -1.0;  // the right arm mirrored
  const auto Frame = [side](const Eigen::Vector3d& z) {
    Eigen::Vector3d x = side * Eigen::Vector3d::UnitY().cross(z);
    x = x.norm() < 1e-9 ? Eigen::Vector3d(side, 0, 0) : x.normalized();
    Eigen::Matrix3d R;
    R.col(0) = x;
    R.col(1) = z.cross(x);
    R.col(2) = z;
    return R;
  };
  const Eigen::Matrix3d R0 = Frame(p.normalized());
  const Eigen::Vector3d u =
      std::cos(s.tilt_direction) * R0.col(0) + std::sin(s.tilt_direction) * R0.col(1);
  const Eigen::Vector3d z = std::cos(s.tilt) * R0.col(2) + std::sin(s.tilt) * u;
  return Pose<double>::Make(Frame(z.normalized()), p);
}

PortSpec DefaultPortSpec(Arm arm) {
  PortSpec s;
  s.elevation = 30.0 * kDeg;
  s.azimuth = arm == Arm::kRight ? 0.0 : kPi;
  s.distance = 0.2;
  return s;
}

PortSearchOptions DefaultPortSearchOptions() {
  PortSearchOptions o;
  for (int e = 0; e <= 60; e += 10) o.elevations.push_back(e * kDeg);
  for (int a = -60; a <= 60; a += 15) o.azimuth_offsets.push_back(a * kDeg);
  o.distances = {0.2};
  o.tilts = {0.0, 10.0 * kDeg};
  return o;
}

std::int64_t PortCandidateCount(const PortSearchOptions& o) {
  return static_cast<std::int64_t>(Candidates(Arm::kRight, o).size()) + 1;
}

void ValidatePortSearchOptions(const PortSearchOptions& o) {
  for (double d : o.distances) {
    if (!(d > 0.02 && d < 2.0)) throw std::invalid_argument("distance: use 0.02..2 m");
  }
  for (double e : o.elevations) {
    if (!(e >= 0 && e <= 85 * kDeg)) throw std::invalid_argument("elevation_deg: use 0..85 deg");
  }
  // Azimuths repeat every turn: a value outside one turn is a slip (a radian
  // given as degrees, say), and a wider grid only searches the same ports again.
  for (double a : o.azimuth_offsets) {
    if (!(a >= -180 * kDeg && a <= 180 * kDeg)) throw std::invalid_argument("azimuth_deg: use -180..180 deg");
  }
  for (double t : o.tilts) {
    if (!(t >= 0 && t <= 60 * kDeg)) throw std::invalid_argument("tilt_deg: use 0..60 deg");
  }
  if (o.tilt_directions < 1 || o.tilt_directions > 72) {
    throw std::invalid_argument("tilt_directions: use 1..72");
  }
  if (o.stride < 0) throw std::invalid_argument("stride: use >= 1 (0: about 20 Hz)");
  if (o.top < 1) throw std::invalid_argument("top: use >= 1");
}

PortSearchResult SearchPorts(const SlaveGeometry& geometry, const Placement& placement,
                             const std::vector<Trial>& trials, const ReplayOptions& replay,
                             const PortSearchOptions& options,
                             std::atomic<std::int64_t>* progress) {
  PortSearchResult result;
  // Subsampled copies of every trial (the search does not need 100 Hz).
  std::vector<Trial> sub = trials;
  for (std::size_t k = 0; k < trials.size(); ++k) {
    for (Stream& s : sub[k].streams) {
      double rate = 20.0;
      if (s.t.size() > 1) rate = (s.t.size() - 1) / (s.t.back() - s.t.front());
      const int stride = options.stride > 0
                             ? options.stride
                             : std::max(1, static_cast<int>(std::lround(rate / 20.0)));
      s = Subsample(s, stride);
    }
  }
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const int a = static_cast<int>(arm);
    std::vector<PortSpec> specs = Candidates(arm, options);
    specs.push_back(DefaultPortSpec(arm));
    std::vector<PortScore> scores(specs.size());
    std::atomic<bool> any{false};
    ParallelFor(static_cast<std::int64_t>(specs.size()), options.jobs, 1,
                [&](std::int64_t begin, std::int64_t end) {
                  for (std::int64_t c = begin; c < end; ++c) {
                    Placement p = placement;
                    p.arms[a].X_SF = PortFrame(specs[c], static_cast<Arm>(a));
                    ArmStats stats;
                    for (const Trial& trial : sub) {
                      const std::array<ResolvedArm, 2> resolved =
                          ResolvePlacement(p, trial, geometry);
                      if (!resolved[a].active) continue;
                      any = true;
                      const Stream* stream = trial.Find(resolved[a].stream);
                      stats.Merge(ReplayStream(geometry, resolved[a], *stream, replay).stats);
                    }
                    PortScore& s = scores[c];
                    s.spec = specs[c];
                    s.X_SF = p.arms[a].X_SF;
                    s.reachable_fraction = stats.reachable_fraction();
                    s.min_normalized_margin = stats.min_normalized_margin;
                    s.samples = stats.samples;
                    s.is_default = c + 1 == static_cast<std::int64_t>(specs.size());
                    if (progress != nullptr) progress->fetch_add(1);
                  }
                });
    std::stable_sort(scores.begin(), scores.end(), Better);
    result.scores[a] = std::move(scores);
    result.searched[a] = any;
  }
  return result;
}

nlohmann::json ToJson(const PortScore& s) {
  const double inf = std::numeric_limits<double>::infinity();
  return {{"elevation_deg", s.spec.elevation / kDeg},
          {"azimuth_deg", s.spec.azimuth / kDeg},
          {"distance", s.spec.distance},
          {"tilt_deg", s.spec.tilt / kDeg},
          {"tilt_direction_deg", s.spec.tilt_direction / kDeg},
          {"X_SF", PoseToJson(s.X_SF)},
          {"reachable_fraction", s.reachable_fraction},
          {"min_normalized_margin",
           std::isfinite(s.min_normalized_margin) && s.min_normalized_margin != inf
               ? nlohmann::json(s.min_normalized_margin)
               : nlohmann::json(nullptr)},
          {"samples", s.samples},
          {"default", s.is_default}};
}

nlohmann::json PortsReportUnits() {
  return {{"arms.*.distance", "m"},
          {"arms.*.min_normalized_margin", "1"},
          {"arms.*.X_SF.R", "1"},
          {"arms.*.X_SF.p", "m"},
          {"grid.distance", "m"},
          {"grid.tilt_directions", "count"}};
}

nlohmann::json PlacementToJson(const Placement& p) {
  nlohmann::json j;
  // A pose's rotation matrix R is unitless, its translation p in m; a
  // centring point in m (docs/formats.md, "Units").
  j["units"] = {{"*R", "1"}, {"*p", "m"}, {"streams.*.centre.point", "m"}};
  if (p.limits) j["limits"] = *p.limits == LimitSet::kAsBuilt ? "as_built" : "next_generation";
  j["X_SX"] = PoseToJson(p.X_SX);
  nlohmann::json streams = nlohmann::json::object();
  for (const auto& [name, s] : p.streams) {
    nlohmann::json o = nlohmann::json::object();
    if (s.X_SX) o["X_SX"] = PoseToJson(*s.X_SX);
    if (s.centring.mode != Centring::Mode::kNone) {
      nlohmann::json c;
      c["mode"] = s.centring.mode == Centring::Mode::kTranslate ? "translate" : "port";
      c["point"] = {s.centring.point.x(), s.centring.point.y(), s.centring.point.z()};
      if (s.centring.mode == Centring::Mode::kPort) {
        c["arm"] = ArmName(s.centring.arm);
        c["spin_deg"] = s.centring.spin / kDeg;
      }
      o["centre"] = c;
    }
    streams[name] = o;
  }
  j["streams"] = streams;
  nlohmann::json arms;
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const ArmPlacement& a = p.arms[static_cast<int>(arm)];
    nlohmann::json o;
    if (!a.stream.empty()) o["stream"] = a.stream;
    o["X_SF"] = PoseToJson(a.X_SF);
    o["X_tool_E"] = a.X_tool_E ? PoseToJson(*a.X_tool_E) : nlohmann::json("tip");
    o["enabled"] = a.enabled;
    arms[ArmName(arm)] = o;
  }
  j["arms"] = arms;
  return j;
}

}  // namespace rtw::replay
