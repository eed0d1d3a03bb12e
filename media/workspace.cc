#include "rtwin/media/workspace.h"

#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>

#include <fmt/format.h>

#include "rtwin/media/frame_queue.h"
#include "rtwin/media/video.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/twin/arm_binding.h"
#include "rtwin/twin/model.h"

namespace rtw::media {
namespace {


// A unit icosahedron: 12 vertices, 20 faces (counter-clockwise from outside).
void Icosahedron(std::vector<Eigen::Vector3d>* v, std::vector<std::array<int, 3>>* f) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  *v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
        {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (Eigen::Vector3d& p : *v) p.normalize();
  *f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
        {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
        {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
}

void AddCloudGeom(mjSpec* spec, const std::vector<Eigen::Vector3d>& centres, double radius,
                  const char* name, const float rgba[4]) {
  if (centres.empty()) return;
  std::vector<Eigen::Vector3d> unit;
  std::vector<std::array<int, 3>> faces;
  Icosahedron(&unit, &faces);
  std::vector<float> vert;
  std::vector<int> face;
  vert.reserve(centres.size() * unit.size() * 3);
  face.reserve(centres.size() * faces.size() * 3);
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const int base = static_cast<int>(i * unit.size());
    for (const Eigen::Vector3d& u : unit) {
      for (int k = 0; k < 3; ++k) vert.push_back(static_cast<float>(centres[i][k] + radius * u[k]));
    }
    for (const auto& tri : faces) {
      for (int k = 0; k < 3; ++k) face.push_back(base + tri[k]);
    }
  }
  mjsMesh* mesh = mjs_addMesh(spec, nullptr);
  mjs_setName(mesh->element, (std::string(name) + "_mesh").c_str());
  mjs_setFloat(mesh->uservert, vert.data(), static_cast<int>(vert.size()));
  mjs_setInt(mesh->userface, face.data(), static_cast<int>(face.size()));
  mesh->inertia = mjMESH_INERTIA_SHELL;
  mjsGeom* geom = mjs_addGeom(mjs_findBody(spec, "world"), nullptr);
  mjs_setName(geom->element, name);
  geom->type = mjGEOM_MESH;
  mjs_setString(geom->meshname, (std::string(name) + "_mesh").c_str());
  geom->contype = 0;
  geom->conaffinity = 0;
  for (int k = 0; k < 4; ++k) geom->rgba[k] = rgba[k];
}

void CheckOptions(const WorkspaceOptions& o) {
  if (!HasExtension(o.out, ".png") && !HasExtension(o.out, ".mp4")) {
    throw OptionError("out", fmt::format("give a .mp4 or .png file, not '{}'", o.out));
  }
  if (o.scene.empty()) throw OptionError("scene", "give the MJCF scene");
  if (o.arm != "left" && o.arm != "right") {
    throw OptionError("arm", fmt::format("expected left or right (got '{}')", o.arm));
  }
  const auto range = [](double x, double lo, double hi, const char* field) {
    if (!(x >= lo && x <= hi)) {
      throw OptionError(field, fmt::format("must be in [{}, {}] (got {})", lo, hi, x));
    }
  };
  range(o.samples, 4, 60, "samples");
  range(o.cone_deg, 0, 180, "cone");
  range(o.width, 16, 4096, "width");
  range(o.height, 16, 4096, "height");
  range(o.fps, 1, 240, "fps");
  range(o.duration, 0.1, 600, "duration");
  range(o.threads, 0, 64, "threads");
  range(o.crf, 0, 51, "crf");
  CheckVideoTarget(o.out);  // a bad --out fails before the scene is loaded
}

}  // namespace

void DrawWorkspace(const std::vector<WorkspacePoint>& points, double radius, mjvScene* scn) {
  const mjtNum size[3] = {radius, radius, radius};
  const mjtNum mat[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  for (const WorkspacePoint& p : points) {
    if (scn->ngeom >= scn->maxgeom) break;
    mjvGeom* geom = &scn->geoms[scn->ngeom++];
    const mjtNum pos[3] = {p.p_W.x(), p.p_W.y(), p.p_W.z()};
    mjv_initGeom(geom, mjGEOM_SPHERE, size, pos, mat,
                 p.in_cone ? kWorkspaceInConeRgba : kWorkspaceReachableRgba);
    geom->category = mjCAT_DECOR;
  }
}

void AddWorkspaceCloud(mjSpec* spec, const std::vector<WorkspacePoint>& points, double radius) {
  std::vector<Eigen::Vector3d> in_cone, reachable;
  for (const WorkspacePoint& p : points) (p.in_cone ? in_cone : reachable).push_back(p.p_W);
  AddCloudGeom(spec, in_cone, radius, "workspace_in_cone", kWorkspaceInConeRgba);
  AddCloudGeom(spec, reachable, radius, "workspace_reachable", kWorkspaceReachableRgba);
}

WorkspaceResult RenderWorkspace(const WorkspaceOptions& o,
                                const std::function<void(int done, int total)>& frame_done) {
  const auto t_start = Clock::now();
  CheckOptions(o);
  const bool png = HasExtension(o.out, ".png");
  constexpr double kRadius = 0.0025;  // m, each point's sphere
  // The points from the scene as given, then the scene with the cloud.
  twin::ModelPtr model = twin::LoadModel(o.scene);
  std::string prefix = o.arm + "_";
  if (twin::ArmPrefixes(model.get()) == std::vector<std::string>{""}) prefix = "";
  std::vector<WorkspacePoint> points;
  {
    // A scene without that arm: a fault of the file, named.
    const twin::ArmBinding arm = [&] {
      if (twin::ArmPrefixes(model.get()).empty()) throw InputError(o.scene, 0, 0, "no RTW arm in this model");
      try {
        return twin::BindArm(model.get(), prefix);
      } catch (const std::invalid_argument& e) {
        throw InputError(o.scene, 0, 0, fmt::format("no arm '{}' in this model ({})", o.arm, e.what()));
      }
    }();
    const SlaveGeometry g = twin::GeometryFromModel(model.get(), arm);
    points = GrossStageWorkspace(g, twin::BaseInWorld(model.get(), arm), o.samples,
                                 Eigen::Vector3d(0, 0, -1), o.cone_deg * kPi / 180);
  }
  if (points.empty()) throw std::runtime_error("no reachable configuration found");
  WorkspaceResult result;
  result.path = o.out;
  result.points = static_cast<int>(points.size());
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : points) {
    result.in_cone += p.in_cone;
    centre += p.p_W;
  }
  centre /= static_cast<double>(points.size());
  if (o.drawing == CloudDrawing::kMesh) {
    char error[1024] = "";
    twin::SpecPtr spec(mj_parseXML(o.scene.c_str(), nullptr, error, sizeof error));
    if (!spec) throw std::invalid_argument(fmt::format("{}: cannot load MuJoCo model: {}", o.scene, error));
    AddWorkspaceCloud(spec.get(), points, kRadius);
    model = twin::CompileSpec(spec.get(), o.scene);
  }
  mjModel* m = model.get();
  twin::DataPtr d = twin::MakeData(m);
  const int key = mj_name2id(m, mjOBJ_KEY, "home");
  if (key >= 0) mj_resetDataKeyframe(m, d.get(), key);
  mj_forward(m, d.get());

  Overlay overlay;
  overlay.text.left_top = fmt::format("{} arm: reachable workspace of the wrist centre\n{} "
                                      "points, {} can point within {:g} deg of down",
                                      o.arm, points.size(), result.in_cone, o.cone_deg);
  const int frames = png ? 1 : std::max(1, static_cast<int>(std::lround(o.duration * o.fps)));
  std::unique_ptr<VideoWriter> video;
  if (!png) {
    VideoOptions vo;
    vo.fps = o.fps;
    vo.crf = o.crf;
    video = std::make_unique<VideoWriter>(o.out, o.width, o.height, vo);
  }
  FrameSink sink(std::move(video), o.out, frames, frame_done);
  const int threads = png ? 1 : RenderThreads(o.threads);
  const int max_geoms = o.drawing == CloudDrawing::kSpheres ? 40000 : 2000;
  FrameQueue queue(
      threads, [&] { return std::make_unique<Renderer>(m, o.width, o.height, max_geoms, o.quality); },
      [&](const Image& frame) { sink(frame); });
  // The pose is the same in every frame; each frame in flight reads its own
  // copy (mjv_updateScene takes the data as writable).
  std::vector<twin::DataPtr> slots;
  for (int i = 0; i < queue.capacity(); ++i) {
    slots.push_back(twin::MakeData(m));
    mj_copyData(slots.back().get(), m, d.get());
  }
  const bool spheres = o.drawing == CloudDrawing::kSpheres;
  const auto t_loop = Clock::now();
  for (int f = 0; f < frames; ++f) {
    const mjvCamera cam = OrbitCamera(centre.data(), 0.9, -25, 90.0 + 360.0 * f / frames);
    mjData* data = slots[f % queue.capacity()].get();
    queue.Submit([&, cam, data](Renderer& r, Image* out) {
      if (spheres) {
        r.Render(data, cam, out, [&](mjvScene* scn) { DrawWorkspace(points, kRadius, scn); }, &overlay);
      } else {
        r.Render(data, cam, out, nullptr, &overlay);
      }
    });
  }
  queue.Finish();
  result.render_seconds = Seconds(t_loop, Clock::now()) - sink.encode_seconds();
  sink.Finish();
  result.encode_seconds = sink.encode_seconds();
  result.frames = frames;
  result.width = o.width;
  result.height = o.height;
  result.threads = threads;
  result.total_seconds = Seconds(t_start, Clock::now());
  return result;
}

}  // namespace rtw::media
