// The simulated indentation rig: a MuJoCo flexcomp pressed by a plate or punch.
#include "rtwin/calibration/tissue.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "rtwin/src/se3.h"
#include "rtwin/twin/flex_grid.h"
#include "rtwin/twin/model.h"

namespace rtw::calibration {
namespace {

using Clock = std::chrono::steady_clock;

using twin::SpecPtr;

// Node joints of an interpolated flexcomp, named in the spec so that
// equalities can refer to them: "<body>_x", "_y", "_z".
struct NodeJoint {
  std::string name;
  Eigen::Vector3d pos;  // node position at qpos0 (world)
  int axis = 0;         // 0 x, 1 y, 2 z
};

std::vector<NodeJoint> NameNodeJoints(mjSpec* spec) {
  std::vector<NodeJoint> out;
  for (mjsElement* e = mjs_firstElement(spec, mjOBJ_JOINT); e != nullptr;
       e = mjs_nextElement(spec, e)) {
    mjsJoint* j = mjs_asJoint(e);
    mjsBody* body = mjs_getParent(e);
    const std::string bname = mjs_getString(mjs_getName(body->element));
    int axis = 0;
    for (int k = 1; k < 3; ++k) {
      if (std::abs(j->axis[k]) > std::abs(j->axis[axis])) axis = k;
    }
    NodeJoint n;
    n.axis = axis;
    n.name = bname + "_" + "xyz"[axis];
    n.pos = Eigen::Vector3d(body->pos[0], body->pos[1], body->pos[2]);
    mjs_setName(e, n.name.c_str());
    out.push_back(n);
  }
  return out;
}

void AddJointEquality(mjSpec* spec, const std::string& name, const std::string& joint,
                      double timestep) {
  mjsEquality* e = mjs_addEquality(spec, nullptr);
  mjs_setName(e->element, name.c_str());
  e->type = mjEQ_JOINT;
  e->objtype = mjOBJ_JOINT;
  mjs_setString(e->name1, joint.c_str());
  for (double& d : e->data) d = 0;
  e->solref[0] = 2 * timestep;  // as stiff as the step allows
  e->solref[1] = 1;
  e->solimp[0] = 0.99;
  e->solimp[1] = 0.999;
  e->solimp[2] = 1e-4;
}

struct Rig {
  twin::ModelPtr model;
  std::vector<int> driven;    // equality ids that impose -delta (top plate / punch)
  std::vector<int> driven_q;  // qpos addresses of the driven node joints
  std::vector<int> base_q;    // qpos addresses of bottom node z joints (compression)
};

Rig BuildRig(const TissueRig& r, const TissueMaterial& m) {
  if (!(m.young > 0) || !(m.poisson > -1 && m.poisson < 0.5) || !(m.damping >= 0)) {
    throw std::invalid_argument(fmt::format(
        "tissue material out of range: young {} Pa (> 0), poisson {} (-1..0.5), damping {} s",
        m.young, m.poisson, m.damping));
  }
  double z_top = 0, z_bottom = 0, half = 0;
  twin::SpecPtr spec(mj_makeSpec());
  mjs_setString(spec->modelname, "rtw_tissue_rig");
  spec->option.timestep = r.timestep;
  spec->option.integrator = mjINT_DISCRETE;
  for (double& g : spec->option.gravity) g = 0;
  mjsBody* world = mjs_findBody(spec.get(), "world");
  twin::TrilinearGrid grid;
  twin::NodeSelector pinned;
  if (r.test == TissueTest::kCompression) {
    if (!(r.height > 0) || !(r.diameter > 0)) throw std::invalid_argument("bad specimen size");
    // Square prism with the cylinder's cross-section area, one trilinear
    // cell (MuJoCo's default) on a 5 x 5 x 5 vertex grid.
    const double side = std::sqrt(kPi) * r.diameter / 2;
    half = side / 2;
    z_bottom = 0;
    z_top = r.height;
    grid.name = "specimen";
    grid.vertices = {5, 5, 5};
    grid.cells = {0, 0, 0};
    grid.spacing_m = Eigen::Vector3d(side / 4, side / 4, r.height / 4);
    grid.center_m = Eigen::Vector3d(0, 0, r.height / 2);
    grid.radius_m = 0.05 * std::min(side, r.height) / 4;
    grid.mass_kg = r.density * side * side * r.height;
  } else {
    if (!(r.pad_size > r.punch_size) || !(r.pad_thickness > 0) || r.cells_xy < 2 ||
        r.cells_z < 1) {
      throw std::invalid_argument("bad indentation rig");
    }
    // The pad bonded at its bottom, two vertices per cell and axis.
    const int nxy = 2 * r.cells_xy + 1, nz = 2 * r.cells_z + 1;
    half = r.punch_size / 2;
    z_top = 0;
    z_bottom = -r.pad_thickness;
    grid.name = "pad";
    grid.vertices = {nxy, nxy, nz};
    grid.cells = {r.cells_xy, r.cells_xy, r.cells_z};
    grid.spacing_m = Eigen::Vector3d(r.pad_size / (nxy - 1), r.pad_size / (nxy - 1), r.pad_thickness / (nz - 1));
    grid.center_m = Eigen::Vector3d(0, 0, -r.pad_thickness / 2);
    grid.radius_m = 0.05 * r.pad_thickness / (nz - 1);
    grid.mass_kg = r.density * r.pad_size * r.pad_size * r.pad_thickness;
    pinned = [](int, int, int k) { return k == 0; };
  }
  twin::InstallWarningHandler();
  mjsFlex* flex = twin::AddTrilinearGrid(spec.get(), world, grid, pinned);
  flex->young = m.young;
  flex->poisson = m.poisson;
  flex->damping = m.damping;
  flex->contype = 0;
  flex->conaffinity = 0;
  const std::vector<NodeJoint> nodes = NameNodeJoints(spec.get());
  const double tol = 1e-9;
  std::vector<std::string> driven, base;
  for (const NodeJoint& n : nodes) {
    const bool top = std::abs(n.pos.z() - z_top) < tol;
    const bool bottom = std::abs(n.pos.z() - z_bottom) < tol;
    if (r.test == TissueTest::kCompression) {
      if (n.axis == 2 && top) driven.push_back(n.name);
      if (n.axis == 2 && bottom) base.push_back(n.name);
      // Rigid-body modes in the plane of the plates: pin one bottom corner
      // in x and y and the next along x in y.
      const bool corner = bottom && n.pos.x() < -half + tol && n.pos.y() < -half + tol;
      const bool next = bottom && n.pos.x() > half - tol && n.pos.y() < -half + tol;
      if ((corner && n.axis != 2) || (next && n.axis == 1)) {
        AddJointEquality(spec.get(), "fix_" + n.name, n.name, r.timestep);
      }
    } else if (n.axis == 2 && top && std::abs(n.pos.x()) < half + tol &&
               std::abs(n.pos.y()) < half + tol) {
      driven.push_back(n.name);
    }
  }
  if (driven.empty()) throw std::invalid_argument("tissue rig: no node under the punch");
  for (const std::string& n : driven) AddJointEquality(spec.get(), "drive_" + n, n, r.timestep);
  for (const std::string& n : base) AddJointEquality(spec.get(), "base_" + n, n, r.timestep);
  Rig rig;
  std::vector<std::string> warnings;
  rig.model = twin::CompileSpec(spec.get(), "tissue rig", &warnings);
  // MuJoCo's note on the specimen (its nodes are held by the rig's joint
  // equalities, not by a flex equality) is expected; any other warning is not.
  for (const std::string& w : warnings) {
    if (w.find("is not rigid and has no equality constraints or passive forces") == std::string::npos) {
      throw std::invalid_argument("tissue rig: MuJoCo compiler warning: " + w);
    }
  }
  const mjModel* mm = rig.model.get();
  for (const std::string& n : driven) {
    rig.driven.push_back(twin::RequireId(mm, mjOBJ_EQUALITY, "drive_" + n));
    rig.driven_q.push_back(mm->jnt_qposadr[twin::RequireId(mm, mjOBJ_JOINT, n)]);
  }
  for (const std::string& n : base) {
    rig.base_q.push_back(mm->jnt_qposadr[twin::RequireId(mm, mjOBJ_JOINT, n)]);
  }
  return rig;
}

double Mean(const double* qpos, const std::vector<int>& adr) {
  if (adr.empty()) return 0;
  double s = 0;
  for (int a : adr) s += qpos[a];
  return s / static_cast<double>(adr.size());
}

}  // namespace

int RigVertices(const TissueRig& r) {
  if (r.test == TissueTest::kCompression) return 5 * 5 * 5;
  return (2 * r.cells_xy + 1) * (2 * r.cells_xy + 1) * (2 * r.cells_z + 1);
}

double RigVertexSpacing(const TissueRig& r) {
  if (r.test == TissueTest::kCompression) {
    return std::min(std::sqrt(kPi) * r.diameter / 2, r.height) / 4;  // as BuildRig's grid
  }
  return std::min(r.pad_size / (2 * r.cells_xy), r.pad_thickness / (2 * r.cells_z));
}

int RigSteps(const TissueRig& r) {
  const double steps = std::max(50.0, std::round(r.ramp_time / r.timestep));
  // Saturates instead of overflowing: a caller compares it with its bound.
  return steps < 2e9 ? static_cast<int>(steps) : 2000000000;
}

RigCurve SimulateRig(const TissueRig& r, const TissueMaterial& material,
                     double max_displacement) {
  if (!(max_displacement > 0)) throw std::invalid_argument("max displacement must be > 0");
  if (!(r.ramp_time > 0) || !(r.timestep > 0) || !(r.test_rate >= 0)) {
    throw std::invalid_argument("tissue rig: ramp_time and timestep must be > 0, test_rate >= 0");
  }
  const auto t0 = Clock::now();
  // Constant speed after a smooth start (cosine velocity ramp over the first
  // kStart of the time), so the recorded part is free of start-up transients
  // and its rate is known.
  constexpr double kStart = 0.2;
  const double speed = max_displacement / (r.ramp_time * (1 - kStart / 2));
  // Time scaling: the rig runs faster than the real test (speed / test_rate
  // times); dividing the damping by the same factor keeps the viscous stress
  // (damping * strain rate) that of the real test. A quasi-static test
  // (test_rate 0) has none.
  TissueMaterial m_sim = material;
  m_sim.damping = material.damping * r.test_rate / speed;
  Rig rig = BuildRig(r, m_sim);
  mjModel* m = rig.model.get();
  twin::DataPtr d = twin::MakeData(m);
  const int steps = RigSteps(r);
  RigCurve out;
  double last = 0;
  for (int s = 1; s <= steps; ++s) {
    const double u = static_cast<double>(s) / steps;
    const double target =
        u < kStart ? speed * r.ramp_time * (u / 2 - kStart / (2 * kPi) * std::sin(kPi * u / kStart))
                   : speed * r.ramp_time * (kStart / 2 + (u - kStart));
    for (int e : rig.driven) m->eq_data[mjNEQDATA * e] = -target;
    twin::StepChecked(m, d.get());
    const double delta = Mean(d->qpos, rig.base_q) - Mean(d->qpos, rig.driven_q);
    double force = 0;
    for (int i = 0; i < d->nefc; ++i) {
      if (d->efc_type[i] != mjCNSTR_EQUALITY) continue;
      if (std::find(rig.driven.begin(), rig.driven.end(), d->efc_id[i]) != rig.driven.end()) {
        force -= d->efc_force[i];
      }
    }
    if (delta > last) {  // keep the curve increasing in displacement
      out.displacement.push_back(delta);
      out.force.push_back(force);
      last = delta;
    }
  }
  out.steps = steps;
  out.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

double InterpolateForce(const RigCurve& c, double x) {
  if (c.displacement.empty()) return 0;
  if (x <= c.displacement.front()) return c.force.front() * x / c.displacement.front();
  const auto it = std::lower_bound(c.displacement.begin(), c.displacement.end(), x);
  if (it == c.displacement.end()) {
    const std::size_t n = c.displacement.size();
    const double slope = (c.force[n - 1] - c.force[n - 2]) /
                         (c.displacement[n - 1] - c.displacement[n - 2]);
    return c.force[n - 1] + slope * (x - c.displacement[n - 1]);
  }
  const std::size_t k = static_cast<std::size_t>(it - c.displacement.begin());
  const double a = c.displacement[k - 1], b = c.displacement[k];
  return c.force[k - 1] + (c.force[k] - c.force[k - 1]) * (x - a) / (b - a);
}

}  // namespace rtw::calibration
