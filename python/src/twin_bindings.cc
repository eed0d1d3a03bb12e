// rtwin.Twin: a MuJoCo scene of the twin (twin/, mjcf/rtw/) stepped at the
// model's time step with rtwin's 1 kHz PID servo on every arm; the state as
// numpy views into mjData. The same MJCF file (Twin.model_path) loads in the
// official `mujoco` Python package.
//
// Actuated joints of an arm, in this order everywhere: l1, l2, l3 (m), t6,
// m5, m6 (rad), grip (jaw opening, m).
#include <array>
#include <cmath>
#include <functional>
#include <span>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <mujoco/mujoco.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include "python/src/bindings.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/servo.h"
#include "rtwin/twin/simulation.h"
#include "rtwin/twin/stepping_loop.h"

namespace rtw::python {
namespace {

using namespace rtw::twin;  // NOLINT: this file binds that library

using Actuated7 = nb::ndarray<const double, nb::shape<7>, nb::device::cpu>;

// `what` names the argument in errors: every entry must be finite.
ActuatedJoints FromArray(const Actuated7& a, const std::string& what) {
  for (std::size_t i = 0; i < 7; ++i) {
    if (!std::isfinite(a(i))) {
      throw std::invalid_argument(fmt::format("{}: entry {} is not finite ({})", what, i, a(i)));
    }
  }
  ActuatedJoints q;
  q.l = {a(0), a(1), a(2)};
  q.t6 = a(3);
  q.m5 = a(4);
  q.m6 = a(5);
  q.grip = a(6);
  return q;
}

std::vector<double> ToVector(const ActuatedJoints& q) {
  return {q.l[0], q.l[1], q.l[2], q.t6, q.m5, q.m6, q.grip};
}

std::vector<double> PoseRow(const Pose<double>& X) {
  const Eigen::Quaterniond q = QuaternionFromRotation(X.R);
  return {X.p.x(), X.p.y(), X.p.z(), q.w(), q.x(), q.y(), q.z()};
}

Pose<double> SitePose(const mjData* d, int site) {
  Eigen::Matrix3d R;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R(r, c) = d->site_xmat[9 * site + 3 * r + c];
  }
  return Pose<double>::Make(R, Eigen::Vector3d(d->site_xpos[3 * site], d->site_xpos[3 * site + 1],
                                               d->site_xpos[3 * site + 2]));
}

// The controller behind Twin: the targets set from Python (set_target), or,
// while step() runs with a Python callback, the callback's answer once per
// control period (the GIL is taken only for that call).
class PyController : public Controller {
 public:
  explicit PyController(std::size_t arms) : targets_(arms) {}
  std::vector<ServoTarget>& targets() { return targets_; }
  void set_callback(nb::handle self, nb::handle callback) {
    self_ = self;
    callback_ = callback;
  }
  void Update(const mjModel*, const mjData*, double t, std::span<ServoTarget> targets) override;
  // Arm index of a name, -1 when the model has no such arm; the names.
  std::function<int(const std::string&)> find;
  std::function<std::string()> names;

