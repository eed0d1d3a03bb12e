// A trilinear grid flex built through mjSpec, with pinned nodes.
//
// MuJoCo's mjs_makeFlex makes the grid flexcomp of MJCF (bodies and slide
// joints for the nodes of a trilinear or quadratic flex) but has no pins.
// AddTrilinearGrid makes the grid with mjs_makeFlex and then pins the nodes
// `pinned` selects as MJCF's <pin> does: their bodies removed, the nodes
// attached to the parent body at their positions. The flex's mass is spread
// over the free nodes in proportion to the number of cells each touches (a
// lumped mass per cell, shared by its corners), which is the distribution
// MuJoCo 4.0.1 gives a pinned grid flexcomp; tests/twin/flex_grid_test.cc
// checks the model against the MJCF flexcomp it replaces, step by step.
#ifndef RTW_TWIN_FLEX_GRID_H_
#define RTW_TWIN_FLEX_GRID_H_

#include <array>
#include <functional>
#include <string>

#include <Eigen/Core>
#include <mujoco/mujoco.h>

namespace rtw::twin {

// The geometry of a grid flex (MJCF <flexcomp type="grid" dim="3"
// dof="trilinear">). SI units; frames: the parent body's.
struct TrilinearGrid {
  std::string name;
  std::array<int, 3> vertices{2, 2, 2};  // vertex count per axis (count), >= 2
  // Trilinear cells per axis (cellcount), >= 1; 0 on every axis: MuJoCo's
  // default, one cell (no pins then).
  std::array<int, 3> cells{1, 1, 1};
  Eigen::Vector3d spacing_m = Eigen::Vector3d::Constant(0.01);  // vertex spacing
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();           // the grid's centre
  double radius_m = 0.0;   // the flex's collision radius
  double mass_kg = 1.0;    // of the whole flex, spread over its free nodes
};

// A node of the grid by its indices in [0, cells[axis]] per axis.
using NodeSelector = std::function<bool(int i, int j, int k)>;

// Adds the grid flex `g` under `parent` (pinned nodes: the nodes `pinned`
// selects; none when empty) and returns its spec, for the caller's material
// and contact. Node bodies are named "<name>_<i>_<j>_<k>". Throws
// std::invalid_argument naming the field of `g` that is out of range, and
// when every node is pinned.
mjsFlex* AddTrilinearGrid(mjSpec* spec, mjsBody* parent, const TrilinearGrid& g,
                          const NodeSelector& pinned = {});

}  // namespace rtw::twin

#endif  // RTW_TWIN_FLEX_GRID_H_
