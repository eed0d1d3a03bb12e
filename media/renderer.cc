#include "rtwin/media/renderer.h"

#include <GL/osmesa.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <stdexcept>

#include <fmt/format.h>

namespace rtw::media {

namespace {

// Every OSMesa and mjr_ call of every Renderer runs under this lock: Debian
// 12's OSMesa (Mesa 22.3, llvmpipe) is not safe with contexts drawing on
// several threads at once (segfaults inside libOSMesa, in mjr_render,
// mjr_readPixels and the panel's drawing, about one `render --camera both`
// in three to five). llvmpipe already rasterizes each draw on all cores;
// the frame workers overlap only the scene updates, copies and encoding.
std::mutex& GlMutex() {
  static std::mutex m;
  return m;
}

}  // namespace

struct Renderer::GlContext {
  OSMesaContext context = nullptr;
  std::vector<std::uint8_t> buffer;  // OSMesa's default framebuffer (unused)
  ~GlContext() {
    const std::lock_guard<std::mutex> gl_lock(GlMutex());
    if (context != nullptr) OSMesaDestroyContext(context);
  }
};

Renderer::Renderer(mjModel* model, int width, int height, int max_geoms, Quality quality,
                   int panel_width)
    : model_(model), width_(width), height_(height),
      buffer_width_(std::max(width, panel_width)), gl_(std::make_unique<GlContext>()) {
  const std::lock_guard<std::mutex> gl_lock(GlMutex());
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192) {
    throw std::invalid_argument(
        fmt::format("image size {} x {} out of range (1..8192)", width, height));
  }
  gl_->context = OSMesaCreateContextExt(OSMESA_RGBA, 24, 8, 0, nullptr);
  if (gl_->context == nullptr) throw std::runtime_error("OSMesa: cannot create a GL context");
  // MuJoCo renders into its own offscreen framebuffer; the window buffer can
  // stay tiny.
  gl_->buffer.resize(4 * 16 * 16);
  if (!OSMesaMakeCurrent(gl_->context, gl_->buffer.data(), GL_UNSIGNED_BYTE, 16, 16)) {
    throw std::runtime_error("OSMesa: cannot make the GL context current");
  }
  model->vis.global.offwidth = std::max(model->vis.global.offwidth, buffer_width_);
  model->vis.global.offheight = std::max(model->vis.global.offheight, height);
  if (quality == Quality::kFast) {
    model->vis.quality.offsamples = 0;
    // Coarser built-in shapes. llvmpipe spends most of a frame on vertex
    // work, and the defaults (28 slices, 16 stacks) make every sphere,
    // capsule and cylinder ~900 triangles: the tool-tip traces alone are
    // hundreds of capsules. At video sizes 12 x 6 looks the same and halves
    // the time per frame.
    model->vis.quality.numslices = std::min(model->vis.quality.numslices, kFastSlices);
    model->vis.quality.numstacks = std::min(model->vis.quality.numstacks, kFastStacks);
    model->vis.quality.numquads = std::min(model->vis.quality.numquads, kFastQuads);
  }
  mjv_defaultScene(&scene_);
  mjv_defaultOption(&option_);
  mjr_defaultContext(&context_);
  mjv_makeScene(model, &scene_, max_geoms);
  mjr_makeContext(model, &context_, mjFONTSCALE_100);
  if (context_.offFBO == 0) {
    mjv_freeScene(&scene_);
    mjr_freeContext(&context_);
    throw std::runtime_error("MuJoCo: no offscreen framebuffer on this OpenGL context");
  }
  mjr_setBuffer(mjFB_OFFSCREEN, &context_);
  if (quality == Quality::kFast) {
    scene_.flags[mjRND_SHADOW] = 0;
    scene_.flags[mjRND_REFLECTION] = 0;
  }
  rgb_buffer_.resize(3 * static_cast<std::size_t>(buffer_width_) * height);
  depth_buffer_.resize(static_cast<std::size_t>(width) * height);
}

Renderer::~Renderer() {
  const std::lock_guard<std::mutex> gl_lock(GlMutex());
  OSMesaMakeCurrent(gl_->context, gl_->buffer.data(), GL_UNSIGNED_BYTE, 16, 16);
  mjr_freeContext(&context_);
  mjv_freeScene(&scene_);
}

