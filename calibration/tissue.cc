#include "calibration/tissue.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include <ceres/ceres.h>
#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "calibration/identifiability.h"
#include "src/csv.h"
#include "src/input_file.h"
#include "src/text.h"
#include "src/se3.h"
#include "twin/model.h"

namespace rtw::calibration {
namespace {

using Clock = std::chrono::steady_clock;

// The rig is driven this far beyond the last fitted point: the fit range
// stays clear of the end of the ramp.
constexpr double kOvershoot = 1.15;

struct SpecDeleter {
  void operator()(mjSpec* s) const { mj_deleteSpec(s); }
};
using SpecPtr = std::unique_ptr<mjSpec, SpecDeleter>;

// "Cylinder Diameter: 50mm;" -> 0.05 (m).
std::optional<double> MetadataLength(const std::string& line, const std::string& key) {
  if (line.rfind(key, 0) != 0) return std::nullopt;
  std::string v = Trim(line.substr(key.size()));
  if (!v.empty() && v.back() == ';') v.pop_back();
  double scale = 1.0;
  if (v.size() > 2 && v.compare(v.size() - 2, 2, "mm") == 0) {
    scale = 1e-3;
    v.resize(v.size() - 2);
  } else if (v.size() > 1 && v.back() == 'm') {
    v.pop_back();
  }
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || !std::isfinite(x) || x <= 0) return std::nullopt;
  return x * scale;
}

// The phantom-database format: metadata lines, a header with
// "Compression (mm)" and "Load (N)", rows of numbers.
ForceCurve ReadPhantomCurve(const std::string& path, std::istream& in) {
  ForceCurve c;
  c.name = Stem(path);
  std::string line;
  int line_no = 0;
  int col_c = -1, col_f = -1, col_t = -1;
  std::vector<double> time;
  std::size_t width = 0;
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (Trim(line).empty()) continue;
    if (col_c < 0) {
      if (auto d = MetadataLength(line, "Cylinder Diameter:")) c.diameter = d;
      if (auto h = MetadataLength(line, "Cylinder Height:")) c.height = h;
      if (line.find("Compression (mm)") == std::string::npos) continue;
      std::size_t start = 0;
      while (true) {
        const std::size_t comma = line.find(',', start);
        header.push_back(Trim(line.substr(start, comma - start)));
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
      for (std::size_t k = 0; k < header.size(); ++k) {
        if (header[k] == "Compression (mm)") col_c = static_cast<int>(k);
        if (header[k] == "Load (N)") col_f = static_cast<int>(k);
        if (header[k] == "Time (s)") col_t = static_cast<int>(k);
      }
      if (col_f < 0) throw InputError(path, line_no, 0, "header has no column 'Load (N)'");
      width = header.size();
      continue;
    }
    std::vector<std::string> fields;
    std::vector<int> cols;
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = line.find(',', start);
      fields.push_back(Trim(line.substr(start, comma - start)));
      cols.push_back(static_cast<int>(start) + 1);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (fields.size() != width) {
      throw InputError(path, line_no, 1,
                       fmt::format("expected {} fields (as the header), found {}", width,
                                   fields.size()));
    }
    const auto number = [&](int k) {
      double x = 0;
      if (!ParseDecimal(fields[k], &x)) {
        throw InputError(path, line_no, cols[k],
                         fmt::format("column '{}': expected a number, got '{}'", Clip(header[k]),
                                     Clip(fields[k])));
      }
      return x;
    };
    c.displacement.push_back(1e-3 * number(col_c));
    c.force.push_back(number(col_f));
    if (col_t >= 0) time.push_back(number(col_t));
  }
  if (time.size() >= 2 && time.back() > time.front()) {
    c.rate = (c.displacement.back() - c.displacement.front()) / (time.back() - time.front());
  }
  if (col_c < 0) {
    throw InputError(path, 0, 0,
                     "no header with 'Compression (mm)' and 'Load (N)' (a phantom-database "
                     "file) and no '# ' comment header (a displacement,force CSV)");
  }
  return c;
}

ForceCurve ReadGenericCurve(const std::string& path, const std::string& text) {
  const CsvTable t = ParseCsv(text, path);
  ForceCurve c;
  c.name = Stem(path);
  for (const auto& [line, text] : t.comments) {
    const std::size_t colon = text.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = Trim(text.substr(0, colon));
    const std::string value = Trim(text.substr(colon + 1));
    if (key != "height" && key != "diameter") continue;
    double x = 0;
    if (!ParseDecimal(value, &x) || x <= 0) {
      throw InputError(path, line, 0, fmt::format("metadata '{}': expected a length > 0 (m)", key));
    }
    (key == "height" ? c.height : c.diameter) = x;
  }
  const int cd = t.RequireColumn("displacement");
  const int cf = t.RequireColumn("force");
  const int ct = t.FindColumn("time");
  std::vector<double> time;
  for (const CsvRow& row : t.rows) {
    c.displacement.push_back(t.Number(row, cd));
    c.force.push_back(t.Number(row, cf));
    if (ct >= 0) time.push_back(t.Number(row, ct));
  }
  if (time.size() >= 2 && time.back() > time.front()) {
    c.rate = (c.displacement.back() - c.displacement.front()) / (time.back() - time.front());
  }
  return c;
}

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
  std::string flex;
  double z_top = 0, z_bottom = 0, half = 0;
  if (r.test == TissueTest::kCompression) {
    if (!(r.height > 0) || !(r.diameter > 0)) throw std::invalid_argument("bad specimen size");
    // Square prism with the cylinder's cross-section area.
    const double side = std::sqrt(kPi) * r.diameter / 2;
    const double mass = r.density * side * side * r.height;
    half = side / 2;
    z_bottom = 0;
    z_top = r.height;
    flex = fmt::format(
        R"(<flexcomp name="specimen" type="grid" dim="3" count="5 5 5" spacing="{} {} {}"
                  pos="0 0 {}" radius="{}" mass="{}" dof="trilinear">
          <edge equality="false"/>
          <elasticity young="{}" poisson="{}" damping="{}"/>
          <contact contype="0" conaffinity="0"/>
        </flexcomp>)",
        side / 4, side / 4, r.height / 4, r.height / 2, 0.05 * std::min(side, r.height) / 4,
        mass, m.young, m.poisson, m.damping);
  } else {
    if (!(r.pad_size > r.punch_size) || !(r.pad_thickness > 0) || r.cells_xy < 2 ||
        r.cells_z < 1) {
      throw std::invalid_argument("bad indentation rig");
    }
    const double mass = r.density * r.pad_size * r.pad_size * r.pad_thickness;
    const int nxy = 2 * r.cells_xy + 1, nz = 2 * r.cells_z + 1;
    half = r.punch_size / 2;
    z_top = 0;
    z_bottom = -r.pad_thickness;
    flex = fmt::format(
        R"(<flexcomp name="pad" type="grid" dim="3" count="{} {} {}" spacing="{} {} {}"
                  pos="0 0 {}" radius="{}" mass="{}" dof="trilinear" cellcount="{} {} {}">
          <edge equality="false"/>
          <elasticity young="{}" poisson="{}" damping="{}"/>
          <contact contype="0" conaffinity="0"/>
          <pin gridrange="0 0 0 {} {} 0"/>
        </flexcomp>)",
        nxy, nxy, nz, r.pad_size / (nxy - 1), r.pad_size / (nxy - 1),
        r.pad_thickness / (nz - 1), -r.pad_thickness / 2,
        0.05 * r.pad_thickness / (nz - 1), mass, r.cells_xy, r.cells_xy, r.cells_z, m.young,
        m.poisson, m.damping, r.cells_xy, r.cells_xy);
  }
  const std::string xml = fmt::format(
      R"(<mujoco model="rtw_tissue_rig">
  <option timestep="{}" integrator="discrete" gravity="0 0 0"/>
  <worldbody>
    {}
  </worldbody>
</mujoco>)",
      r.timestep, flex);
  twin::InstallWarningHandler();
  char error[1024] = "";
  SpecPtr spec(mj_parseXMLString(xml.c_str(), nullptr, error, sizeof error));
  if (spec == nullptr) throw std::invalid_argument(std::string("tissue rig: ") + error);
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
  mjModel* raw = mj_compile(spec.get(), nullptr);
  if (raw == nullptr) {
    throw std::invalid_argument(std::string("tissue rig does not compile: ") +
                                mjs_getError(spec.get()));
  }
  twin::TakeWarningMessages();  // compile-time notes of the generated flex
  Rig rig;
  rig.model = twin::ModelPtr(raw);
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

