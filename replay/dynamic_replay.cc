#include "rtwin/replay/dynamic_replay.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/kinematics.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/fault_report.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/simulation.h"

namespace rtw::replay {
namespace {

// 0 for the left arm's bodies, 1 for the right's, 2 for the box, -1 else.
std::vector<int> BodyOwners(const mjModel* m) {
  std::vector<int> owner(m->nbody, -1);
  for (int b = 0; b < m->nbody; ++b) {
    const char* n = mj_id2name(m, mjOBJ_BODY, b);
    const std::string name = n ? n : "";
    if (name.rfind("left_", 0) == 0) owner[b] = 0;
    if (name.rfind("right_", 0) == 0) owner[b] = 1;
    if (name == "box") owner[b] = 2;
  }
  return owner;
}

}  // namespace

SimResult SimulateTrial(const std::string& scene, const TrialResult& trial) {
  twin::ModelPtr model = twin::LoadModel(scene);
  const mjModel* m = model.get();
  twin::DataPtr d = twin::MakeData(m);
  const int key = mj_name2id(m, mjOBJ_KEY, "home");
  if (key >= 0) mj_resetDataKeyframe(m, d.get(), key);
  mj_forward(m, d.get());

  std::vector<twin::ArmBinding> arms;
  std::vector<SlaveGeometry> geometries;
  std::vector<twin::ArmTrajectory> trajectories;
  std::vector<Pose<double>> X_WF;
  std::array<int, 2> index{-1, -1};  // Arm -> position in the vectors
  double t_end = 0;
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const TrialArmResult& r = trial.arms[static_cast<int>(arm)];
    const twin::ArmBinding binding = twin::BindArm(m, std::string(ArmName(arm)) + "_");
    index[static_cast<int>(arm)] = static_cast<int>(arms.size());
    arms.push_back(binding);
    geometries.push_back(twin::GeometryFromModel(m, binding));
    X_WF.push_back(twin::BaseInWorld(m, binding) * geometries.back().X_BF);
    twin::ArmTrajectory traj;
    if (r.placement.active) {
      // The scene's world is the suturing frame S: the ports must agree.
      const Pose<double>& X_SF = r.placement.X_SF;
      if ((X_SF.p - X_WF.back().p).norm() > 1e-3 ||
          RotationDistance(X_SF.R, X_WF.back().R) > 1e-3) {
        throw OptionError(
            "sim", fmt::format(
                       "the {} port of the placement is not the scene's ({} differs by {:.1f} mm): "
                       "the twin's ports are fixed in {}",
                       ArmName(arm), trial.name, 1e3 * (X_SF.p - X_WF.back().p).norm(), scene));
      }
      const ArmReplay& rp = r.replay;
      for (std::size_t i = 0; i < rp.t.size(); ++i) {
        if (!Solved(rp.status[i])) continue;
        twin::JointSample js;
        js.t = rp.t[i] - rp.t.front();
        js.q = twin::ActuatedFromIk(rp.q[i]);
        if (!traj.samples.empty() && js.t <= traj.samples.back().t) continue;
        traj.samples.push_back(js);
      }
      if (!traj.samples.empty()) t_end = std::max(t_end, traj.samples.back().t);
    }
    trajectories.push_back(traj);
  }

