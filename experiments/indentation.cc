#include "rtwin/experiments/indentation.h"

#include "rtwin/src/base/json_file.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "rtwin/src/base/errors.h"
#include "rtwin/src/se3.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"
#include "rtwin/twin/servo.h"
#include "rtwin/twin/simulation.h"

namespace rtw::experiments {

ProbeScene MakeProbeScene(const std::string& path, double radius, double friction) {
  if (!(radius > 0 && radius <= 0.05)) {
    throw std::invalid_argument(fmt::format("probe radius {} m out of (0, 0.05]", radius));
  }
  twin::InstallWarningHandler();
  char error[1024] = "";
  twin::SpecPtr spec(
      mj_parseXML(path.c_str(), nullptr, error, sizeof error));
  if (spec == nullptr) {
    throw std::invalid_argument(fmt::format("{}: cannot load MuJoCo model: {}", path, error));
  }
  // The training box's pad (site "target"), or the palpation scenes' gel
  // (site "gel_top", twin/palpation.h).
  mjsElement* fe = mjs_findElement(spec.get(), mjOBJ_FLEX, "pad");
  std::string flex_name = "pad", site_name = "target";
  if (fe == nullptr) {
    fe = mjs_findElement(spec.get(), mjOBJ_FLEX, "gel");
    flex_name = "gel";
    site_name = "gel_top";
  }
  if (fe == nullptr) throw std::invalid_argument(path + ": no flex named \"pad\" or \"gel\"");
  const mjsFlex* flex = mjs_asFlex(fe);
  ProbeScene p;
  p.young = flex->young;
  p.poisson = flex->poisson;
  p.radius = radius;
  // A mocap sphere that touches the tissue and the box only.
  mjsBody* probe = mjs_addBody(mjs_findBody(spec.get(), "world"), nullptr);
  mjs_setName(probe->element, "indentation_probe");
  probe->mocap = 1;
  mjsGeom* g = mjs_addGeom(probe, nullptr);
  mjs_setName(g->element, "indentation_probe");
  g->type = mjGEOM_SPHERE;
  g->size[0] = radius;
  g->contype = 2;
  g->conaffinity = 1;
  g->condim = friction > 0 ? 3 : 1;
  g->friction[0] = friction;
  g->density = 0;
  // As stiff as the pad's contact (MuJoCo mixes both sides' parameters).
  g->solref[0] = 2 * spec->option.timestep;
  g->solref[1] = 1;
  g->solimp[0] = 0.99;
  g->solimp[1] = 0.999;
  g->solimp[2] = 0.001;
  p.model = twin::CompileSpec(spec.get(), path + " with the indentation probe");
  // The palpation gel's flex carries an element modulus (the material's over
  // its coarse cells' stiffening); the material is the numeric gel_material
  // (docs/palpation.md), the modulus of the bonded layer.
  if (const int id = mj_name2id(p.model.get(), mjOBJ_NUMERIC, "gel_material"); id >= 0) {
    if (p.model->numeric_size[id] != 2) {
      throw std::invalid_argument(path + ": numeric gel_material needs 2 values");
    }
    p.young = p.model->numeric_data[p.model->numeric_adr[id]];
    p.poisson = p.model->numeric_data[p.model->numeric_adr[id] + 1];
  }
  const mjModel* m = p.model.get();
  p.data = twin::MakeData(m);
  mjData* d = p.data.get();
  const int key = mj_name2id(m, mjOBJ_KEY, "home");
  if (key >= 0) mj_resetDataKeyframe(m, d, key); else mj_resetData(m, d);
  mj_forward(m, d);
  const int site = twin::RequireId(m, mjOBJ_SITE, site_name);
  p.geom = twin::RequireId(m, mjOBJ_GEOM, "indentation_probe");
  p.mocap = m->body_mocapid[twin::RequireId(m, mjOBJ_BODY, "indentation_probe")];
  p.flex = twin::RequireId(m, mjOBJ_FLEX, flex_name);
  p.R_WS = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d->site_xmat + 9 * site);
  p.p_WS = Eigen::Vector3d(d->site_xpos + 3 * site);
  const Eigen::Vector3d n = p.R_WS.col(2);
  double lo = 1e9, hi = -1e9;
  for (int v = m->flex_vertadr[p.flex]; v < m->flex_vertadr[p.flex] + m->flex_vertnum[p.flex]; ++v) {
    const double s = n.dot(Eigen::Vector3d(d->flexvert_xpos + 3 * v) - p.p_WS);
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  p.thickness = hi - lo;
  // In-plane extent and spacing of the vertex grid (distinct coordinates
  // along S's x and y, to 1 um).
  p.extent_lo = Eigen::Vector2d::Constant(1e9);
  p.extent_hi = Eigen::Vector2d::Constant(-1e9);
  std::vector<double> coords[2];
  for (int v = m->flex_vertadr[p.flex]; v < m->flex_vertadr[p.flex] + m->flex_vertnum[p.flex]; ++v) {
    const Eigen::Vector3d p_SV = p.R_WS.transpose() * (Eigen::Vector3d(d->flexvert_xpos + 3 * v) - p.p_WS);
    for (int k = 0; k < 2; ++k) {
      p.extent_lo[k] = std::min(p.extent_lo[k], p_SV[k]);
      p.extent_hi[k] = std::max(p.extent_hi[k], p_SV[k]);
      coords[k].push_back(std::round(p_SV[k] * 1e6) * 1e-6);
    }
  }
  p.spacing = 1e9;
  for (std::vector<double>& c : coords) {
    std::sort(c.begin(), c.end());
    for (std::size_t i = 1; i < c.size(); ++i) {
      if (c[i] - c[i - 1] > 0) p.spacing = std::min(p.spacing, c[i] - c[i - 1]);
    }
  }
  std::vector<twin::ServoTarget> home;
  for (const std::string& prefix : twin::ArmPrefixes(m)) {
    p.arms.push_back(twin::BindArm(m, prefix));
    twin::ServoTarget t;
    t.position = twin::ActuatedFromQpos(p.arms.back(), d->qpos);
    home.push_back(t);
  }
  p.controller = std::make_unique<IndenterController>(std::move(home), p.mocap, p.R_WS, p.p_WS);
  p.loop = std::make_unique<twin::SteppingLoop>(m, d, p.arms, p.controller.get());
  return p;
}

void IndenterController::Update(const mjModel*, const mjData*, double t, std::span<twin::ServoTarget> targets) {
  for (std::size_t k = 0; k < targets.size(); ++k) targets[k] = home_[k];
  if (path_) p_S_ = path_(t);
}

void IndenterController::AfterServo(const mjModel*, mjData* data, double) {
  const Eigen::Vector3d c = p_WS_ + R_WS_ * p_S_;
  for (int k = 0; k < 3; ++k) data->mocap_pos[3 * mocap_ + k] = c[k];
}

void StepProbe(ProbeScene* p, const Eigen::Vector3d& p_S) {
  p->controller->set_target(p_S);
  p->loop->Step();
}

Eigen::Vector3d IndenterForce(const ProbeScene& p, int* contacts) {
  const mjModel* m = p.model.get();
  const mjData* d = p.data.get();
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  int count = 0;
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& con = d->contact[i];
    if (con.geom[0] != p.geom && con.geom[1] != p.geom) continue;
    if (con.flex[0] != p.flex && con.flex[1] != p.flex) continue;
    mjtNum fc[6];
    mj_contactForce(m, d, i, fc);
    // fc is in the contact frame; the frame's rows are its axes in the world.
    Eigen::Vector3d f_W = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      f_W += fc[k] * Eigen::Vector3d(con.frame[3 * k], con.frame[3 * k + 1], con.frame[3 * k + 2]);
    }
    // The contact force acts on geom[1] along +normal (from geom[0] to geom[1]).
    total += con.geom[1] == p.geom ? f_W : Eigen::Vector3d(-f_W);
    ++count;
  }
  if (contacts != nullptr) *contacts = count;
  return p.R_WS.transpose() * total;
}