// Points of a curve inside (0, limit], at most `max_points`, evenly spread.
std::vector<int> PointsInRange(const ForceCurve& c, double limit, std::size_t max_points) {
  std::vector<int> in;
  for (std::size_t k = 0; k < c.displacement.size(); ++k) {
    if (c.displacement[k] > 0 && c.displacement[k] <= limit) in.push_back(static_cast<int>(k));
  }
  if (in.size() <= max_points) return in;
  std::vector<int> out;
  for (std::size_t k = 0; k < max_points; ++k) {
    out.push_back(in[(k * (in.size() - 1)) / (max_points - 1)]);
  }
  return out;
}

// All residuals (simulated - measured force, N) of the fit as one Ceres
// cost: parameters log(young), poisson, damping (one block each).
class TissueCost {
 public:
  TissueCost(const TissueRig& rig, const std::vector<const ForceCurve*>& curves,
             const std::vector<std::vector<int>>& points, double limit, int* simulations)
      : rig_(rig), curves_(curves), points_(points), limit_(limit), simulations_(simulations) {}

  int num_residuals() const {
    int n = 0;
    for (const auto& p : points_) n += static_cast<int>(p.size());
    return n;
  }

  bool operator()(double const* const* x, double* residual) const {
    TissueMaterial m;
    m.young = std::exp(x[0][0]);
    m.poisson = x[1][0];
    m.damping = x[2][0];
    RigCurve sim;
    try {
      sim = SimulateRig(rig_, m, kOvershoot * limit_);
    } catch (const std::exception&) {
      return false;  // unstable or out of range: Ceres shrinks the step
    }
    ++*simulations_;
    int r = 0;
    for (std::size_t c = 0; c < curves_.size(); ++c) {
      for (int k : points_[c]) {
        residual[r++] = InterpolateForce(sim, curves_[c]->displacement[k]) - curves_[c]->force[k];
      }
    }
    return true;
  }

