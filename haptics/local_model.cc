#include "rtwin/haptics/local_model.h"

#include <cmath>
#include <map>
#include <stdexcept>
#include <string>

namespace rtw::haptics {

double BlockScaling(int dim, int d) {
  if (dim < 1 || dim > 3 || d < 1) throw std::invalid_argument("BlockScaling: dim in 1..3, d >= 1");
  auto corner_sigma = [dim](int n) {
    LemElement e;
    e.k_edge = 1;
    e.k_diag = 0.5;
    e.k_body = 0.25;
    LemMesh m;
    std::vector<int> corners;
    if (dim == 1) {
      m = Chain(n - 1 > 0 ? n - 1 : 1, 1, 1, 0);
      if (n == 1) {  // one element: two nodes
        m.rest.resize(1, 2);
        m.rest << 0, 1;
        m.mass = Eigen::VectorXd::Ones(2);
        m.springs = {{0, 1, 1, 0, 1}};
        m.fixed = {false, false};
      }
      m.fixed.assign(m.num_nodes(), false);
      corners = {0, m.num_nodes() - 1};
    } else if (dim == 2) {
      m = GridMesh2D(n, n, 1.0, 1.0, 1.0, e);
      corners = {0, n, (n + 1) * n, (n + 1) * (n + 1) - 1};
    } else {
      m = GridMesh3D(n, n, n, 1.0, 1.0, e);
      const int s = n + 1;
      for (int l : {0, n})
        for (int j : {0, n})
          for (int i : {0, n}) corners.push_back(i + s * (j + s * l));
    }
    const Eigen::MatrixXd K = TangentStiffness(m, m.RestVector());
    std::vector<bool> is_corner(m.num_nodes(), false);
    for (int c : corners) is_corner[c] = true;
    std::vector<int> a, b;
    for (int i = 0; i < m.num_nodes(); ++i)
      for (int k = 0; k < dim; ++k) (is_corner[i] ? a : b).push_back(dim * i + k);
    Eigen::MatrixXd Kaa(a.size(), a.size()), Kab(a.size(), b.size()), Kbb(b.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      for (size_t j = 0; j < a.size(); ++j) Kaa(i, j) = K(a[i], a[j]);
      for (size_t j = 0; j < b.size(); ++j) Kab(i, j) = K(a[i], b[j]);
    }
    for (size_t i = 0; i < b.size(); ++i)
      for (size_t j = 0; j < b.size(); ++j) Kbb(i, j) = K(b[i], b[j]);
    // The interior and edge nodes are free (loaded only through the corners).
    const Eigen::MatrixXd S = b.empty() ? Kaa : Eigen::MatrixXd(Kaa - Kab * Kbb.ldlt().solve(Kab.transpose()));
    return Eigen::JacobiSVD<Eigen::MatrixXd>(S).singularValues()(0);
  };
  return corner_sigma(d) / corner_sigma(1);
}

LocalModel BuildLocalModel(const LemMesh& mesh, const Eigen::VectorXd& x, int contact,
                           const LocalModelOptions& o) {
  if (o.layers < 1) throw std::invalid_argument("layers: must be >= 1");
  if (contact < 0 || contact >= mesh.num_nodes() || mesh.fixed[contact]) {
    throw std::invalid_argument("contact: not a free node of the mesh");
  }
  if (!o.surface.empty() && static_cast<int>(o.surface.size()) != mesh.num_nodes()) {
    throw std::invalid_argument("surface: one flag per node expected");
  }
  const int dim = mesh.dim;
  std::vector<char> role(mesh.num_nodes(), 0);  // 1 local free, 2 contact
  LocalModel out;
  for (int n : NodesWithinHops(mesh, contact, o.layers)) {
    if (n == contact) {
      role[n] = 2;
    } else if (!mesh.fixed[n]) {
      role[n] = 1;
      out.local_nodes.push_back(n);
    }
  }
  const bool scaled = o.kind == LocalKind::kScaled;
  const std::vector<int> hops = scaled ? HopsToFixed(mesh) : std::vector<int>{};
  std::map<int, double> scaling_cache;
  auto scaling = [&](int d) {
    auto it = scaling_cache.find(d);
    if (it == scaling_cache.end()) it = scaling_cache.emplace(d, BlockScaling(dim, d)).first;
    return it->second;
  };
  // Sub-mesh: contact, local nodes and the ends of their springs (fixed).
  std::map<int, int> sub_id;
  LemMesh sub;
  sub.dim = dim;
  std::vector<int> sub_nodes;
  auto add = [&](int n) {
    auto [it, fresh] = sub_id.emplace(n, static_cast<int>(sub_nodes.size()));
    if (fresh) sub_nodes.push_back(n);
    return it->second;
  };
  add(contact);
  for (int n : out.local_nodes) add(n);
  std::vector<bool> touches_removed(mesh.num_nodes(), false);
  for (const Spring& s : mesh.springs) {
    const bool li = role[s.i] != 0, lj = role[s.j] != 0;
    if (!li && !lj) continue;
    Spring t{add(s.i), add(s.j), s.k, s.b, s.rest};
    const int outer = li ? s.j : s.i, inner = li ? s.i : s.j;
    if (scaled && !(li && lj) && !mesh.fixed[outer]) {
      // A connection into the removed block: it stands for the whole block.
      const int d = hops[outer] < 0 ? 1000 : hops[outer] + 1;
      const bool surf = !o.surface.empty() && o.surface[outer] && o.surface[inner];
      const double g = surf ? std::sqrt(scaling(d)) : scaling(d);
      t.k *= g;
      t.b *= g;
      touches_removed[inner] = true;
    }
    sub.springs.push_back(t);
  }
  const int ns = static_cast<int>(sub_nodes.size());
  sub.rest.resize(dim, ns);
  sub.mass.resize(ns);
  sub.fixed.assign(ns, true);
  Eigen::VectorXd xs(dim * ns);
  for (int a = 0; a < ns; ++a) {
    const int n = sub_nodes[a];
    sub.rest.col(a) = mesh.rest.col(n);
    xs.segment(dim * a, dim) = x.segment(dim * n, dim);
    double m = mesh.mass(n);
    if (scaled && touches_removed[n] && role[n] == 1 && hops[n] > 0) m *= 0.5 * (hops[n] + 1);
    sub.mass(a) = m;
    sub.fixed[a] = role[n] == 0;
  }
  out.lti = LinearizeLem(sub, xs, {0});
  for (int& node : out.lti.state_node) node = sub_nodes[node];
  return out;
}

}  // namespace rtw::haptics