IndentationResult MeasureIndentation(const std::string& path, const IndentationOptions& o) {
  if (!(o.radius > 0 && o.radius <= 0.05)) {
    throw OptionError("radius", fmt::format("must be in (0, 0.05] m (got {})", o.radius));
  }
  if (!(o.speed > 0 && o.speed <= 0.1)) {
    throw OptionError("speed", fmt::format("must be in (0, 0.1] m/s (got {})", o.speed));
  }
  if (!(std::abs(o.at.x()) <= 0.06 && std::abs(o.at.y()) <= 0.06)) {
    throw OptionError("at", fmt::format("must be within [-0.06, 0.06] m on each axis (got {}, {})",
                                        o.at.x(), o.at.y()));
  }
  ProbeScene p = MakeProbeScene(path, o.radius);
  IndentationResult r;
  r.scene = path;
  r.young = p.young;
  r.poisson = p.poisson;
  r.radius = o.radius;
  r.thickness = p.thickness;
  if (!(o.max_depth > 0 && o.max_depth < r.thickness)) {
    throw OptionError("max_depth",
                      fmt::format("must be in (0, {}) m, the tissue's thickness (got {})",
                                  r.thickness, o.max_depth));
  }
  // The bonded-layer solution the run is compared with is a sphere on a
  // layer of unbounded extent, pressed over many vertices: a sphere narrower
  // than the vertex spacing presses single nodes (a force that depends on the
  // mesh, several times the solution's), and a sphere whose section at the
  // undeformed surface, of radius sqrt(d (2R - d)) at depth d, reaches the
  // tissue's edge loads the edge (and, wider than the pad, the box around it:
  // the contact solver's work grows).
  if (o.radius < p.spacing) {
    throw OptionError("radius", fmt::format("{:.4g} mm is below the tissue's vertex spacing {:.4g} mm: the sphere "
                                            "would press single nodes of the mesh",
                                            1e3 * o.radius, 1e3 * p.spacing));
  }
  const double d = std::min(o.max_depth, o.radius);
  const double contact = std::sqrt(d * (2 * o.radius - d));
  const double edge = std::min({p.extent_hi.x() - o.at.x(), o.at.x() - p.extent_lo.x(),
                                p.extent_hi.y() - o.at.y(), o.at.y() - p.extent_lo.y()});
  if (contact > edge) {
    throw OptionError("radius", fmt::format("{:.4g} mm with max_depth {:.4g} mm: the sphere's section at "
                                            "the surface, sqrt(d (2R - d)) = {:.4g} mm, reaches past the tissue's edge, {:.4g} mm from the "
                                            "point `at` ({:.4g}, {:.4g}) mm (the tissue spans x [{:.4g}, {:.4g}], "
                                            "y [{:.4g}, {:.4g}] mm in the target frame)",
                                            1e3 * o.radius, 1e3 * o.max_depth, 1e3 * contact, 1e3 * edge,
                                            1e3 * o.at.x(), 1e3 * o.at.y(), 1e3 * p.extent_lo.x(),
                                            1e3 * p.extent_hi.x(), 1e3 * p.extent_lo.y(), 1e3 * p.extent_hi.y()));
  }
  const double approach = 0.001;
  const double settle = 0.3;  // s at the start: the pad settles under gravity
  const double t_end = settle + (approach + o.max_depth) / o.speed;
  // The work, before any step: the ramp's simulated time at the scene's
  // timestep.
  const double steps = std::ceil(t_end / p.model->opt.timestep);
  if (steps > kMaxIndentationSteps) {
    throw OptionError("speed", fmt::format("{:.4g} m/s: the ramp of max_depth {:.4g} mm (after a 1 mm approach and a "
                                           "{:g} s settle) is {:.4g} s, {:.0f} steps of the scene's {:g} s timestep, "
                                           "above the limit {:g}; a higher speed or a shallower max_depth",
                                           o.speed, 1e3 * o.max_depth, settle, t_end, steps,
                                           p.model->opt.timestep, kMaxIndentationSteps));
  }
  const auto start = std::chrono::steady_clock::now();
  double peak = 0;
  // The sphere's depth below the surface at the loop's time t.
  const auto depth_at = [&](double t) {
    const double travel = std::max(0.0, t - settle) * o.speed;
    return std::min(o.max_depth, travel - approach);
  };
  double depth = 0;  // of the period being stepped
  p.controller->set_path([&](double t) {
    depth = depth_at(t);
    return Eigen::Vector3d(o.at.x(), o.at.y(), o.radius - depth);
  });
  const twin::StepObserver record = [&] {
    ++r.steps;
    if (depth <= 0) return;
    // The force on the sphere points out of the tissue: +z of S.
    const double force = IndenterForce(p).z();
    r.curve.push_back({depth, force,
                       haptics::BondedLayerForce(r.young, r.poisson, o.radius, r.thickness, depth),
                       haptics::HertzForce(r.young, r.poisson, o.radius, depth)});
    peak = std::max(peak, force);
    r.max_drop = std::max(r.max_drop, peak - force);
  };
  // Steps while the loop's time is below t_end (Run stops half a step early).
  const twin::RunStatus run = p.loop->Run(t_end + 0.5 * p.model->opt.timestep, record);
  if (run.reason == twin::StopReason::kFault) throw twin::SimulationError(*p.loop->fault());
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.monotone = r.max_drop <= 0.01 * peak;
  for (double want : o.report_depths) {
    if (want > o.max_depth + 1e-12) continue;
    // Mean force over the samples within 0.02 mm of the depth.
    double sum = 0;
    int count = 0;
    for (const IndentationSample& s : r.curve) {
      if (std::abs(s.depth - want) <= 2e-5) {
        sum += s.force;
        ++count;
      }
    }
    if (count == 0) continue;
    r.table.push_back({want, sum / count,
                       haptics::BondedLayerForce(r.young, r.poisson, o.radius, r.thickness, want),
                       haptics::HertzForce(r.young, r.poisson, o.radius, want)});
  }
  return r;
}