 private:
  const TissueRig& rig_;
  std::vector<const ForceCurve*> curves_;
  std::vector<std::vector<int>> points_;
  double limit_;
  int* simulations_;
};

struct FitOutcome {
  double log_young = 0;
  double sigma_log_young = 0;
  double cost = 0;
  int residuals = 0;
  int iterations = 0;
  std::string report;
};

// Least squares over the free parameters (the others constant).
FitOutcome Solve(const TissueRig& rig, const std::vector<const ForceCurve*>& curves,
                 const std::vector<std::vector<int>>& points, double limit, double x0[3],
                 const bool free[3], int* simulations, bool covariance, bool verbose) {
  auto* functor = new TissueCost(rig, curves, points, limit, simulations);
  const int nr = functor->num_residuals();
  ceres::NumericDiffOptions nd;
  nd.relative_step_size = 1e-4;
  auto* cost = new ceres::DynamicNumericDiffCostFunction<TissueCost, ceres::CENTRAL>(
      functor, ceres::TAKE_OWNERSHIP, nd);
  for (int k = 0; k < 3; ++k) cost->AddParameterBlock(1);
  cost->SetNumResiduals(nr);
  ceres::Problem problem;
  problem.AddResidualBlock(cost, nullptr, {x0, x0 + 1, x0 + 2});
  for (int k = 0; k < 3; ++k) {
    if (!free[k]) problem.SetParameterBlockConstant(x0 + k);
  }
  problem.SetParameterLowerBound(x0 + 1, 0, -0.99);
  problem.SetParameterUpperBound(x0 + 1, 0, 0.499);
  problem.SetParameterLowerBound(x0 + 2, 0, 0.0);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = 30;
  so.function_tolerance = 1e-8;
  so.parameter_tolerance = 1e-8;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  FitOutcome out;
  out.log_young = x0[0];
  out.cost = summary.final_cost;
  out.residuals = nr;
  out.iterations = static_cast<int>(summary.iterations.size());
  if (verbose) out.report = summary.FullReport();
  if (covariance && free[0]) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> pairs = {{x0, x0}};
    double c00 = 0;
    int n_free = free[0] + free[1] + free[2];
    if (cov.Compute(pairs, &problem) && cov.GetCovarianceBlock(x0, x0, &c00)) {
      // Unit weights: rescale by the residual variance.
      const double s2 = nr > n_free ? 2 * summary.final_cost / (nr - n_free) : 0.0;
      out.sigma_log_young = std::sqrt(std::max(0.0, c00 * s2));
    }
  }
  return out;
}

}  // namespace