 private:
  std::vector<ServoTarget> targets_;
  nb::handle self_, callback_;
};

// Actuated joints (7,) from any float array-like (a list, a numpy array);
// `what` names the argument in errors, with the shape expected.
ActuatedJoints FromObject(const nb::handle& o, const std::string& what) {
  Actuated7 a;
  nb::object array;  // a converted list, alive while `a` views it
  bool ok = !nb::isinstance<nb::str>(o) && nb::try_cast<Actuated7>(o, a);
  if (!ok && !nb::isinstance<nb::str>(o) && PySequence_Check(o.ptr())) {
    // A list or tuple of 7 numbers, as numpy reads it (a nested or ragged one fails the shape).
    try {
      array = nb::module_::import_("numpy").attr("asarray")(o, nb::arg("dtype") = "float64");
      ok = nb::try_cast<Actuated7>(array, a);
    } catch (const nb::python_error&) {
      ok = false;
    }
  }
  if (!ok) {
    throw nb::type_error(
        fmt::format("{}: expected a float array of shape (7,) (l1, l2, l3, t6, m5, m6, grip), got {}",
                    what, DescribeArgument(o))
            .c_str());
  }
  return FromArray(a, what);
}

void PyController::Update(const mjModel*, const mjData*, double t,
                          std::span<ServoTarget> targets) {
  if (callback_.is_valid() && !callback_.is_none()) {
    nb::gil_scoped_acquire acquire;
    const nb::object answer = callback_(t, self_);
    if (!answer.is_none()) {
      if (!nb::isinstance<nb::dict>(answer)) {
        throw nb::type_error(fmt::format("controller: returned {}; expected None or a dict {{arm: "
                                         "position (7,) | (position (7,), velocity (7,))}}",
                                         DescribeArgument(answer))
                                 .c_str());
      }
      // Every entry checked before any target changes: a bad answer leaves
      // the targets as they were.
      std::vector<std::pair<int, ServoTarget>> set;
      for (const auto& [key, value] : nb::cast<nb::dict>(answer)) {
        if (!nb::isinstance<nb::str>(key)) {
          throw nb::type_error(fmt::format("controller: a key of its dict is {}; the keys are arm names "
                                           "(str: {})",
                                           DescribeArgument(key), names())
                                   .c_str());
        }
        const std::string arm = nb::cast<std::string>(key);
        const int k = find(arm);
        if (k < 0) {
          throw std::invalid_argument(
              fmt::format("controller: arm '{}' is not in the model (its arms: {})", arm, names()));
        }
        const std::string what = fmt::format("controller: arm '{}'", arm);
        if (nb::isinstance<nb::tuple>(value)) {
          const nb::tuple pv = nb::cast<nb::tuple>(value);
          if (pv.size() != 2) {
            throw std::invalid_argument(fmt::format(
                "{}: expected position (7,) or a pair (position (7,), velocity (7,)), got a tuple of {}",
                what, pv.size()));
          }
          set.emplace_back(k, ServoTarget{FromObject(pv[0], what + " position"),
                                          FromObject(pv[1], what + " velocity")});
        } else {
          set.emplace_back(k, ServoTarget{FromObject(value, what + " position"), ActuatedJoints{}});
        }
      }
      for (const auto& [k, target] : set) targets_[k] = target;
    }
  }
  for (std::size_t k = 0; k < targets.size(); ++k) targets[k] = targets_[k];
}

class Twin {
 public:
  explicit Twin(const std::string& path) : path_(path) {
    InstallWarningHandler();
    model_ = LoadModel(path);
    data_ = MakeData(model_.get());
    scratch_ = MakeData(model_.get());
    // Start at the scene's `home` keyframe (nothing touching) where there is
    // one: at qpos0 the arms' tools meet at the target, and the two arms'
    // geoms collide.
    const int home = mj_name2id(model_.get(), mjOBJ_KEY, "home");
    if (home >= 0) mj_resetDataKeyframe(model_.get(), data_.get(), home);
    for (const std::string& prefix : ArmPrefixes(model_.get())) {
      arms_.push_back(BindArm(model_.get(), prefix));
      geometries_.push_back(GeometryFromModel(model_.get(), arms_.back()));
    }
    controller_ = std::make_unique<PyController>(arms_.size());
    controller_->find = [this](const std::string& arm) { return Find(arm); };
    controller_->names = [this] { return ArmNames(); };
    for (std::size_t k = 0; k < arms_.size(); ++k) {
      controller_->targets()[k].position = ActuatedFromQpos(arms_[k], data_->qpos);
    }
    mj_forward(model_.get(), data_.get());
    loop_ = std::make_unique<SteppingLoop>(model_.get(), data_.get(), arms_, controller_.get());
  }

  const std::string& path() const { return path_; }
  const mjModel* model() const { return model_.get(); }
  mjData* data() { return data_.get(); }
  double loop_time() const { return loop_->time(); }

  std::vector<std::string> arm_names() const {
    std::vector<std::string> out;
    for (const ArmBinding& a : arms_) out.push_back(Name(a));
    return out;
  }

  // The arm at rest at the given actuated values (others keep theirs), every
  // constraint satisfied; the servo holds there, the loop's clock and
  // integrators restart.
  void Reset(const std::string& arm, const nb::handle& joints) {
    const int k = Index(arm);
    const ActuatedJoints q = FromObject(joints, "joints");
    const Status s =
        FullQpos(model_.get(), scratch_.get(), arms_[k], geometries_[k], q, data_->qpos);
    if (s != Status::kOk) {
      throw std::invalid_argument(
          fmt::format("arm '{}': joints are not reachable: {}", Name(arms_[k]), StatusWord(s)));
    }
    mju_zero(data_->qvel, model_->nv);
    controller_->targets()[k] = ServoTarget{q, ActuatedJoints{}};
    mj_forward(model_.get(), data_.get());
    loop_->StartHere();
  }

