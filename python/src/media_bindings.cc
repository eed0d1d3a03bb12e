// rtwin.render: `rtwin render` (media/render.h) through the same library call
// as the CLI: a video (.mp4) or still (.png) of the twin at home, following a
// joint trajectory, or posed by a replay folder; the typed result (frames,
// sizes, timings). Bad options raise ValueError naming the argument.
#include <optional>
#include <string>

#include <fmt/format.h>

#include <nanobind/stl/string.h>

#include "python/src/bindings.h"
#include "rtwin/media/render.h"
#include "rtwin/media/workspace.h"
#include "rtwin/src/base/errors.h"

namespace rtw::python {

namespace {
void BindWorkspace(nb::module_& m);
}  // namespace

void BindMedia(nb::module_& m) {
  BindWorkspace(m);
  nb::class_<media::RenderResult>(m, "RenderResult", "What rtwin.render wrote.")
      .def_ro("path", &media::RenderResult::path, "The file written (out).")
      .def_ro("title", &media::RenderResult::title,
              "The title drawn top left: 'home pose', 'replay <trial>', 'simulation <file>'.")
      .def_ro("frames", &media::RenderResult::frames,
              "Frames rendered and written (1 for a still).")
      .def_ro("width", &media::RenderResult::width,
              "Frame width (px): the view (camera='both': two) and the side panel.")
      .def_ro("height", &media::RenderResult::height, "Frame height (px).")
      .def_ro("threads", &media::RenderResult::threads, "Rendering threads used.")
      .def_ro("render_seconds", &media::RenderResult::render_seconds, "Wall time rendering (s).")
      .def_ro("encode_seconds", &media::RenderResult::encode_seconds,
              "Wall time encoding and writing (s).")
      .def_ro("total_seconds", &media::RenderResult::total_seconds, "Wall time of the call (s).")
      .def("__repr__", [](const media::RenderResult& r) {
        return "RenderResult(path='" + r.path + "', frames=" + std::to_string(r.frames) + ", " +
               std::to_string(r.width) + "x" + std::to_string(r.height) + ")";
      });

  m.def(
      "render",
      [](const nb::handle& out, const nb::handle& scene, const nb::handle& replay,
         const nb::handle& joints, const std::string& camera, int width, int height, double fps,
         const nb::handle& duration, const std::string& quality, int crf,
         const nb::handle& trial, int threads) {
        media::RenderOptions o;
        o.out = RequiredPathArgument(out, "out");
        o.scene = scene.is_none() ? MjcfDir() + "/scene.xml" : PathArgument(scene, "scene");
        o.replay = PathArgument(replay, "replay");
        o.joints = PathArgument(joints, "joints");
        o.camera = media::RenderCameraFromWord(camera);
        o.width = width;
        o.height = height;
        o.fps = fps;
        // None is the library's default (< 0); a number must be in its range.
        const std::optional<double> d = OptionalNumberArgument(duration, "duration");
        if (d && !(*d >= 0 && *d <= 3600)) {
          throw OptionError("duration", fmt::format("must be in [0, 3600] s or None (got {})", *d));
        }
        o.duration = d.value_or(-1.0);
        o.quality = media::ParseQualityWord(quality, "quality");
        o.crf = crf;
        o.trial = trial.is_none() ? "" : nb::cast<std::string>(trial);
        o.threads = threads;
        nb::gil_scoped_release release;
        return media::RenderVideo(o);
      },
      nb::arg("out"), nb::arg("scene") = nb::none(), nb::arg("replay") = nb::none(),
      nb::arg("joints") = nb::none(), nb::arg("camera") = "laparoscope", nb::arg("width") = 640,
      nb::arg("height") = 480, nb::arg("fps") = 30.0, nb::arg("duration") = nb::none(),
      nb::arg("quality") = "fast", nb::arg("crf") = 20, nb::arg("trial") = nb::none(),
      nb::arg("threads") = 1,
      "`rtwin render`: renders the twin headless (OSMesa) into out, an H.264 .mp4 or a .png "
      "(the frame at duration). scene: MJCF (None: MJCF_DIR/scene.xml, the training box); "
      "replay: a folder of rtwin replay (joints_<arm>.csv), or joints: a joint trajectory CSV "
      "t,arm,l1,l2,l3,t6,m5,m6,grip driven through the servo; neither: the home pose. camera: "
      "'laparoscope', 'overview', 'both' (side by side) or a camera of the model; width, height "
      "(px per camera, 16..4096), fps (1..240), duration (s; None: 2 s at home, else the whole "
      "motion), quality ('fast' or 'full'), crf (x264, 0..51), trial (the trial of a multi-trial "
      "replay folder), threads (0..64; 0: all cores, 1 (default): one thread; the frames are "
      "the same). "
      "Frames: the view(s), then a 320 px side panel (time, title, IK statuses, joint gauges "
      "with values, ranges and units). Returns a RenderResult. The file "
      "appears only when complete; bad options raise ValueError naming the argument. The GIL is "
      "released.");
}

namespace {

void BindWorkspace(nb::module_& m) {
  nb::class_<media::WorkspaceResult>(m, "WorkspaceResult", "What rtwin.workspace wrote.")
      .def_ro("path", &media::WorkspaceResult::path, "The file written (out).")
      .def_ro("points", &media::WorkspaceResult::points, "Reachable points of the cloud.")
      .def_ro("in_cone", &media::WorkspaceResult::in_cone, "Points within the cone.")
      .def_ro("frames", &media::WorkspaceResult::frames, "Frames written (1 for a still).")
      .def_ro("width", &media::WorkspaceResult::width, "Frame width (px).")
      .def_ro("height", &media::WorkspaceResult::height, "Frame height (px).")
      .def_ro("threads", &media::WorkspaceResult::threads, "Rendering threads used.")
      .def_ro("render_seconds", &media::WorkspaceResult::render_seconds,
              "Wall time of the frame loop outside encoding (s).")
      .def_ro("encode_seconds", &media::WorkspaceResult::encode_seconds,
              "Wall time encoding and writing (s).")
      .def_ro("total_seconds", &media::WorkspaceResult::total_seconds, "Wall time of the call (s).");
  m.def(
      "workspace",
      [](const nb::handle& out, const nb::handle& scene, const std::string& arm, int samples,
         double cone, int width, int height, double fps, double duration,
         const std::string& quality, int crf, int threads) {
        media::WorkspaceOptions o;
        o.out = RequiredPathArgument(out, "out");
        o.scene = scene.is_none() ? MjcfDir() + "/scene.xml" : PathArgument(scene, "scene");
        o.arm = arm;
        o.samples = samples;
        o.cone_deg = cone;
        o.width = width;
        o.height = height;
        o.fps = fps;
        o.duration = duration;
        o.quality = media::ParseQualityWord(quality, "quality");
        o.crf = crf;
        o.threads = threads;
        nb::gil_scoped_release release;
        return media::RenderWorkspace(o);
      },
      nb::arg("out"), nb::arg("scene") = nb::none(), nb::arg("arm") = "left",
      nb::arg("samples") = 18, nb::arg("cone") = 30.0, nb::arg("width") = 640,
      nb::arg("height") = 480, nb::arg("fps") = 30.0, nb::arg("duration") = 6.0,
      nb::arg("quality") = "fast", nb::arg("crf") = 20, nb::arg("threads") = 1,
      "`rtwin workspace`: the reachable workspace of one arm's gross stage as a point cloud "
      "in the scene, a still (.png) or an orbit video (.mp4) into out. arm: 'left' or "
      "'right'; samples: grid points per leg stroke (4..60); cone: half-angle (deg) around "
      "straight down (0..180); width, height (px, 16..4096), fps (1..240), duration (s of the "
      "orbit, 0.1..600), quality ('fast' or 'full'), crf (0..51), threads (0..64; 0: all "
      "cores, 1 (default): one thread). Returns a WorkspaceResult; bad options raise "
      "ValueError naming the argument.");
}

}  // namespace

}  // namespace rtw::python