ForceCurve ReadForceCurve(const std::string& path) {
  const std::string text = ReadInputFile(path, "force curve");
  const std::string first = text.substr(0, text.find('\n'));
  ForceCurve c;
  const std::string head = Trim(first);
  if (!head.empty() && head[0] == '#') {
    c = ReadGenericCurve(path, text);
  } else if (head.find("displacement") != std::string::npos) {
    c = ReadGenericCurve(path, text);
  } else {
    std::istringstream in(text);
    c = ReadPhantomCurve(path, in);
  }
  if (c.displacement.size() < 2) throw InputError(path, 0, 0, "the curve has fewer than 2 points");
  // Physical ranges: an indentation test moves at most a metre and pushes
  // with at most 100 kN; beyond that the numbers are not a tissue test (and
  // the fit's arithmetic would overflow).
  double max_d = 0, max_f = 0;
  for (std::size_t k = 0; k < c.displacement.size(); ++k) {
    if (!(std::abs(c.displacement[k]) <= kMaxCurveDisplacement)) {
      throw InputError(path, 0, 0,
                       fmt::format("point {}: displacement {:g} m is beyond {:g} m", k + 1,
                                   c.displacement[k], kMaxCurveDisplacement));
    }
    if (!(std::abs(c.force[k]) <= kMaxCurveForce)) {
      throw InputError(path, 0, 0,
                       fmt::format("point {}: force {:g} N is beyond {:g} N", k + 1, c.force[k],
                                   kMaxCurveForce));
    }
    max_d = std::max(max_d, c.displacement[k]);
    max_f = std::max(max_f, c.force[k]);
  }
  if (!(max_d > 0) || !(max_f > 0)) {
    throw InputError(path, 0, 0,
                     "the curve has no point with positive displacement and force: nothing "
                     "to fit (an all-zero curve?)");
  }
  if (c.height && !(*c.height <= kMaxCurveDisplacement)) {
    throw InputError(path, 0, 0, "metadata height: beyond 1 m");
  }
  if (c.diameter && !(*c.diameter <= kMaxCurveDisplacement)) {
    throw InputError(path, 0, 0, "metadata diameter: beyond 1 m");
  }
  return c;
}

