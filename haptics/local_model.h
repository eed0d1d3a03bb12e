// Local linear models of thesis 6.4 (Figs. 6.8, 6.10, 6.13, 6.14): the
// nodes, springs and dampers within a few layers of the instrument, built
// directly from the full lumped element mesh at its current configuration
// (cheap enough to rebuild at every full-model update), in 1, 2 or 3 D.
//
//  - kFixed (Figs. 6.8/6.13): the nodes beyond `layers` are held where they
//    are; matches the full model at high frequency.
//  - kScaled (Figs. 6.10/6.14, 6.4.2): the springs and dampers that reach the
//    removed region are replaced by connections to ground that stand for the
//    removed block: their coefficients are scaled by BlockScaling(dim, d), d
//    the number of layers from the removed node to the fixed boundary plus
//    one (square root of it for springs on the free surface, as the thesis
//    does); a local node next to the removed region gets the mass factor
//    (h + 1) / 2, h its layers to the fixed boundary (the 1-D rule of 6.12:
//    the removed masses shared between the kept node and the ground).
#ifndef RTW_HAPTICS_LOCAL_MODEL_H_
#define RTW_HAPTICS_LOCAL_MODEL_H_

#include <vector>

#include <Eigen/Dense>

#include "rtwin/haptics/lem.h"
#include "rtwin/haptics/linear_model.h"

namespace rtw::haptics {

enum class LocalKind { kFixed, kScaled };

struct LocalModelOptions {
  int layers = 1;  // >= 1
  LocalKind kind = LocalKind::kFixed;
  std::vector<bool> surface;  // per node: on the free surface (kScaled); empty: none
};

struct LocalModel {
  TissueLti lti;                  // inputs/outputs as the full model's
  std::vector<int> local_nodes;   // the free nodes of the local model (full-mesh ids)
};

// The local model around `contact` at positions x (dim*n). Throws
// std::invalid_argument on layers < 1 or a bad contact node.
LocalModel BuildLocalModel(const LemMesh& mesh, const Eigen::VectorXd& x, int contact,
                           const LocalModelOptions& options);

// Thesis 6.4.2, Fig. 6.16: the equivalent stiffness of a block of d^dim
// elements (same element constants) relative to one element, measured as the
// largest singular value of the block's stiffness condensed onto its 2^dim
// corners. 1-D: exactly 1/d.
double BlockScaling(int dim, int d);

}  // namespace rtw::haptics

#endif  // RTW_HAPTICS_LOCAL_MODEL_H_