namespace {

void DrawOverlay(const Overlay& o, const mjrRect& viewport, const mjrContext* con) {
  if (!o.text.left_top.empty()) {
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPLEFT, viewport, o.text.left_top.c_str(), nullptr, con);
  }
  if (!o.text.right_top.empty()) {
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPRIGHT, viewport, o.text.right_top.c_str(), nullptr,
                con);
  }
  if (!o.text.left_bottom.empty()) {
    if (o.text.warning) {
      // A red band behind the warning text.
      mjr_rectangle(mjrRect{viewport.left, viewport.bottom, viewport.width, 28}, 0.7f, 0.05f,
                    0.05f, 0.85f);
    }
    mjr_overlay(mjFONT_BIG, mjGRID_BOTTOMLEFT, viewport, o.text.left_bottom.c_str(), nullptr,
                con);
  }
  // Limit-margin bars along the right edge, under the top-right text.
  const int bar_w = std::max(40, viewport.width / 8), bar_h = 10, gap = 12;
  int y = viewport.bottom + viewport.height - 70;
  for (const OverlayBar& b : o.bars) {
    const int x = viewport.left + viewport.width - bar_w - 8;
    mjr_rectangle(mjrRect{x, y, bar_w, bar_h}, 0.2f, 0.2f, 0.2f, 0.8f);
    // A violated limit shows as a full red bar.
    const int filled =
        b.violated ? bar_w : static_cast<int>(std::clamp(b.fraction, 0.0, 1.0) * bar_w);
    if (filled > 0) {
      mjr_rectangle(mjrRect{x, y, filled, bar_h}, b.violated ? 0.9f : 0.2f,
                    b.violated ? 0.1f : 0.8f, 0.2f, 0.95f);
    }
    // Label right-aligned against its bar (an overlay in a one-line rect).
    const int label_w = std::max(0, x - viewport.left - 4);
    mjr_overlay(mjFONT_NORMAL, mjGRID_TOPRIGHT, mjrRect{viewport.left, y - 6, label_w, 22},
                b.label.c_str(), nullptr, con);
    y -= bar_h + gap;
  }
}

}  // namespace

GaugeState GaugeStateOf(const PanelGauge& g) {
  if (!g.limits) return GaugeState::kInside;
  if (!(g.value >= g.lo && g.value <= g.hi)) return GaugeState::kBeyond;
  const double near = 0.1 * (g.hi - g.lo);
  return std::min(g.value - g.lo, g.hi - g.value) < near ? GaugeState::kNearLimit
                                                         : GaugeState::kInside;
}