ForceCurve ThighSkinLaw(double max_depth, int n) {
  if (!(max_depth > 0) || max_depth >= 0.0383 || n < 2) {
    throw std::invalid_argument(
        "thigh-skin law: depth must be in (0, 38 mm) (the law has a pole at 38.4 mm), n >= 2");
  }
  ForceCurve c;
  c.name = "thigh_skin_law";
  for (int k = 1; k <= n; ++k) {
    const double x_mm = 1e3 * max_depth * k / n;
    c.displacement.push_back(1e-3 * x_mm);
    c.force.push_back(x_mm / (5.4398 - 0.1418 * x_mm));
  }
  return c;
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
  const int steps = std::max(50, static_cast<int>(std::lround(r.ramp_time / r.timestep)));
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

TissueFitResult FitTissue(const std::vector<ForceCurve>& curves, const TissueRig& rig_in,
                          const TissueFitOptions& o) {
  const auto t0 = Clock::now();
  const auto progress = [&](const std::string& s) {
    if (o.progress) o.progress(s);
  };
  if (curves.empty()) throw std::invalid_argument("tissue fit: no curves");
  TissueFitResult res;
  res.rig = rig_in;
  if (rig_in.test == TissueTest::kCompression) {
    // Specimen size from the files (they must agree), else the rig's.
    for (const ForceCurve& c : curves) {
      for (auto [value, field] : {std::pair{c.height, &res.rig.height},
                                  std::pair{c.diameter, &res.rig.diameter}}) {
        if (!value) continue;
        if (&c != &curves.front() && std::abs(*value - *field) > 1e-9) {
          throw std::invalid_argument(fmt::format(
              "{}: specimen size {} m differs from the other curves' {} m", c.name, *value,
              *field));
        }
        *field = *value;
      }
    }
  }
  // The real test's speed (for the rig's viscous stresses), from the curves.
  if (res.rig.test_rate == 0) {
    double sum = 0;
    int count = 0;
    for (const ForceCurve& c : curves) {
      if (c.rate && *c.rate > 0) {
        sum += *c.rate;
        ++count;
      }
    }
    if (count > 0) res.rig.test_rate = sum / count;
  }
  const bool compression = rig_in.test == TissueTest::kCompression;
  const double limit = compression ? o.max_strain * res.rig.height : o.max_depth;
  res.fit_range = limit;
  std::vector<const ForceCurve*> ptrs;
  std::vector<std::vector<int>> points;
  double sum_f2 = 0;
  double max_measured = 0;
  for (const ForceCurve& c : curves) {
    ptrs.push_back(&c);
    points.push_back(PointsInRange(c, limit, 120));
    if (points.back().size() < 3) {
      throw std::invalid_argument(fmt::format(
          "{}: fewer than 3 points with displacement in (0, {:.4g} mm] (the fit range)", c.name,
          1e3 * limit));
    }
    for (int k : points.back()) sum_f2 += c.force[k] * c.force[k];
    res.points += static_cast<int>(points.back().size());
    max_measured = std::max(max_measured, *std::max_element(c.displacement.begin(),
                                                            c.displacement.end()));
  }

  // Apparent stiffness of the measured small-range part (least-squares slope
  // with intercept), for the report and as the starting point.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (std::size_t c = 0; c < curves.size(); ++c) {
    for (int k : points[c]) {
      const double x = curves[c].displacement[k], y = curves[c].force[k];
      sx += x;
      sy += y;
      sxx += x * x;
      sxy += x * y;
      ++n;
    }
  }
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
  const double area = compression ? kPi * res.rig.diameter * res.rig.diameter / 4
                                  : res.rig.punch_size * res.rig.punch_size;
  res.apparent_modulus =
      compression ? slope * res.rig.height / area : slope / res.rig.punch_size;

  // Start: scale the prior's simulated curve onto the data (force is
  // proportional to E in a displacement-controlled linear-elastic test).
  TissueMaterial start = o.prior;
  {
    const RigCurve sim = SimulateRig(res.rig, start, kOvershoot * limit);
    ++res.simulations;
    double num = 0, den = 0;
    for (std::size_t c = 0; c < curves.size(); ++c) {
      for (int k : points[c]) {
        const double f = InterpolateForce(sim, curves[c].displacement[k]);
        num += f * curves[c].force[k];
        den += f * f;
      }
    }
    if (den > 0 && num > 0) start.young *= num / den;
  }
  progress(fmt::format("tissue: {} curve(s), {} points up to {:.3g} mm; start E = {:.4g} kPa",
                       curves.size(), res.points, 1e3 * limit, 1e-3 * start.young));

  // Identifiability: sensitivity of the fitted curve to each parameter over
  // its prior range (finite differences), then the rank of the rest.
  double x[3] = {std::log(start.young), start.poisson, start.damping};
  const double range[3] = {1.0, 0.05, std::max(start.damping, 1e-4)};
  TissueCost cost(res.rig, ptrs, points, limit, &res.simulations);
  const int nr = cost.num_residuals();
  Eigen::MatrixXd J(nr, 3);
  {
    const double steps[3] = {1e-3, 5e-3, 0.1 * range[2]};
    for (int p = 0; p < 3; ++p) {
      double xp[3] = {x[0], x[1], x[2]}, xm[3] = {x[0], x[1], x[2]};
      xp[p] += steps[p];
      xm[p] -= steps[p];
      if (p == 1) xp[1] = std::min(xp[1], 0.499);
      std::vector<double> rp(nr), rm(nr);
      const double* bp[3] = {xp, xp + 1, xp + 2};
      const double* bm[3] = {xm, xm + 1, xm + 2};
      if (!cost(bp, rp.data()) || !cost(bm, rm.data())) {
        throw std::runtime_error("tissue fit: the rig failed around the starting material");
      }
      for (int i = 0; i < nr; ++i) J(i, p) = (rp[i] - rm[i]) / (xp[p] - xm[p]) * range[p];
    }
  }
  const char* names[3] = {"young_modulus", "poisson", "damping"};
  double sens[3];
  double max_sens = 0;
  const double rms_f = std::sqrt(sum_f2 / nr);
  for (int p = 0; p < 3; ++p) {
    sens[p] = J.col(p).norm() / std::sqrt(static_cast<double>(nr)) / std::max(rms_f, 1e-12);
    max_sens = std::max(max_sens, sens[p]);
  }
  std::vector<int> order, excluded;
  for (int p = 0; p < 3; ++p) {
    (sens[p] >= o.sensitivity_threshold * max_sens ? order : excluded).push_back(p);
  }
  // A second parameter must change the curve's shape, not just its scale:
  // columns closer than this (relative singular value) are confounded.
  const IdentifiabilityReport ident =
      AnalyzeIdentifiability(J, order, excluded, o.rank_tolerance);
  bool free[3] = {false, false, false};
  for (int p : ident.estimated) free[p] = true;
  progress(fmt::format("tissue: relative sensitivity E {:.3g}, poisson {:.3g}, damping {:.3g}; "
                       "estimating {}{}{}",
                       sens[0], sens[1], sens[2], free[0] ? "E " : "", free[1] ? "poisson " : "",
                       free[2] ? "damping" : ""));

  // The joint fit.
  const FitOutcome fit = Solve(res.rig, ptrs, points, limit, x, free, &res.simulations,
                               /*covariance=*/true, o.verbose);
  res.iterations = fit.iterations;
  res.ceres_report = fit.report;
  res.material = {std::exp(x[0]), x[1], x[2]};
  res.rms_residual = std::sqrt(2 * fit.cost / fit.residuals);
  res.rms_relative = res.rms_residual / std::max(rms_f, 1e-12);
  res.sigma_fit = res.material.young * fit.sigma_log_young;

  // Per-curve moduli (between-test scatter) when there are several curves.
  if (curves.size() > 1 && free[0]) {
    for (std::size_t c = 0; c < curves.size(); ++c) {
      double xc[3] = {x[0], x[1], x[2]};
      const bool only_e[3] = {true, false, false};
      const FitOutcome fc = Solve(res.rig, {ptrs[c]}, {points[c]}, limit, xc, only_e,
                                  &res.simulations, false, false);
      res.iterations += fc.iterations;
      res.young_per_curve.push_back(std::exp(xc[0]));
    }
    const double mean = std::accumulate(res.young_per_curve.begin(), res.young_per_curve.end(),
                                        0.0) /
                        res.young_per_curve.size();
    double var = 0;
    for (double e : res.young_per_curve) var += (e - mean) * (e - mean);
    var /= static_cast<double>(res.young_per_curve.size() - 1);
    res.sigma_source = "between_curves";
    const double between = std::sqrt(var / res.young_per_curve.size());
    // Report the larger of the two (the residual-based one ignores the
    // test-to-test variation; the between-curve one is noisy for few curves).
    res.parameters.push_back({names[0], res.material.young, o.prior.young,
                              std::max(between, res.sigma_fit), true, sens[0]});
  } else {
    res.sigma_source = "residual_variance";
    res.parameters.push_back({names[0], res.material.young, o.prior.young,
                              free[0] ? std::optional<double>(res.sigma_fit) : std::nullopt,
                              free[0], sens[0]});
  }
  const double values[3] = {res.material.young, res.material.poisson, res.material.damping};
  const double priors[3] = {o.prior.young, o.prior.poisson, o.prior.damping};
  for (int p = 1; p < 3; ++p) {
    res.parameters.push_back({names[p], values[p], priors[p], std::nullopt, free[p], sens[p]});
  }

  // The whole measured range with the fitted material: the large-strain
  // mismatch.
  TissueRig full = res.rig;
  full.ramp_time = std::max(full.ramp_time, full.ramp_time * max_measured / limit / 3);
  res.simulated = SimulateRig(full, res.material, kOvershoot * max_measured);
  ++res.simulations;
  double s2 = 0, ratio = 0;
  int nl = 0;
  for (const ForceCurve& c : curves) {
    double best_x = 0;
    for (std::size_t k = 0; k < c.displacement.size(); ++k) {
      const double xk = c.displacement[k];
      if (xk <= limit || c.force[k] <= 0) continue;
      const double f = InterpolateForce(res.simulated, xk);
      s2 += std::pow((c.force[k] - f) / c.force[k], 2);
      ++nl;
      if (xk > best_x) {
        best_x = xk;
        ratio = c.force[k] / f;
      }
    }
  }
  if (nl > 0) {
    res.large_strain_rms_relative = std::sqrt(s2 / nl);
    res.large_strain_ratio_at_max = ratio;
    res.large_strain_range[0] = limit;
    res.large_strain_range[1] = max_measured;
  }
  res.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  progress(fmt::format("tissue: E = {:.4g} kPa, rms residual {:.3g} N ({:.2g}%), {} simulations "
                       "in {:.2f} s",
                       1e-3 * res.material.young, res.rms_residual, 100 * res.rms_relative,
                       res.simulations, res.seconds));
  return res;
}