  void SetTarget(const std::string& arm, const nb::handle& position, const nb::handle& velocity) {
    const int k = Index(arm);
    controller_->targets()[k] = ServoTarget{
        FromObject(position, "position"),
        velocity.is_none() ? ActuatedJoints{} : FromObject(velocity, "velocity")};
  }

  // n control periods of the stepping loop (twin/stepping_loop.h); with a
  // callback, it gives the targets each period. Called without the GIL.
  void Step(int n, nb::handle self, nb::handle callback) {
    if (n < 0) throw std::invalid_argument(fmt::format("n: must be >= 0 (got {})", n));
    if (stepping_) throw std::runtime_error("step: called from inside a controller callback");
    stepping_ = true;
    controller_->set_callback(self, callback);
    struct Done {
      Twin* t;
      ~Done() {
        t->stepping_ = false;
        t->controller_->set_callback(nb::handle(), nb::handle());
      }
    } done{this};
    for (int i = 0; i < n; ++i) loop_->Step();
    // Positions, sites and sensors of the new qpos (mj_step leaves those of
    // the previous one); the next mj_step recomputes them all the same.
    if (n > 0) mj_forward(model_.get(), data_.get());
  }

  std::vector<double> Actuated(const std::string& arm) const {
    return ToVector(ActuatedFromQpos(arms_[Index(arm)], data_->qpos));
  }
  std::vector<double> Target(const std::string& arm) const {
    return ToVector(controller_->targets()[Index(arm)].position);
  }
  std::vector<double> Error(const std::string& arm) const {
    const TrackingError& e = loop_->errors()[Index(arm)];
    return std::vector<double>(e.begin(), e.end());
  }
  std::vector<double> Site(const std::string& arm, bool tip) const {
    const ArmBinding& a = arms_[Index(arm)];
    return PoseRow(SitePose(data_.get(), tip ? a.site_tip : a.site_wrist));
  }
  const SlaveGeometry& Geometry(const std::string& arm) const { return geometries_[Index(arm)]; }

 private:
  static std::string Name(const ArmBinding& a) {
    if (a.prefix.empty()) return "arm";
    return a.prefix.substr(0, a.prefix.size() - 1);  // "left_" -> "left"
  }
  int Find(const std::string& arm) const {
    for (std::size_t k = 0; k < arms_.size(); ++k) {
      if (Name(arms_[k]) == arm) return static_cast<int>(k);
    }
    return -1;
  }
  std::string ArmNames() const {
    std::string names;
    for (const ArmBinding& a : arms_) names += (names.empty() ? "" : ", ") + Name(a);
    return names;
  }
  int Index(const std::string& arm) const {
    const int k = Find(arm);
    if (k < 0) throw std::invalid_argument(fmt::format("arm '{}': the model has {}", arm, ArmNames()));
    return k;
  }

  std::string path_;
  ModelPtr model_;
  DataPtr data_, scratch_;
  std::vector<ArmBinding> arms_;
  std::vector<SlaveGeometry> geometries_;
  std::unique_ptr<PyController> controller_;
  std::unique_ptr<SteppingLoop> loop_;
  bool stepping_ = false;
};

// A getter of a writable view of an mjData array (size from mjModel), owned
// by the Twin object it is read from.
auto StateView(mjtNum* mjData::*field, mjtSize mjModel::*size) {
  return [field, size](nb::handle self) {
    Twin& t = nb::cast<Twin&>(self);
    return nb::ndarray<nb::numpy, double>(t.data()->*field,
                                          {static_cast<size_t>(t.model()->*size)}, self);
  };
}

}  // namespace