  SimResult result;
  const std::vector<int> owner = BodyOwners(m);
  std::vector<std::optional<std::array<double, 3>>> warm(arms.size());
  std::vector<double> sum2(arms.size(), 0.0), sum2_reachable(arms.size(), 0.0),
      sum2_free(arms.size(), 0.0);
  std::array<bool, 2> touching{false, false};  // by Arm, at the current step
  twin::SimulationOptions options;
  options.duration = t_end;
  mjData* data = d.get();
  int last_step_checked = -1;
  int steps_recorded = 0;  // completed steps (counted once per step, below)
  const auto record = [&](const twin::ArmStepRecord& rec) {
        const int k = rec.arm;
        const Arm arm = k == index[0] ? Arm::kLeft : Arm::kRight;
        ArmSimResult& a = result.arms[static_cast<int>(arm)];
        // Contacts, once per step (before the arms' records of the step use them).
        const int step = static_cast<int>(std::lround(rec.t / m->opt.timestep));
        if (step != last_step_checked) {
          last_step_checked = step;
          ++steps_recorded;
          bool arm_arm = false, arm_box = false;
          touching = {false, false};
          std::array<bool, 2> self{false, false}, box{false, false}, other{false, false};
          for (int c = 0; c < data->ncon; ++c) {
            const mjContact& con = data->contact[c];
            const int g1 = con.geom[0], g2 = con.geom[1];
            if (g1 < 0 || g2 < 0) continue;  // flex contacts: tissue, not the box
            if (con.dist > con.includemargin) continue;  // found ahead, no force
            const int o1 = owner[m->geom_bodyid[g1]], o2 = owner[m->geom_bodyid[g2]];
            const bool arm1 = o1 == 0 || o1 == 1, arm2 = o2 == 0 || o2 == 1;
            arm_arm = arm_arm || (arm1 && arm2 && o1 != o2);
            arm_box = arm_box || (o1 == 2 && arm2) || (o2 == 2 && arm1);
            if (arm1 && arm2 && o1 == o2) self[o1] = true;
            for (const auto& [a, b] : {std::pair{o1, o2}, std::pair{o2, o1}}) {
              if (a != 0 && a != 1) continue;
              touching[a] = true;
              if (b == 2) box[a] = true;
              if (b == -1) other[a] = true;
            }
          }
          if (arm_arm) {
            if (result.arm_arm_contact_steps++ == 0) result.first_arm_arm_contact = rec.t;
          }
          if (arm_box) {
            if (result.arm_box_contact_steps++ == 0) result.first_arm_box_contact = rec.t;
          }
          for (int o = 0; o < 2; ++o) {
            if (trajectories[index[o]].samples.empty()) continue;  // not replayed
            ContactSteps& cs = result.contact_steps[o];
            cs.any += touching[o];
            cs.self += self[o];
            cs.other_arm += arm_arm;
            cs.box += box[o];
            cs.other += other[o];
          }
        }
        if (!trajectories[k].samples.empty()) {
          a.active = true;
          // The analytic tool tip of the commanded joints at this time.
          const twin::ServoTarget target = twin::SampleTrajectory(trajectories[k], rec.t);
          FkOptions fk_options;
          fk_options.check_limits = false;
          fk_options.warm_start = warm[k];
          const FkSolution<double> fk =
              SolveFk(geometries[k], target.position.l, target.position.t6,
                      target.position.m5, target.position.m6, fk_options);
          if (fk.status == Status::kOk) {
            warm[k] = std::array<double, 3>{fk.q.t[0], fk.q.t[1], fk.q.t[2]};
            const Eigen::Vector3d tip = (X_WF[k] * TipPose(geometries[k], fk.X_FE)).p;
            const double* p = data->site_xpos + 3 * arms[k].site_tip;
            const double e = (Eigen::Vector3d(p[0], p[1], p[2]) - tip).norm();
            sum2[k] += e * e;
            a.tip_max = std::max(a.tip_max, e);
            ++a.samples;
            // The servo clamps commands beyond the joint ranges: those samples
            // measure the ranges, not the tracking.
            twin::ActuatedJoints clamped = target.position;
            if (twin::ClampToRanges(m, arms[k], &clamped) != 0) {
              ++a.clamped_samples;
            } else {
              sum2_reachable[k] += e * e;
              a.tip_max_reachable = std::max(a.tip_max_reachable, e);
              ++a.reachable_samples;
              if (!touching[static_cast<int>(arm)]) {
                sum2_free[k] += e * e;
                a.tip_max_free = std::max(a.tip_max_free, e);
                ++a.free_samples;
              }
            }
            if (touching[static_cast<int>(arm)]) ++a.contact_samples;
          }
          a.max_equality_residual = std::max(a.max_equality_residual, rec.equality_residual);
        }
      };
  // A fault stops the run; the figures so far are kept (never a silent
  // success: the caller sees `fault`).
  twin::SimulationSummary summary;
  try {
    summary = twin::Simulate(m, data, arms, geometries, trajectories, options, record);
  } catch (const twin::SimulationError& e) {
    result.fault = e.fault();
  }
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    ArmSimResult& a = result.arms[static_cast<int>(arm)];
    const int k = index[static_cast<int>(arm)];
    if (a.samples > 0) a.tip_rms = std::sqrt(sum2[k] / a.samples);
    if (a.reachable_samples > 0) a.tip_rms_reachable = std::sqrt(sum2_reachable[k] / a.reachable_samples);
    if (a.free_samples > 0) a.tip_rms_free = std::sqrt(sum2_free[k] / a.free_samples);
  }
  if (result.fault) {
    result.steps = steps_recorded;  // the steps completed before the fault
    result.duration = result.steps * m->opt.timestep;
  } else {
    result.steps = summary.steps;
    result.duration = t_end;
  }
  return result;
}

