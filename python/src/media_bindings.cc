// rtwin.render: `rtwin render` (media/render.h) through the same library call
// as the CLI: a video (.mp4) or still (.png) of the twin at home, following a
// joint trajectory, or posed by a replay folder; the typed result (frames,
// sizes, timings). Bad options raise ValueError naming the argument.
#include <optional>
#include <string>

#include <fmt/format.h>

#include <nanobind/stl/string.h>

#include "media/render.h"
#include "python/src/bindings.h"
#include "src/base/errors.h"

namespace rtw::python {

void BindMedia(nb::module_& m) {
  nb::class_<media::RenderResult>(m, "RenderResult", "What rtwin.render wrote.")
      .def_ro("path", &media::RenderResult::path, "The file written (out).")
      .def_ro("title", &media::RenderResult::title,
              "The title drawn top left: 'home pose', 'replay <trial>', 'simulation <file>'.")
      .def_ro("frames", &media::RenderResult::frames,
              "Frames rendered and written (1 for a still).")
      .def_ro("width", &media::RenderResult::width,
              "Frame width (px; camera='both': twice the width asked for).")
      .def_ro("height", &media::RenderResult::height, "Frame height (px).")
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
         const nb::handle& duration, const std::string& quality, int crf) {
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
        nb::gil_scoped_release release;
        return media::RenderVideo(o);
      },
      nb::arg("out"), nb::arg("scene") = nb::none(), nb::arg("replay") = nb::none(),
      nb::arg("joints") = nb::none(), nb::arg("camera") = "laparoscope", nb::arg("width") = 640,
      nb::arg("height") = 480, nb::arg("fps") = 30.0, nb::arg("duration") = nb::none(),
      nb::arg("quality") = "fast", nb::arg("crf") = 20,
      "`rtwin render`: renders the twin headless (OSMesa) into out, an H.264 .mp4 or a .png "
      "(the frame at duration). scene: MJCF (None: MJCF_DIR/scene.xml, the training box); "
      "replay: a folder of rtwin replay (joints_<arm>.csv), or joints: a joint trajectory CSV "
      "t,arm,l1,l2,l3,t6,m5,m6,grip driven through the servo; neither: the home pose. camera: "
      "'laparoscope', 'overview', 'both' (side by side) or a camera of the model; width, height "
      "(px per camera, 16..4096), fps (1..240), duration (s; None: 2 s at home, else the whole "
      "motion), quality ('fast' or 'full'), crf (x264, 0..51). Returns a RenderResult. The file "
      "appears only when complete; bad options raise ValueError naming the argument. The GIL is "
      "released.");
}

}  // namespace rtw::python