nlohmann::json TissueReportJson(const TissueFitResult& r, const std::vector<ForceCurve>& curves) {
  using nlohmann::json;
  json j;
  j["command"] = "rtwin calibrate tissue";
  j["units"] = "SI: Pa, s, m, N";
  const bool compression = r.rig.test == TissueTest::kCompression;
  j["test"] = compression ? "compression" : "indentation";
  json files = json::array();
  for (const ForceCurve& c : curves) files.push_back(c.name);
  j["curves"] = files;
  for (const TissueParameter& p : r.parameters) {
    json e;
    e["value"] = p.value;
    e["sigma"] = p.sigma ? json(*p.sigma) : json(nullptr);
    e["prior"] = p.prior;
    e["identifiable"] = p.identifiable;
    e["relative_sensitivity"] = p.sensitivity;
    j[p.name] = e;
  }
  j["young_modulus"]["sigma_source"] = r.sigma_source;
  j["young_modulus"]["sigma_residual"] = r.sigma_fit;
  j["young_modulus"]["per_curve"] = r.young_per_curve;
  j["residual_rms"] = r.rms_residual;
  j["residual_rms_relative"] = r.rms_relative;
  j["points"] = r.points;
  j["fit_range"] = {{"quantity", compression ? "engineering_strain" : "depth_m"},
                    {"max", compression ? r.fit_range / r.rig.height : r.fit_range},
                    {"max_displacement_m", r.fit_range}};
  j["large_strain"] = {{"range_m", {r.large_strain_range[0], r.large_strain_range[1]}},
                       {"rms_relative_error", r.large_strain_rms_relative},
                       {"measured_over_simulated_at_max", r.large_strain_ratio_at_max}};
  j[compression ? "apparent_modulus_linear" : "apparent_modulus_punch"] = r.apparent_modulus;
  j["rig"] = {{"height", r.rig.height},
              {"diameter", r.rig.diameter},
              {"pad_size", r.rig.pad_size},
              {"pad_thickness", r.rig.pad_thickness},
              {"punch_size", r.rig.punch_size},
              {"cells", {r.rig.cells_xy, r.rig.cells_xy, r.rig.cells_z}},
              {"density", r.rig.density},
              {"ramp_time", r.rig.ramp_time},
              {"test_rate", r.rig.test_rate},
              {"timestep", r.rig.timestep}};
  j["solver"] = {{"iterations", r.iterations},
                 {"simulations", r.simulations},
                 {"seconds", r.seconds}};
  return j;
}

