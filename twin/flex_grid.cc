#include "rtwin/twin/flex_grid.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

namespace rtw::twin {
namespace {

// MJCF's default inertia box of a flexcomp node (the node's rotational
// inertia; its slide joints never move it).
constexpr double kInertiaBox = 0.005;

// Cells touching node index i of an axis with n cells: 1 on a face, 2 inside.
double CellsTouching(int i, int n) { return i == 0 || i == n ? 1.0 : 2.0; }

}  // namespace

mjsFlex* AddTrilinearGrid(mjSpec* spec, mjsBody* parent, const TrilinearGrid& g,
                          const NodeSelector& pinned) {
  if (spec == nullptr || parent == nullptr) throw std::invalid_argument("AddTrilinearGrid: null spec or parent");
  if (g.name.empty()) throw std::invalid_argument("flex grid: name: must not be empty");
  for (int a = 0; a < 3; ++a) {
    if (g.vertices[a] < 2 || g.vertices[a] > 1000) {
      throw std::invalid_argument(fmt::format("flex grid {}: vertices[{}]: {} is not in [2, 1000]", g.name, a, g.vertices[a]));
    }
    if (g.cells[a] < 0 || g.cells[a] > 256 || (g.cells[a] == 0) != (g.cells[0] == 0) || (g.cells[a] == 0 && pinned)) {
      throw std::invalid_argument(fmt::format(
          "flex grid {}: cells[{}]: {} is not in [1, 256] (0 on every axis: MuJoCo's one cell, no pins)", g.name, a,
          g.cells[a]));
    }
    if (!(std::isfinite(g.spacing_m[a]) && g.spacing_m[a] > 0)) {
      throw std::invalid_argument(fmt::format("flex grid {}: spacing_m[{}]: must be > 0", g.name, a));
    }
  }
  if (!g.center_m.allFinite()) throw std::invalid_argument(fmt::format("flex grid {}: center_m: must be finite", g.name));
  if (!(std::isfinite(g.radius_m) && g.radius_m >= 0)) throw std::invalid_argument(fmt::format("flex grid {}: radius_m: must be >= 0", g.name));
  if (!(std::isfinite(g.mass_kg) && g.mass_kg > 0)) throw std::invalid_argument(fmt::format("flex grid {}: mass_kg: must be > 0", g.name));

  const std::array<int, 3>& n = g.cells;
  const bool default_cells = n[0] == 0;
  auto is_pinned = [&](int i, int j, int k) { return pinned && pinned(i, j, k); };
  double weight = default_cells ? 1 : 0;  // cells touching the free nodes, counted per node
  for (int i = 0; i <= n[0] && !default_cells; ++i) {
    for (int j = 0; j <= n[1]; ++j) {
      for (int k = 0; k <= n[2]; ++k) {
        if (!is_pinned(i, j, k)) weight += CellsTouching(i, n[0]) * CellsTouching(j, n[1]) * CellsTouching(k, n[2]);
      }
    }
  }
  if (weight == 0) throw std::invalid_argument(fmt::format("flex grid {}: every node is pinned", g.name));

  const double pos[3] = {g.center_m.x(), g.center_m.y(), g.center_m.z()};
  const double spacing[3] = {g.spacing_m.x(), g.spacing_m.y(), g.spacing_m.z()};
  mjsFlex* flex = mjs_makeFlex(parent, g.name.c_str(), "grid", 3, "trilinear", g.vertices.data(),
                               default_cells ? nullptr : g.cells.data(),
                               spacing, nullptr, g.radius_m, g.mass_kg, kInertiaBox, /*equality=*/0,
                               /*rigid=*/0, /*flatskin=*/0, /*elastic2d=*/0, pos, nullptr, nullptr, nullptr, nullptr);
  if (flex == nullptr) {
    throw std::invalid_argument(fmt::format("flex grid {}: MuJoCo: {}", g.name, mjs_getError(spec)));
  }
  if (!pinned) return flex;  // MuJoCo's own mass distribution
  // The nodes in MuJoCo's order (i, then j, then k), one body each.
  const std::string parent_name = mjs_getString(mjs_getName(parent->element));
  const double scale = g.mass_kg / weight;
  std::vector<double> node;
  std::vector<mjsElement*> removed;
  int index = 0;
  for (int i = 0; i <= n[0]; ++i) {
    for (int j = 0; j <= n[1]; ++j) {
      for (int k = 0; k <= n[2]; ++k, ++index) {
        const std::string name = fmt::format("{}_{}_{}_{}", g.name, i, j, k);
        mjsBody* body = mjs_findBody(spec, name.c_str());
        if (body == nullptr) throw std::logic_error("AddTrilinearGrid: MuJoCo made no node body " + name);
        if (is_pinned(i, j, k)) {
          node.insert(node.end(), {body->pos[0], body->pos[1], body->pos[2]});
          mjs_setInStringVec(flex->nodebody, index, parent_name.c_str());
          removed.push_back(body->element);
        } else {
          node.insert(node.end(), {0.0, 0.0, 0.0});
          body->mass = CellsTouching(i, n[0]) * CellsTouching(j, n[1]) * CellsTouching(k, n[2]) * scale;
          const double inertia = body->mass * (2.0 * kInertiaBox * kInertiaBox) / 3.0;
          for (double& v : body->inertia) v = inertia;
        }
      }
    }
  }
  for (mjsElement* e : removed) {
    if (mjs_delete(spec, e) != 0) throw std::logic_error("AddTrilinearGrid: MuJoCo could not remove a pinned node");
  }
  if (!removed.empty()) mjs_setDouble(flex->node, node.data(), static_cast<int>(node.size()));
  return flex;
}

}  // namespace rtw::twin
