#include "rtwin/twin/stepping_loop.h"

#include <cassert>
#include <cmath>
#include <stdexcept>

#include "rtwin/src/demand.h"
#include "rtwin/twin/model.h"

namespace rtw::twin {

SteppingLoop::SteppingLoop(const mjModel* model, mjData* data, std::vector<ArmBinding> arms,
                           Controller* controller, LoopOptions options)
    : model_(model),
      data_(data),
      arms_(std::move(arms)),
      controller_(controller),
      options_(options),
      servo_states_(arms_.size()),
      targets_(arms_.size()),
      errors_(arms_.size()) {
  if (model_ == nullptr || data_ == nullptr || controller_ == nullptr) {
    throw std::invalid_argument("SteppingLoop: model, data and controller must not be null");
  }
  for (const ArmBinding& arm : arms_) {
    RTW_DEMAND_MSG(arm.BelongsTo(model_), "SteppingLoop: an arm binding of another model");
  }
  StartHere();
}

StartStatus SteppingLoop::StartAtRest(const std::vector<SlaveGeometry>& geometries,
                                      const std::vector<ActuatedJoints>& start) {
  if (geometries.size() != arms_.size() || start.size() != arms_.size()) {
    throw std::invalid_argument("SteppingLoop::StartAtRest: one geometry and start per arm");
  }
  DataPtr scratch = MakeData(model_);
  for (std::size_t k = 0; k < arms_.size(); ++k) {
    const Status s = FullQpos(model_, scratch.get(), arms_[k], geometries[k], start[k],
                              data_->qpos);
    if (s != Status::kOk) return {s, static_cast<int>(k)};
    targets_[k] = ServoTarget{start[k], ActuatedJoints{}};
  }
  mju_zero(data_->qvel, model_->nv);
  mj_forward(model_, data_);
  StartHere();
  return {};
}

void SteppingLoop::StartHere() {
  t0_ = data_->time;
  steps_ = 0;
  watchdog_ = Watchdog{};
  watchdog_.timeout = options_.watchdog_timeout;
  watchdog_.period = model_->opt.timestep;  // the timeout counts control periods
  watchdog_.last_heartbeat = data_->time;
  for (ServoState& s : servo_states_) s = ServoState{};
  fault_.reset();
}

void SteppingLoop::Control() {
  if (fault_) throw SimulationError(*fault_);
  const double t = time();
  if (t < options_.heartbeat_stop_at) Heartbeat(&watchdog_, data_->time);
  WatchdogExpired(&watchdog_, data_->time);
  controller_->Update(model_, data_, t, std::span<ServoTarget>(targets_));
  const double dt = model_->opt.timestep;
  for (std::size_t k = 0; k < arms_.size(); ++k) {
    errors_[k] = ServoUpdate(model_, data_, arms_[k], options_.servo, targets_[k], dt,
                             &servo_states_[k]);
  }
  if (watchdog_.tripped) {
    CutPower(model_, data_);
  } else {
    controller_->AfterServo(model_, data_, t);
  }
}

void SteppingLoop::Advance() {
  if (fault_) throw SimulationError(*fault_);
  // MuJoCo resets data->time with the state after a bad qpos/qvel/qacc: the
  // time of the failed step is taken before it.
  const double t = time() + model_->opt.timestep;
  try {
    StepChecked(model_, data_);
  } catch (const SimulationError& e) {
    fault_ = Fault{t, e.fault().cause};
    throw SimulationError(*fault_);
  }
  ++steps_;
}

void SteppingLoop::StepUntil(double t) {
  const double half = 0.5 * model_->opt.timestep;
  while (time() < t - half) Step();
}

const char* StopReasonName(StopReason reason) {
  switch (reason) {
    case StopReason::kReachedEnd: return "reached_end";
    case StopReason::kControllerStop: return "controller_stop";
    case StopReason::kFault: return "fault";
  }
  return "?";
}

RunStatus SteppingLoop::Run(double t_end, const StepObserver& after_step) {
  const double half = 0.5 * model_->opt.timestep;
  try {
    while (time() < t_end - half) {
      Step();
      if (after_step) after_step();
      std::string stop = controller_->StopRequest();
      if (!stop.empty()) return {StopReason::kControllerStop, time(), std::move(stop)};
    }
  } catch (const SimulationError& e) {
    // The loop keeps the fault; MuJoCo may have reset data->time with the
    // state, so the time is the fault's.
    return {StopReason::kFault, fault_ ? fault_->time_s : time(), e.what()};
  }
  return {StopReason::kReachedEnd, time(), {}};
}

}  // namespace rtw::twin
