// Headless rendering of MuJoCo models with MuJoCo's renderer (mjr_*) on an
// OSMesa context: no X server, no GPU (Mesa's llvmpipe on the CPU).
#ifndef RTW_MEDIA_RENDERER_H_
#define RTW_MEDIA_RENDERER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

namespace rtw::media {

// An RGB image, rows top to bottom, 3 bytes per pixel.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
  std::uint8_t* pixel(int x, int y) { return &rgb[3 * (static_cast<std::size_t>(y) * width + x)]; }
  const std::uint8_t* pixel(int x, int y) const {
    return &rgb[3 * (static_cast<std::size_t>(y) * width + x)];
  }
};

// Text and bars drawn over a frame after the scene (mjr_overlay, mjr_rectangle).
struct OverlayText {
  std::string left_top, right_top, left_bottom;  // lines separated by '\n'
  bool warning = false;  // draw left_bottom in red (e.g. the yaw singularity)
};
struct OverlayBar {
  std::string label;
  double fraction = 0;  // 0..1 of the bar filled (limit margin)
  bool violated = false;  // a full red bar instead
};
struct Overlay {
  OverlayText text;
  std::vector<OverlayBar> bars;  // drawn at the right edge, top to bottom
};

// A side panel drawn beside the views (never over them): text lines, a
// warning line and gauges, each a value on its range with units.
struct PanelGauge {
  std::string label;      // e.g. "left yaw"
  double value = 0;       // in `unit`; NaN: no value (an empty bar)
  double lo = 0, hi = 1;  // the range, in `unit`
  std::string unit;       // e.g. "deg", "mm", "N"
  int decimals = 1;       // of the value
  // The range's ends are limits (amber near one, red beyond); false: a scale
  // only (the bar clamped, always green).
  bool limits = true;
};
struct Panel {
  std::string text;     // lines separated by '\n', at the top
  std::string warning;  // drawn in red under the text ("": none)
  std::vector<PanelGauge> gauges;  // under the text, top to bottom
};
// The gauges' bar: green inside the range, amber within 10 % of the range
// from a limit, red at or beyond one (the bar then full).
enum class GaugeState { kInside, kNearLimit, kBeyond };
GaugeState GaugeStateOf(const PanelGauge& gauge);

// Adds geoms to the scene after mjv_updateScene (traces, point clouds).
using SceneDecorator = std::function<void(mjvScene*)>;

// kFast: no shadows, reflections or multisampling (what llvmpipe renders at
// video rates; shadows alone cost ~4x) and built-in shapes tessellated at
// most kFastSlices x kFastStacks (box faces kFastQuads); kFull: the model's
// own settings.
enum class Quality { kFast, kFull };
inline constexpr int kFastSlices = 12, kFastStacks = 6, kFastQuads = 2;

class Renderer {
 public:
  // Creates the OSMesa context and MuJoCo's rendering context for `model`.
  // Raises the model's offscreen buffer to width x height if it is smaller
  // (and, for kFast, sets its offscreen multisampling to 0 and lowers its
  // tessellation, vis.quality, to the kFast limits).
  // Throws std::runtime_error when no OpenGL context can be made.
  // `panel_width` (px): the widest side panel RenderPanel will draw (the
  // offscreen buffer is raised to it).
  Renderer(mjModel* model, int width, int height, int max_geoms = 20000,
           Quality quality = Quality::kFast, int panel_width = 0);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  int width() const { return width_; }
  int height() const { return height_; }
  mjvOption& options() { return option_; }
  mjvScene& scene() { return scene_; }

  // Renders `data` from `camera` into `image` (resized to the renderer's
  // size), with an optional decorator and overlay; depth (m, per pixel, top
  // row first) when `depth` is not null.
  void Render(const mjData* data, const mjvCamera& camera, Image* image,
              const SceneDecorator& decorate = nullptr, const Overlay* overlay = nullptr,
              std::vector<float>* depth = nullptr);

  // Renders `panel` into `image`, `width` x height() px (`width` at most the
  // renderer's panel_width or width).
  void RenderPanel(const Panel& panel, int width, Image* image);

  // Segmentation render: each pixel's object id (-1 for background) and type.
  void RenderSegmentation(const mjData* data, const mjvCamera& camera,
                          std::vector<int>* ids, std::vector<int>* types);

 private:
  struct GlContext;
  const mjModel* model_;
  int width_, height_, buffer_width_;
  std::unique_ptr<GlContext> gl_;
  mjvScene scene_;
  mjvOption option_;
  mjrContext context_;
  std::vector<std::uint8_t> rgb_buffer_;
  std::vector<float> depth_buffer_;
};

// A fixed camera of the model by name; throws std::invalid_argument listing
// the model's cameras when there is none by that name.
mjvCamera FixedCamera(const mjModel* model, const std::string& name);

// A free camera looking at `lookat` from `distance` (m) at elevation and
// azimuth (deg, MuJoCo's convention), for orbits.
mjvCamera OrbitCamera(const double lookat[3], double distance, double elevation,
                      double azimuth);

// Adds an arrow (mjGEOM_ARROW, category decor) from `from` to `to` (world,
// m), shaft `width` m, to the scene in a SceneDecorator. Returns false, and
// adds nothing, when the scene is full or the arrow shorter than 1e-6 m.
bool AddArrow(mjvScene* scene, const double from[3], const double to[3], double width,
              const float rgba[4]);

// Puts two images side by side (same height).
Image SideBySide(const Image& left, const Image& right);
// Puts images side by side, left to right (same height).
Image SideBySide(const std::vector<const Image*>& images);

}  // namespace rtw::media

#endif  // RTW_MEDIA_RENDERER_H_