nlohmann::json TissuePlotJson(const TissueFitResult& r, const std::vector<ForceCurve>& curves,
                              const std::string& title) {
  using nlohmann::json;
  json j;
  j["title"] = title;
  j["xlabel"] = r.rig.test == TissueTest::kCompression ? "compression (mm)" : "depth (mm)";
  j["ylabel"] = "force (N)";
  j["fit_range_mm"] = 1e3 * r.fit_range;
  json measured = json::array();
  for (const ForceCurve& c : curves) {
    json m;
    m["name"] = c.name;
    std::vector<double> x, f;
    const std::size_t stride = std::max<std::size_t>(1, c.displacement.size() / 400);
    for (std::size_t k = 0; k < c.displacement.size(); k += stride) {
      x.push_back(1e3 * c.displacement[k]);
      f.push_back(c.force[k]);
    }
    m["x_mm"] = x;
    m["force"] = f;
    measured.push_back(m);
  }
  j["measured"] = measured;
  std::vector<double> x, f;
  const std::size_t stride = std::max<std::size_t>(1, r.simulated.displacement.size() / 400);
  for (std::size_t k = 0; k < r.simulated.displacement.size(); k += stride) {
    x.push_back(1e3 * r.simulated.displacement[k]);
    f.push_back(r.simulated.force[k]);
  }
  j["simulated"] = {{"name", fmt::format("MuJoCo flex, E = {:.4g} kPa", 1e-3 * r.material.young)},
                    {"x_mm", x},
                    {"force", f}};
  return j;
}

}  // namespace rtw::calibration