nlohmann::json SimToJson(const SimResult& r) {
  nlohmann::json arms = nlohmann::json::object();
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const ArmSimResult& a = r.arms[static_cast<int>(arm)];
    if (!a.active) {
      arms[ArmName(arm)] = {{"active", false}};
      continue;
    }
    arms[ArmName(arm)] = {{"active", true},
                          {"samples", a.samples},
                          {"tip_error_rms", a.tip_rms},
                          {"tip_error_max", a.tip_max},
                          {"clamped_samples", a.clamped_samples},
                          {"reachable_samples", a.reachable_samples},
                          {"tip_error_rms_reachable", a.tip_rms_reachable},
                          {"tip_error_max_reachable", a.tip_max_reachable},
                          {"contact_samples", a.contact_samples},
                          {"free_samples", a.free_samples},
                          {"tip_error_rms_free", a.tip_rms_free},
                          {"tip_error_max_free", a.tip_max_free},
                          {"max_equality_residual", a.max_equality_residual}};
    const ContactSteps& c = r.contact_steps[static_cast<int>(arm)];
    arms[ArmName(arm)]["contact_steps"] = {{"any", c.any},
                                           {"self", c.self},
                                           {"other_arm", c.other_arm},
                                           {"box", c.box},
                                           {"other", c.other}};
  }
  // Field -> unit; the tip errors of every arm block are m.
  const nlohmann::json units = {{"duration", "s"},
                                {"tip_error_*", "m"},
                                {"max_equality_residual",
                                 "largest |efc_pos| of the arm's equality rows: m (connect rows) or "
                                 "rad (angular joint couplings), the row's own unit"},
                                {"contacts.first_arm_arm", "s"},
                                {"contacts.first_arm_box", "s"},
                                {"steps", "control steps (1 ms)"},
                                {"*_samples", "control steps (1 ms) of the arm compared"},
                                {"contacts.*_steps", "control steps (1 ms)"},
                                {"arms.*.contact_steps", "control steps (1 ms)"}};
  nlohmann::json j = {{"units", units},
                      {"duration", r.duration},
                      {"steps", r.steps},
                      {"arms", arms},
                      {"contacts",
                       {{"arm_arm_steps", r.arm_arm_contact_steps},
                        {"arm_box_steps", r.arm_box_contact_steps},
                        {"first_arm_arm", r.first_arm_arm_contact},
                        {"first_arm_box", r.first_arm_box_contact}}}};
  twin::MarkCompletion(&j, r.fault);
  return j;
}

std::string SimContactLine(const std::string& trial, const nlohmann::json& sim) {
  const nlohmann::json& c = sim.at("contacts");
  std::string out = fmt::format(
      "sim {}: {} control steps (1 ms); contact steps: arm-arm {}, arm-box {}", trial,
      sim.at("steps").get<int>(), c.at("arm_arm_steps").get<int>(),
      c.at("arm_box_steps").get<int>());
  for (Arm arm : {Arm::kLeft, Arm::kRight}) {
    const nlohmann::json& a = sim.at("arms").at(ArmName(arm));
    if (!a.at("active").get<bool>()) continue;
    const nlohmann::json& s = a.at("contact_steps");
    out += fmt::format("; {} any {} (self {}, other arm {}, box {}, other {})", ArmName(arm),
                       s.at("any").get<int>(), s.at("self").get<int>(),
                       s.at("other_arm").get<int>(), s.at("box").get<int>(),
                       s.at("other").get<int>());
  }
  return out + "\n";
}

}  // namespace rtw::replay
