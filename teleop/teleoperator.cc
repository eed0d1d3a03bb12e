#include "rtwin/teleop/teleoperator.h"

namespace rtw::teleop {

std::uint64_t MixSeed(std::uint64_t seed, std::uint64_t salt) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (salt + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

ScanPlan MakeScanPlan(const Vec3& tip0_W, const Vec3& surface_W, const Vec3& axis_W, double half_length,
                      int direction) {
  const Vec3 up(0.0, 0.0, 1.0);
  const Vec3 from_W = surface_W - direction * half_length * axis_W;
  const Vec3 to_W = surface_W + direction * half_length * axis_W;
  const Vec3 side = up.cross(axis_W).normalized();
  const Vec3 above_W = from_W + 0.010 * up;
  const Vec3 way_W = 0.5 * (tip0_W + above_W) + 0.015 * side + 0.008 * up;
  return ScanPlan{tip0_W, way_W, above_W, from_W, to_W};
}

std::string TeleoperatorFailure(const MasterSide& master, double t, const Vec3& tip_W, const Vec3& env_force_W,
                                double max_tracking_error, double max_force) {
  const TeleoperatorPeriod& p = master.last();
  const Vec3& x_m = master.master_position();
  if ((tip_W - p.command_prev_W).norm() > max_tracking_error) {
    return "unstable: the probe is more than " + std::to_string(kMm * max_tracking_error) +
           " mm from its command at t = " + std::to_string(t) + " s";
  }
  if (env_force_W.norm() > max_force || p.hand_force.norm() > max_force) {
    return "unstable: force beyond " + std::to_string(max_force) + " N at t = " + std::to_string(t) + " s";
  }
  if (!x_m.allFinite() || x_m.norm() > 0.5) return "unstable: the master diverged at t = " + std::to_string(t) + " s";
  return {};
}

Teleoperator::Teleoperator(const Model& model, const TeleoperatorOptions& o, std::uint64_t seed,
                           const Vec3& neutral_W, const Vec3& tip0_W, const ScanPlan& plan_W)
    : bilateral_(model, o.controller, o.gains, o.bilateral, MixSeed(seed, 1)),
      sensor_(o.sensor, MixSeed(seed, 2)),
      clutch_(o.scale) {
  clutch_.Engage(Vec3::Zero(), neutral_W);
  auto m = [&](const Vec3& p) { return clutch_.ToMaster(p); };
  operator_.emplace(o.op,
                    ScanPlan{m(plan_W.start), m(plan_W.waypoint), m(plan_W.above), m(plan_W.scan_from),
                             m(plan_W.scan_to)},
                    MixSeed(seed, 4));
  bilateral_.Reset(m(tip0_W));
}

const TeleoperatorPeriod& Teleoperator::Step(double t, const Vec3& tip_W, const Vec3& env_force_W) {
  last_.sensed_force = sensor_.Update(t, env_force_W);
  last_.phase = operator_->Phase(t);
  const Vec3 intent = operator_->IntentForce(t, last_hand_force_, clutch_.ToMaster(tip_W));
  last_.master_W = clutch_.ToSlave(bilateral_.master_position());
  last_.command_prev_W = clutch_.ToSlave(bilateral_.slave_position());
  bilateral_.Step(t, intent, env_force_W, last_.sensed_force);
  last_hand_force_ = bilateral_.hand_force();
  last_.hand_force = last_hand_force_;
  last_.command_W = clutch_.ToSlave(bilateral_.slave_position());
  return last_;
}

}  // namespace rtw::teleop
