#include "rtwin/experiments/virtual_tissue_trial.h"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/cpu_clock.h"

namespace rtw::experiments {

ProbeArmScene LoadProbeArmScene(const std::filesystem::path& xml) {
  twin::InstallWarningHandler();
  ProbeArmScene s;
  s.path = xml.string();
  s.model = twin::LoadModel(s.path);
  const mjModel* m = s.model.get();
  try {
    const std::string prefix = twin::ProbePrefix(m);
    s.arm = twin::BindArm(m, prefix);
    s.geometry = twin::GeometryFromModel(m, s.arm);
    s.probe = twin::BindProbe(m, prefix);
    s.key_home = twin::RequireId(m, mjOBJ_KEY, "home");
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("{}: not a probe arm: {}", s.path, e.what()));
  }
  return s;
}

void ValidateVirtualTissueTrialOptions(const VirtualTissueTrialOptions& o) {
  auto req = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(what);
  };
  req(std::isfinite(o.surface_below_home) && o.surface_below_home >= 0.0 && o.surface_below_home <= 0.05,
      "surface_below_home: must be in [0, 0.05] m");
  req(std::isfinite(o.stroke_half_length) && o.stroke_half_length >= 0.0 && o.stroke_half_length <= 0.05,
      "stroke_half_length: must be in [0, 0.05] m");
  req(std::isfinite(o.max_tracking_error) && o.max_tracking_error > 0.0, "max_tracking_error: must be > 0");
  req(std::isfinite(o.max_force) && o.max_force > 0.0, "max_force: must be > 0");
}

VirtualTissueTrialController::VirtualTissueTrialController(const ProbeArmScene& scene, const teleop::Model& model,
                                                           ForceEnvironment* environment,
                                                           const VirtualTissueTrialOptions& o,
                                                           const mjData* start_data)
    : scene_(scene), env_(environment), opt_(o), slave_(scene.model.get(), scene.arm, scene.geometry) {
  if (env_ == nullptr) throw std::invalid_argument("VirtualTissueTrialController: no environment");
  ValidateVirtualTissueTrialOptions(o);
  const Eigen::Vector3d tip0 = twin::ProbeTipPosition(scene.probe, start_data);
  surface_W_ = tip0 - o.surface_below_home * Eigen::Vector3d::UnitZ();
  // As in the palpation trial: the master's neutral on the surface centre,
  // the scan along the world x axis.
  teleop_.emplace(model, o, o.seed, surface_W_, tip0,
                  teleop::MakeScanPlan(tip0, surface_W_, Eigen::Vector3d::UnitX(), o.stroke_half_length, +1));
  samples_.reserve(static_cast<std::size_t>(o.op.duration * 1000.0) + 2);
}

void VirtualTissueTrialController::Update(const mjModel* model, const mjData* data, double t,
                                          std::span<twin::ServoTarget> targets) {
  tip_ = twin::ProbeTipPosition(scene_.probe, data);
  const double c0 = ThreadCpuSeconds();
  fe_ = env_->Step(t, tip_ - surface_W_);
  env_cpu_ += ThreadCpuSeconds() - c0;
  const teleop::TeleoperatorPeriod& p = teleop_->Step(t, tip_, fe_);
  if (slave_.Command(model, data, p.command_W, targets) != Status::kOk) ++unreachable_;
  if (failure_.empty()) failure_ = teleop::TeleoperatorFailure(*teleop_, t, tip_, fe_, opt_.max_tracking_error, opt_.max_force);
  samples_.push_back({t, p.phase, p.master_W, p.command_W, tip_, p.hand_force, fe_, p.sensed_force, fe_.norm() > 0.0});
}

void VirtualTissueTrialController::AfterServo(const mjModel* model, mjData* data, double /*t*/) {
  if (!opt_.load_arm) return;
  mju_zero(data->qfrc_applied, model->nv);
  mjtNum force[3] = {fe_.x(), fe_.y(), fe_.z()}, torque[3] = {0, 0, 0}, point[3] = {tip_.x(), tip_.y(), tip_.z()};
  mj_applyFT(model, data, force, torque, point, scene_.probe.body, data->qfrc_applied);
}

VirtualTissueTrialResult RunVirtualTissueTrial(const ProbeArmScene& scene, const teleop::Model& model,
                                               ForceEnvironment* environment, const VirtualTissueTrialOptions& o) {
  const auto w0 = std::chrono::steady_clock::now();
  const double c0 = ThreadCpuSeconds();
  twin::InstallWarningHandler();
  const mjModel* m = scene.model.get();
  twin::DataPtr data = twin::MakeData(m);
  mj_resetDataKeyframe(m, data.get(), scene.key_home);
  mj_forward(m, data.get());
  VirtualTissueTrialController ctrl(scene, model, environment, o, data.get());
  twin::SteppingLoop loop(m, data.get(), {scene.arm}, &ctrl);
  loop.StartHere();
  VirtualTissueTrialResult r;
  r.run = loop.Run(o.op.duration);
  r.simulated = loop.time();
  r.p_WoSurface_W = ctrl.p_WoSurface_W();
  r.samples = ctrl.samples();
  r.unreachable_periods = ctrl.unreachable();
  r.environment_cpu_seconds = ctrl.environment_cpu_seconds();
  r.cpu_seconds = ThreadCpuSeconds() - c0;
  r.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  return r;
}

}  // namespace rtw::experiments