void Renderer::RenderPanel(const Panel& panel, int width, Image* image) {
  const std::lock_guard<std::mutex> gl_lock(GlMutex());
  if (width <= 0 || width > buffer_width_) {
    throw std::invalid_argument(
        fmt::format("panel width {} px out of range (1..{})", width, buffer_width_));
  }
  OSMesaMakeCurrent(gl_->context, gl_->buffer.data(), GL_UNSIGNED_BYTE, 16, 16);
  const mjrRect rect{0, 0, width, height_};
  mjr_rectangle(rect, 0.11f, 0.12f, 0.14f, 1.0f);
  // Rows from the top, each one text line high: the text's lines, the
  // warning, then one row per gauge (the bar behind its label and value).
  const int line = context_.charHeight + 4;
  constexpr int kPad = 6;
  struct Label {
    std::string text;
    int x, y;  // px of the baseline's left end from the panel's bottom left
  };
  std::vector<Label> labels;
  const auto text_width = [&](const std::string& t) {
    int w = 0;
    for (const char c : t) w += (c >= 0 && c < 127) ? context_.charWidth[static_cast<int>(c)] : 0;
    return w;
  };
  int top = height_ - 2;
  const auto row = [&] {
    top -= line;
    return top;  // the row's bottom
  };
  std::size_t start = 0;
  while (!panel.text.empty() && start <= panel.text.size()) {
    const std::size_t end = std::min(panel.text.find('\n', start), panel.text.size());
    labels.push_back({panel.text.substr(start, end - start), kPad, row() + 4});
    start = end + 1;
  }
  if (!panel.warning.empty()) {
    const int y = row();
    mjr_rectangle(mjrRect{0, y, width, line}, 0.7f, 0.05f, 0.05f, 1.0f);
    labels.push_back({panel.warning, kPad, y + 4});
  }
  top -= 4;
  for (const PanelGauge& g : panel.gauges) {
    const int y = row();
    const mjrRect bar{kPad, y + 1, width - 2 * kPad, line - 2};
    mjr_rectangle(bar, 0.24f, 0.25f, 0.28f, 1.0f);
    const std::string value =
        std::isfinite(g.value)
            ? fmt::format("{:.{}f} {} [{:g}, {:g}]", g.value, g.decimals, g.unit, g.lo, g.hi)
            : fmt::format("no value, {} [{:g}, {:g}]", g.unit, g.lo, g.hi);
    labels.push_back({g.label, bar.left + 4, y + 4});
    labels.push_back({value, bar.left + bar.width - 4 - text_width(value), y + 4});
    if (!std::isfinite(g.value)) continue;
    const GaugeState state = GaugeStateOf(g);
    const double f = state == GaugeState::kBeyond
                         ? 1.0
                         : std::clamp((g.value - g.lo) / (g.hi - g.lo), 0.0, 1.0);
    const int filled = static_cast<int>(std::lround(f * bar.width));
    // Dark fills, so that the white text stays readable over them.
    static constexpr float kFill[3][3] = {{0.10f, 0.42f, 0.16f},   // inside
                                          {0.60f, 0.42f, 0.05f},   // near a limit
                                          {0.70f, 0.08f, 0.08f}};  // beyond
    const float* c = kFill[static_cast<int>(state)];
    if (filled > 0) mjr_rectangle(mjrRect{bar.left, bar.bottom, filled, bar.height}, c[0], c[1], c[2], 1.0f);
    // The value's mark: 2 px ticks at the bar's top and bottom edges (the
    // text between them stays readable).
    const int x = std::clamp(bar.left + filled - 1, bar.left, bar.left + bar.width - 2);
    mjr_rectangle(mjrRect{x, bar.bottom, 2, 3}, 1.0f, 0.9f, 0.3f, 1.0f);
    mjr_rectangle(mjrRect{x, bar.bottom + bar.height - 3, 2, 3}, 1.0f, 0.9f, 0.3f, 1.0f);
  }
  // mjr_text places text relative to the current viewport: the panel's.
  glViewport(0, 0, width, height_);
  for (const Label& l : labels) {
    mjr_text(mjFONT_NORMAL, l.text.c_str(), &context_, static_cast<float>(l.x) / width,
             static_cast<float>(l.y) / height_, 0.95f, 0.95f, 0.95f);
  }
  mjr_readPixels(rgb_buffer_.data(), nullptr, rect, &context_);
  image->width = width;
  image->height = height_;
  image->rgb.resize(3 * static_cast<std::size_t>(width) * height_);
  const std::size_t row_bytes = 3 * static_cast<std::size_t>(width);
  for (int y = 0; y < height_; ++y) {
    std::memcpy(&image->rgb[y * row_bytes], &rgb_buffer_[(height_ - 1 - y) * row_bytes], row_bytes);
  }
}

void Renderer::Render(const mjData* data, const mjvCamera& camera, Image* image,
                      const SceneDecorator& decorate, const Overlay* overlay,
                      std::vector<float>* depth) {
  // The scene update and the copies need no GL: only the drawing and the
  // read-back take the lock.
  mjvCamera cam = camera;
  mjv_updateScene(model_, const_cast<mjData*>(data), &option_, nullptr, &cam, mjCAT_ALL,
                  &scene_);
  if (decorate) decorate(&scene_);
  const mjrRect viewport{0, 0, width_, height_};
  {
    const std::lock_guard<std::mutex> gl_lock(GlMutex());
    OSMesaMakeCurrent(gl_->context, gl_->buffer.data(), GL_UNSIGNED_BYTE, 16, 16);
    mjr_render(viewport, &scene_, &context_);
    if (overlay != nullptr) DrawOverlay(*overlay, viewport, &context_);
    mjr_readPixels(rgb_buffer_.data(), depth ? depth_buffer_.data() : nullptr, viewport,
                   &context_);
  }
  // OpenGL's rows run bottom to top.
  image->width = width_;
  image->height = height_;
  image->rgb.resize(3 * static_cast<std::size_t>(width_) * height_);
  const std::size_t row = 3 * static_cast<std::size_t>(width_);
  for (int y = 0; y < height_; ++y) {
    std::memcpy(&image->rgb[y * row], &rgb_buffer_[(height_ - 1 - y) * row], row);
  }
  if (depth != nullptr) {
    // Depth buffer values to metres (MuJoCo's reversed-Z convention).
    const double extent = model_->stat.extent;
    const double znear = model_->vis.map.znear * extent, zfar = model_->vis.map.zfar * extent;
    depth->resize(depth_buffer_.size());
    for (int y = 0; y < height_; ++y) {
      for (int x = 0; x < width_; ++x) {
        const double z = depth_buffer_[(height_ - 1 - y) * width_ + x];
        (*depth)[y * width_ + x] =
            static_cast<float>(znear / (1.0 - z * (1.0 - znear / zfar)));
      }
    }
  }
}

