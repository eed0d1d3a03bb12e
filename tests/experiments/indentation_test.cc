// The tissue against contact mechanics: a sphere pressed into the scene's pad
// against a bonded elastic layer of the pad's own modulus, a drag at depth that
// keeps contact, a needle pressed with the thesis' driving force that stays on
// the pad, and a force that never drops while the probe goes deeper.
#include "rtwin/experiments/indentation.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtwin/src/base/errors.h"
#include "rtwin/twin/palpation.h"
#include "tests/test_support.h"

namespace rtw::experiments {
namespace {

using testing::kMjcf;

// Within x0.6-1.6 of the bonded layer at 1 and 2 mm; the force never drops on
// the way down.
TEST(IndentationTest, SphereIndentationMatchesTheBondedLayer) {
  IndentationOptions o;
  o.radius = 0.005;
  o.max_depth = 0.003;
  const IndentationResult r = MeasureIndentation(kMjcf + "scene_training_box.xml", o);
  EXPECT_NEAR(r.thickness, 0.010, 1e-4);
  ASSERT_GE(r.table.size(), 4u);
  for (const IndentationSample& s : r.table) {
    std::printf("depth %.1f mm: sim %.3f N, bonded layer %.3f N (ratio %.2f), Hertz %.3f N\n",
                s.depth * 1e3, s.force, s.analytic, s.force / s.analytic, s.hertz);
    if (std::abs(s.depth - 0.001) < 1e-9 || std::abs(s.depth - 0.002) < 1e-9) {
      EXPECT_GT(s.force / s.analytic, 0.6) << s.depth;
      EXPECT_LT(s.force / s.analytic, 1.6) << s.depth;
    }
  }
  EXPECT_TRUE(r.monotone) << "force dropped by " << r.max_drop << " N";
  std::printf("%d steps in %.2f s\n", r.steps, r.seconds);
}

// A 20 mm/s drag at 3 mm depth across the patch, with the jaws' friction
// (1.2): contact at every step, the force pointing out of the tissue and its
// normal part of the size of the static one.
// Bad options name their field (the CLI's flag, Python's keyword), before a
// step is run.
TEST(IndentationTest, BadOptionsNameTheirField) {
  const std::string scene = kMjcf + "scene_training_box.xml";
  struct Case {
    std::function<void(IndentationOptions&)> set;
    const char* message;
  };
  const std::vector<Case> cases = {
      {[](auto& o) { o.radius = 0; }, R"(^radius: must be in \(0, 0.05\] m \(got 0\)$)"},
      {[](auto& o) { o.speed = 0.2; }, R"(^speed: must be in \(0, 0.1\])"},
      {[](auto& o) { o.at = Eigen::Vector2d(0, -0.07); }, R"(^at: must be within)"},
      // Deeper than the 10 mm pad.
      {[](auto& o) { o.max_depth = 0.02; }, R"(^max_depth: must be in \(0, 0\.0\d+\) m, the tissue's thickness)"},
      // A ramp of 100 s (100,000 steps) is refused before a step.
      {[](auto& o) { o.max_depth = 0.009, o.speed = 1e-4; },
       R"(^speed: 0\.0001 m/s: the ramp of max_depth 9 mm .* 100\.3 s, \d+ steps .* above the limit 20000)"},
      // A sphere narrower than the pad's vertex spacing (it pressed single
      // nodes: 7.5x the bonded layer, exit 0), and spheres whose section at
      // the surface passes the pad's edge (a 50 mm sphere over the 20 mm pad
      // ran past 20 s; the 5 mm sphere's 4.6 mm section 2 mm from the edge).
      {[](auto& o) { o.radius = 1e-4; }, R"(^radius: 0\.1 mm is below the tissue's vertex spacing [0-9.]+ mm)"},
      {[](auto& o) { o.radius = 0.05; },
       R"(^radius: 50 mm with max_depth 3 mm: .* = 17\.06 mm, reaches past the tissue's edge, 10 mm)"},
      {[](auto& o) { o.at = Eigen::Vector2d(0.008, 0); }, R"(^radius: .*reaches past the tissue's edge)"},
  };
  for (const Case& c : cases) {
    IndentationOptions o;
    c.set(o);
    RTW_EXPECT_THROWS_MESSAGE(MeasureIndentation(scene, o), OptionError, c.message);
  }
}

// The files of `rtwin model indent`: every 10th step in the CSV, the table
// and material in the report.
TEST(IndentationTest, ReportAndCsvOfTheResult) {
  IndentationResult r;
  r.scene = "s.xml";
  r.young = 6e4;
  r.poisson = 0.45;
  r.thickness = 0.01;
  r.radius = 0.005;
  for (int k = 1; k <= 12; ++k) r.curve.push_back({1e-4 * k, 0.1 * k, 0.05 * k, 0.2 * k});
  r.table.push_back({0.001, 0.4, 0.2, 0.8});
  r.steps = 99;
  std::ostringstream csv;
  WriteIndentationCsv(r, csv);
  EXPECT_EQ(
      csv.str(),
      "# rtwin model indent: sphere R = 0.005 m into s.xml; E = 60000 Pa, nu = 0.45, h = 0.01 m\n"
      "depth_m,force_N,bonded_layer_N,hertz_N\n"
      "0.0001,0.1,0.05,0.2\n"
      "0.0011,1.1,0.55,2.2\n");
  const nlohmann::json j = IndentationReport(r);
  EXPECT_EQ(j["scene"], "s.xml");
  EXPECT_EQ(j["steps"], 99);
  ASSERT_EQ(j["table"].size(), 1u);
  EXPECT_DOUBLE_EQ(j["table"][0]["ratio"].get<double>(), 2.0);
}

TEST(IndentationTest, DragAtDepthKeepsContactAndPushesOut) {
  ProbeScene p = MakeProbeScene(kMjcf + "scene_training_box.xml", 0.005, 1.2);
  // From 4 mm left of the target to 4 mm right: the sphere stays 1 mm inside
  // the 20 mm patch (its edge at 10 mm, the rigid surround beyond).
  const double depth = 0.003, speed = 0.02, x0 = -0.004;
  const double dt = p.model->opt.timestep;
  for (int i = 0; i < 300; ++i) StepProbe(&p, Eigen::Vector3d(x0, 0, p.radius + 0.001));
  // Down to depth at 5 mm/s, hold 0.2 s.
  for (double z = 0.001; z > -depth; z -= 0.005 * dt) {
    StepProbe(&p, Eigen::Vector3d(x0, 0, p.radius + z));
  }
  for (int i = 0; i < 200; ++i) StepProbe(&p, Eigen::Vector3d(x0, 0, p.radius - depth));
  const double f_static = IndenterForce(p).z();
  EXPECT_GT(f_static, 0.5);
  double min_z = 1e9, worst_angle = 0;
  int lost = 0;
  for (double x = x0; x < -x0; x += speed * dt) {
    StepProbe(&p, Eigen::Vector3d(x, 0, p.radius - depth));
    int contacts = 0;
    const Eigen::Vector3d f = IndenterForce(p, &contacts);
    if (contacts == 0) ++lost;
    min_z = std::min(min_z, f.z());
    worst_angle = std::max(worst_angle, std::atan2(std::hypot(f.x(), f.y()), f.z()));
  }
  std::printf("drag: static %.3f N, least normal force %.3f N, largest tilt %.1f deg\n",
              f_static, min_z, worst_angle * 180 / 3.14159265358979);
  EXPECT_EQ(lost, 0);
  EXPECT_GT(min_z, 0.5 * f_static);
  // Friction 1.2 tilts the force at most atan(1.2) = 50 deg from the normal.
  EXPECT_LT(worst_angle, 55 * 3.14159265358979 / 180);
}

// The needle lying on the patch, pressed into it with the 1.5 N needed to drive
// it through tissue (thesis Table 2.1): the flex carries it; it sinks a few
// mm at most and does not pass through to the floor.
TEST(IndentationTest, NeedlePressedWithTheDrivingForceStaysOnThePad) {
  ProbeScene p = MakeProbeScene(kMjcf + "scene_training_box.xml", 0.005);
  const mjModel* m = p.model.get();
  mjData* d = p.data.get();
  const int needle = m->body_jntadr[mj_name2id(m, mjOBJ_BODY, "needle")];
  const int body = mj_name2id(m, mjOBJ_BODY, "needle");
  ASSERT_GE(needle, 0);
  // Needle centre 4 mm before the target, 0.6 mm above the surface, in the
  // surface's plane (the arc spans -4..4.3 mm along y_S, +-8.3 mm along x_S).
  const Eigen::Vector3d p_W = p.p_WS + p.R_WS * Eigen::Vector3d(0, -0.004, 0.0006);
  double* q = d->qpos + m->jnt_qposadr[needle];
  for (int k = 0; k < 3; ++k) q[k] = p_W[k];
  mju_mat2Quat(q + 3, Eigen::Matrix<double, 3, 3, Eigen::RowMajor>(p.R_WS).data());
  mj_forward(m, d);
  const Eigen::Vector3d n = p.R_WS.col(2);
  const Eigen::Vector3d away(0, 0, 0.05);  // probe well above the pad
  for (int i = 0; i < 200; ++i) StepProbe(&p, away);
  double lowest = 1e9;
  for (int i = 0; i < 1000; ++i) {
    // Ramped up over 0.3 s (the needle weighs 0.1 g: a step load would throw it).
    const double load = 1.5 * std::min(1.0, i / 300.0);
    for (int k = 0; k < 3; ++k) d->xfrc_applied[6 * body + k] = -load * n[k];
    StepProbe(&p, away);
    if (i < 300) continue;
    for (int g = 0; g < m->ngeom; ++g) {
      if (m->geom_bodyid[g] != body) continue;
      // Lowest point of the capsule: its centre less its radius along n.
      lowest = std::min(lowest, n.dot(Eigen::Vector3d(d->geom_xpos + 3 * g) - p.p_WS) -
                                    m->geom_size[3 * g]);
    }
  }
  double on_pad = 0;
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    const bool needle_geom = (c.geom[0] >= 0 && m->geom_bodyid[c.geom[0]] == body) ||
                             (c.geom[1] >= 0 && m->geom_bodyid[c.geom[1]] == body);
    if (!needle_geom || (c.flex[0] != p.flex && c.flex[1] != p.flex)) continue;
    mjtNum f[6];
    mj_contactForce(m, d, i, f);
    on_pad += f[0] * std::abs(n.dot(Eigen::Vector3d(c.frame[0], c.frame[1], c.frame[2])));
  }
  std::printf("needle at 1.5 N: lowest point %.2f mm below the surface, pad force %.3f N\n",
              -lowest * 1e3, on_pad);
  EXPECT_GT(lowest, -0.004);
  EXPECT_NEAR(on_pad, 1.5, 0.1);
}

// `rtwin model indent` on the gel (a frictionless mocap sphere of the
// probe's radius, experiments/indentation.h), 8 mm sample: away from the rod
// within x0.8-1.25 of the bonded layer of the gel's modulus at 1, 2 and 3 mm,
// and the over/away contrast at 3 mm within 10 % of the converged
// finite-element reference (data/palpation/gel_fe_reference.json, made by
// scripts/gel_fe_reference.py; docs/palpation.md).
TEST(IndentationTest, IndentationOfTheGel) {
  IndentationOptions o;
  o.radius = 0.010;
  o.speed = 0.005;
  o.report_depths = {0.001, 0.002, 0.003};
  const std::string scene = twin::PalpationScenePath(kMjcf, 8).string();
  o.at = Eigen::Vector2d(0.03, 0);
  const IndentationResult away = MeasureIndentation(scene, o);
  o.at = Eigen::Vector2d(-0.03, 0);
  const IndentationResult over = MeasureIndentation(scene, o);
  ASSERT_EQ(away.table.size(), 3u);
  ASSERT_EQ(away.table.size(), over.table.size());
  EXPECT_NEAR(away.thickness, 0.018, 1e-9);
  EXPECT_TRUE(away.monotone);
  EXPECT_TRUE(over.monotone);
  for (size_t k = 0; k < away.table.size(); ++k) {
    const IndentationSample& a = away.table[k];
    const IndentationSample& b = over.table[k];
    std::printf("indent at %.1f mm: away %.3f N (layer %.3f N, x%.2f), over the rod %.3f N (x%.3f)\n",
                a.depth * 1e3, a.force, a.analytic, a.force / a.analytic, b.force, b.force / a.force);
    EXPECT_GT(a.force / a.analytic, 0.8) << a.depth;
    EXPECT_LT(a.force / a.analytic, 1.25) << a.depth;
  }
  // The tangent stiffness at 3 mm (least squares over 2.7-3 mm) against the
  // bonded layer's, which is the teleoperator designs' nominal environment
  // stiffness K_e there (the modulus is chosen so, numeric gel_nominal_stiffness).
  double sxx = 0, sxy = 0, sx = 0, sy = 0, sa = 0, sxa = 0;
  int n = 0;
  for (const IndentationSample& c : away.curve) {
    if (c.depth < 0.0027) continue;
    sx += c.depth, sy += c.force, sa += c.analytic;
    sxx += c.depth * c.depth, sxy += c.depth * c.force, sxa += c.depth * c.analytic;
    ++n;
  }
  ASSERT_GT(n, 10);
  const double den = n * sxx - sx * sx;
  const double k_flex = (n * sxy - sx * sy) / den, k_layer = (n * sxa - sx * sa) / den;
  std::printf("tangent stiffness at 3 mm: %.3f N/mm, bonded layer %.3f N/mm (x%.2f)\n", k_flex * 1e-3,
              k_layer * 1e-3, k_flex / k_layer);
  EXPECT_GT(k_flex / k_layer, 0.8);
  EXPECT_LT(k_flex / k_layer, 1.25);
  std::ifstream in(std::string(RTW_SOURCE_DIR) + "/data/palpation/gel_fe_reference.json");
  ASSERT_TRUE(in.good());
  const nlohmann::json ref = nlohmann::json::parse(in);
  const nlohmann::json& ext = ref["samples"]["8"]["extrapolated"];
  ASSERT_EQ(ref["depths_mm"].back().get<double>(), 3.0);
  const double want = ext["contrast"].back().get<double>();
  const double got = over.table.back().force / away.table.back().force;
  std::printf("contrast at 3 mm: %.3f, finite-element reference %.3f (x%.3f)\n", got, want, got / want);
  EXPECT_NEAR(got / want, 1.0, 0.10);
}

}  // namespace
}  // namespace rtw::experiments

namespace rtw::experiments {
namespace {

// A result that is not finite is refused where the report is built, naming
// the field, never written as null.
TEST(IndentationTest, NonFiniteResultIsRefused) {
  IndentationResult r;
  r.scene = "pad.xml";
  r.table.push_back({0.001, NAN, 1.0, 1.0});
  RTW_EXPECT_THROWS_MESSAGE(IndentationReport(r), std::runtime_error,
                            testing::RegexQuote("model indent: indentation.json: 'table[0].force' is not finite"));
}

}  // namespace
}  // namespace rtw::experiments
