// `rtwin render` as one library call, for the CLI (cli/media_commands.cc)
// and the Python package (rtwin.render) alike: a video (H.264 .mp4) or a
// still (.png, the last frame) of the twin at its home pose, following a
// joint trajectory through the servo (the stepping loop, as `rtwin sim`), or
// posed by a kinematic replay (joints_<arm>.csv of `rtwin replay`), with
// tool-tip traces and, for a replay, limit bars and IK statuses.
#ifndef RTW_MEDIA_RENDER_H_
#define RTW_MEDIA_RENDER_H_

#include <functional>
#include <string>

#include "rtwin/media/renderer.h"

namespace rtw::media {

// Width (px) of the side panel right of the views.
inline constexpr int kRenderPanelWidth = 320;

// Which view: the model's "laparoscope" or "overview" camera, the two side
// by side (the frame twice as wide), or any fixed camera of the model by name.
enum class CameraView { kLaparoscope, kOverview, kBoth, kNamed };

struct RenderCamera {
  CameraView view = CameraView::kLaparoscope;
  std::string name;  // kNamed: the model's camera
};

// The front ends' word: "laparoscope", "overview", "both", else a camera
// name (checked against the model when rendering).
RenderCamera RenderCameraFromWord(const std::string& word);

// "fast" or "full"; else std::invalid_argument "<option> '<word>': ..."
// (`option`: the CLI's flag, Python's keyword).
Quality ParseQualityWord(const std::string& word, const char* option);

// A bad value throws rtw::OptionError naming its field (the CLI shows its
// flag, `--width`; Python the keyword, `width`).
struct RenderOptions {
  std::string scene;  // MJCF scene (required)
  // The motion: a folder of `rtwin replay` (joints_left.csv and/or
  // joints_right.csv), or a joint trajectory CSV (twin/simulation.h) driven
  // through the servo; neither: the home pose.
  std::string replay;
  // The trial of a multi-trial replay folder (its "# trial: NAME" in
  // joints_<arm>.csv); "" for a folder of one trial.
  std::string trial;
  std::string joints;
  RenderCamera camera;
  int width = 640, height = 480;  // px, per camera: [16, 4096]
  double fps = 30;                // frames per second: [1, 240]
  double duration = -1;           // s, [0, 3600]; < 0: 2 s at home, else the whole motion
  Quality quality = Quality::kFast;
  // Rendering threads, each with its own OSMesa context: [0, 64]; 0: all
  // cores; 1 (default): the single-thread renderer on the caller's thread.
  // The frames are the same for every count. The GL calls of all contexts
  // are serialized (Mesa 22's OSMesa is not thread-safe) and llvmpipe
  // rasterizes on all cores anyway, so more threads overlap only the scene
  // updates and copies (docs/benchmarks.md).
  int threads = 1;
  int crf = 20;     // x264 quality, 0 (lossless) .. 51
  std::string out;  // .mp4 (video) or .png (the frame at `duration`)
};

struct RenderResult {
  std::string path;   // options.out, written
  std::string title;  // drawn in the top left: "home pose", "replay <trial>", "simulation <file>"
  int frames = 0;     // frames rendered and written (1 for a still)
  // px of each frame: the view(s) side by side, then the side panel
  // (kRenderPanelWidth px) with the time, title, IK statuses and joint gauges.
  int width = 0, height = 0;
  int threads = 0;  // rendering threads used
  // Timings (s of wall time): rendering (the frame loop's wall time outside
  // the encoder's calls), encoding (feeding ffmpeg and writing), the whole call.
  double render_seconds = 0, encode_seconds = 0, total_seconds = 0;
};

// Renders and writes options.out (atomically: no partial file on an error).
// Throws rtw::OptionError for a bad option (`trial` when a multi-trial
// folder has no trial picked, or not that one: the message lists the
// folder's trials), InputError or
// std::invalid_argument for bad input files (scene, replay folder, joints,
// an unreachable first sample, an unknown camera), std::runtime_error when
// the output cannot be written. `frame_done` (optional) is called after each
// frame (on the calling thread, in order) with the frames done and the total.
RenderResult RenderVideo(const RenderOptions& options,
                         const std::function<void(int done, int total)>& frame_done = nullptr);

}  // namespace rtw::media

#endif  // RTW_MEDIA_RENDER_H_