void Renderer::RenderSegmentation(const mjData* data, const mjvCamera& camera,
                                  std::vector<int>* ids, std::vector<int>* types) {
  scene_.flags[mjRND_SEGMENT] = 1;
  scene_.flags[mjRND_IDCOLOR] = 1;
  Image image;
  Render(data, camera, &image);
  scene_.flags[mjRND_SEGMENT] = 0;
  scene_.flags[mjRND_IDCOLOR] = 0;
  const std::size_t n = static_cast<std::size_t>(width_) * height_;
  ids->assign(n, -1);
  types->assign(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const int segid = image.rgb[3 * i] + 256 * image.rgb[3 * i + 1] +
                      65536 * image.rgb[3 * i + 2] - 1;
    if (segid < 0 || segid >= scene_.ngeom) continue;
    (*ids)[i] = scene_.geoms[segid].objid;
    (*types)[i] = scene_.geoms[segid].objtype;
  }
}

mjvCamera FixedCamera(const mjModel* m, const std::string& name) {
  const int id = mj_name2id(m, mjOBJ_CAMERA, name.c_str());
  if (id < 0) {
    std::string have;
    for (int i = 0; i < m->ncam; ++i) {
      const char* n = mj_id2name(m, mjOBJ_CAMERA, i);
      have += std::string(have.empty() ? "" : ", ") + (n ? n : "?");
    }
    throw std::invalid_argument(fmt::format("the model has no camera '{}' (it has: {})", name,
                                            have.empty() ? "none" : have));
  }
  mjvCamera cam;
  mjv_defaultCamera(&cam);
  cam.type = mjCAMERA_FIXED;
  cam.fixedcamid = id;
  return cam;
}

mjvCamera OrbitCamera(const double lookat[3], double distance, double elevation,
                      double azimuth) {
  mjvCamera cam;
  mjv_defaultCamera(&cam);
  cam.type = mjCAMERA_FREE;
  for (int i = 0; i < 3; ++i) cam.lookat[i] = lookat[i];
  cam.distance = distance;
  cam.elevation = elevation;
  cam.azimuth = azimuth;
  return cam;
}

bool AddArrow(mjvScene* scn, const double from[3], const double to[3], double width,
              const float rgba[4]) {
  if (scn->ngeom >= scn->maxgeom) return false;
  const double d[3] = {to[0] - from[0], to[1] - from[1], to[2] - from[2]};
  if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < 1e-12) return false;
  mjvGeom* g = &scn->geoms[scn->ngeom++];
  mjv_initGeom(g, mjGEOM_NONE, nullptr, nullptr, nullptr, rgba);
  mjv_connector(g, mjGEOM_ARROW, width, from, to);
  g->category = mjCAT_DECOR;
  return true;
}

Image SideBySide(const std::vector<const Image*>& images) {
  Image out;
  if (images.empty()) return out;
  out.height = images.front()->height;
  for (const Image* i : images) {
    if (i->height != out.height) throw std::invalid_argument("SideBySide: heights differ");
    out.width += i->width;
  }
  out.rgb.resize(3 * static_cast<std::size_t>(out.width) * out.height);
  for (int y = 0; y < out.height; ++y) {
    int x = 0;
    for (const Image* i : images) {
      std::memcpy(out.pixel(x, y), i->pixel(0, y), 3 * static_cast<std::size_t>(i->width));
      x += i->width;
    }
  }
  return out;
}

Image SideBySide(const Image& a, const Image& b) {
  if (a.height != b.height) throw std::invalid_argument("SideBySide: heights differ");
  Image out;
  out.width = a.width + b.width;
  out.height = a.height;
  out.rgb.resize(3 * static_cast<std::size_t>(out.width) * out.height);
  for (int y = 0; y < out.height; ++y) {
    std::memcpy(out.pixel(0, y), a.pixel(0, y), 3 * a.width);
    std::memcpy(out.pixel(a.width, y), b.pixel(0, y), 3 * b.width);
  }
  return out;
}

}  // namespace rtw::media