void BindTwin(nb::module_& m) {
  nb::class_<Twin>(m, "Twin",
                   "A MuJoCo scene of the twin (mjcf/rtw/) stepped with rtwin's PID servo on "
                   "every arm. Actuated joints are (7,) arrays l1, l2, l3 (m), t6, m5, m6 "
                   "(rad), grip (m). MuJoCo warnings and unstable states raise "
                   "SimulationError.")
      .def(nb::init<const std::string&>(), nb::arg("path"),
           "Compiles the MJCF at `path` (ValueError with MuJoCo's message when it does not "
           "load) and binds its arms ('arm' alone, 'left'/'right' in the scenes); the state "
           "starts at the model's `home` keyframe where it has one (qpos0 otherwise), the "
           "servo holding there.")
      .def_prop_ro("model_path", &Twin::path,
                   "The MJCF file: `mujoco.MjModel.from_xml_path(twin.model_path)` loads the "
                   "same model in the official mujoco package.")
      .def_prop_ro("arms", &Twin::arm_names)
      .def_prop_ro("time", [](Twin& t) { return t.data()->time; }, "Simulated time (s).")
      .def_prop_ro("timestep", [](Twin& t) { return t.model()->opt.timestep; }, "s")
      .def_prop_ro("nq", [](Twin& t) { return t.model()->nq; })
      .def_prop_ro("nv", [](Twin& t) { return t.model()->nv; })
      .def_prop_ro("qpos", StateView(&mjData::qpos, &mjModel::nq), nb::rv_policy::automatic,
                   "mjData.qpos (nq,), a writable view (same layout as mujoco.MjData.qpos).")
      .def_prop_ro("qvel", StateView(&mjData::qvel, &mjModel::nv), nb::rv_policy::automatic,
                   "mjData.qvel (nv,), a writable view.")
      .def_prop_ro("ctrl", StateView(&mjData::ctrl, &mjModel::nu), nb::rv_policy::automatic,
                   "mjData.ctrl (nu,), the last actuator commands, a writable view.")
      .def("reset", &Twin::Reset, nb::arg("arm"), nb::arg("joints"),
           "Puts `arm` at rest at the actuated joints (7,) with every constraint satisfied "
           "(analytic kinematics); the servo holds there.")
      .def("set_target", &Twin::SetTarget, nb::arg("arm"), nb::arg("position"),
           nb::arg("velocity") = nb::none(),
           "Servo targets of `arm`: position (7,) and optional velocity feed-forward (7,).")
      .def(
          "step",
          [](nb::handle self, int n, nb::handle controller) {
            Twin& t = nb::cast<Twin&>(self);
            if (!controller.is_none() && !PyCallable_Check(controller.ptr())) {
              throw nb::type_error(
                  "controller: expected None or a callable controller(t, twin) returning None or "
                  "a dict {arm: position (7,) | (position, velocity)}");
            }
            nb::gil_scoped_release release;
            t.Step(n, self, controller);
          },
          nb::arg("n") = 1, nb::arg("controller") = nb::none(),
          "n control periods of the twin's stepping loop (twin/stepping_loop.h), each: "
          "heartbeat and watchdog, the targets, rtwin's PID servo on every arm, mj_step; then "
          "mj_forward, so poses and sensors belong to the new state. `controller`: a Python "
          "callable controller(t, twin) called once per period (t: s since the twin was "
          "loaded or last reset) returning None (keep the targets) or a dict {arm: position "
          "(7,) or (position, velocity)}. The GIL is released between callbacks.")
      .def_prop_ro("loop_time", &Twin::loop_time,
                   "s since the twin was loaded or last reset (the controller's t).")
      .def("target", [](const Twin& t, const std::string& arm) { return TakeVector(t.Target(arm)); },
           nb::arg("arm"), "The arm's current servo position target (7,).")
      .def("actuated", [](const Twin& t, const std::string& arm) { return TakeVector(t.Actuated(arm)); },
           nb::arg("arm"), "The arm's actuated joints (7,) read from qpos.")
      .def("tracking_error",
           [](const Twin& t, const std::string& arm) { return TakeVector(t.Error(arm)); },
           nb::arg("arm"),
           "Servo error (target - measured) of the last step (7,): legs (m), t6, wrist motors "
           "1-3 (rad).")
      .def("wrist_pose",
           [](const Twin& t, const std::string& arm) { return TakeVector(t.Site(arm, false)); },
           nb::arg("arm"), "Wrist-centre site in the world (7,): x, y, z (m), qw, qx, qy, qz.")
      .def("tip_pose",
           [](const Twin& t, const std::string& arm) { return TakeVector(t.Site(arm, true)); },
           nb::arg("arm"), "Grasper-tip site in the world (7,).")
      .def("geometry", &Twin::Geometry, nb::arg("arm"),
           "The arm's kinematic geometry read back from the compiled model (a Geometry).");
}

}  // namespace rtw::python