nlohmann::json IndentationReport(const IndentationResult& r) {
  nlohmann::json table = nlohmann::json::array();
  for (const IndentationSample& t : r.table) {
    table.push_back({{"depth", t.depth},
                     {"force", t.force},
                     {"bonded_layer", t.analytic},
                     {"ratio", t.force / t.analytic},
                     {"hertz", t.hertz}});
  }
  // The unit of every number (docs/formats.md, "Units").
  const nlohmann::json units = {{"radius", "m"},          {"young_modulus", "Pa"},  {"poisson", "1"},
                                {"thickness", "m"},       {"table.depth", "m"},     {"table.force", "N"},
                                {"table.bonded_layer", "N"}, {"table.ratio", "1"},  {"table.hertz", "N"},
                                {"max_force_drop", "N"},  {"seconds", "s"}};
  nlohmann::json j = {{"units", units},
          {"scene", r.scene},
          {"radius", r.radius},
          {"young_modulus", r.young},
          {"poisson", r.poisson},
          {"thickness", r.thickness},
          {"analytic",
           "Hertz x bonded thin-layer correction, Dimitriadis et al., Biophys. J. 82 "
           "(2002) 2798"},
          {"table", table},
          {"monotone", r.monotone},
          {"max_force_drop", r.max_drop},
          {"steps", r.steps},
          {"seconds", r.seconds}};
  // A zero analytic force (a depth of 0) would make the ratio NaN: a defect.
  RequireFiniteJson(j, "model indent: indentation.json");
  return j;
}

void WriteIndentationCsv(const IndentationResult& r, std::ostream& out) {
  out << fmt::format(
      "# rtwin model indent: sphere R = {} m into {}; E = {} Pa, nu = {}, h = {} m\n", r.radius,
      r.scene, r.young, r.poisson, r.thickness);
  out << "depth_m,force_N,bonded_layer_N,hertz_N\n";
  // Every 10th step: the curve is smooth, the file stays small.
  for (std::size_t k = 0; k < r.curve.size(); k += 10) {
    const IndentationSample& c = r.curve[k];
    out << fmt::format("{:.6g},{:.6g},{:.6g},{:.6g}\n", c.depth, c.force, c.analytic, c.hertz);
  }
}

void WriteIndentationFiles(const IndentationResult& r, OutputFolder* folder) {
  const auto write = [](const std::string& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) throw std::runtime_error(path + ": write failed");
  };
  std::ostringstream csv;
  WriteIndentationCsv(r, csv);
  write(folder->File("indentation.csv"), csv.str());
  write(folder->File("indentation.json"), IndentationReport(r).dump(2) + "\n");
}

}  // namespace rtw::experiments
