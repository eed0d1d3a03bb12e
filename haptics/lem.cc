#include "rtwin/haptics/lem.h"

#include <cassert>
#include <cmath>
#include <map>
#include <queue>
#include <stdexcept>
#include <utility>

namespace rtw::haptics {

Eigen::VectorXd LemMesh::RestVector() const {
  return Eigen::Map<const Eigen::VectorXd>(rest.data(), rest.size());
}

namespace {

// Unit vector e from node i to node j and the current length.
double Direction(const LemMesh& m, const Eigen::VectorXd& x, const Spring& s, Eigen::VectorXd* e) {
  *e = x.segment(m.dim * s.j, m.dim) - x.segment(m.dim * s.i, m.dim);
  const double len = e->norm();
  if (!(len > 0)) throw std::domain_error("LEM spring of zero length");
  *e /= len;
  return len;
}

void AddBlock(Eigen::MatrixXd* K, int dim, int i, int j, const Eigen::MatrixXd& blk) {
  K->block(dim * i, dim * i, dim, dim) += blk;
  K->block(dim * j, dim * j, dim, dim) += blk;
  K->block(dim * i, dim * j, dim, dim) -= blk;
  K->block(dim * j, dim * i, dim, dim) -= blk;
}

// Element assembly: one spring per node pair, constants summed.
class SpringSet {
 public:
  void Add(int i, int j, double k, double b, double rest) {
    if (k == 0 && b == 0) return;
    auto key = std::minmax(i, j);
    auto [it, inserted] = map_.try_emplace({key.first, key.second}, Spring{key.first, key.second, 0, 0, rest});
    it->second.k += k;
    it->second.b += b;
  }
  std::vector<Spring> Take() {
    std::vector<Spring> out;
    for (auto& [key, s] : map_) out.push_back(s);
    return out;
  }
 private:
  std::map<std::pair<int, int>, Spring> map_;
};

}  // namespace

Eigen::VectorXd InternalForces(const LemMesh& m, const Eigen::VectorXd& x, const Eigen::VectorXd& v) {
  assert(x.size() == m.num_dofs() && v.size() == m.num_dofs());
  Eigen::VectorXd f = Eigen::VectorXd::Zero(m.num_dofs());
  Eigen::VectorXd e;
  for (const Spring& s : m.springs) {
    const double len = Direction(m, x, s, &e);
    const double rate = e.dot(v.segment(m.dim * s.j, m.dim) - v.segment(m.dim * s.i, m.dim));
    const Eigen::VectorXd fi = (s.k * (len - s.rest) + s.b * rate) * e;  // on node i
    f.segment(m.dim * s.i, m.dim) += fi;
    f.segment(m.dim * s.j, m.dim) -= fi;
  }
  return f;
}

Eigen::MatrixXd TangentStiffness(const LemMesh& m, const Eigen::VectorXd& x) {
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(m.num_dofs(), m.num_dofs());
  Eigen::VectorXd e;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(m.dim, m.dim);
  for (const Spring& s : m.springs) {
    const double len = Direction(m, x, s, &e);
    const double r = s.rest / len;
    AddBlock(&K, m.dim, s.i, s.j, s.k * ((1.0 - r) * I + r * e * e.transpose()));
  }
  return K;
}

Eigen::MatrixXd DampingMatrix(const LemMesh& m, const Eigen::VectorXd& x) {
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(m.num_dofs(), m.num_dofs());
  Eigen::VectorXd e;
  for (const Spring& s : m.springs) {
    Direction(m, x, s, &e);
    AddBlock(&C, m.dim, s.i, s.j, s.b * e * e.transpose());
  }
  return C;
}

LemMesh GridMesh2D(int nx, int ny, double h, double thickness, double density, const LemElement& e) {
  if (nx < 1 || ny < 1 || !(h > 0) || !(thickness > 0) || !(density > 0)) {
    throw std::invalid_argument("GridMesh2D: nx, ny >= 1 and h, thickness, density > 0");
  }
  LemMesh m;
  m.dim = 2;
  const int n = (nx + 1) * (ny + 1);
  m.rest.resize(2, n);
  m.mass = Eigen::VectorXd::Zero(n);
  m.fixed.assign(n, false);
  auto id = [&](int i, int j) { return i + (nx + 1) * j; };
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.rest.col(id(i, j)) << i * h, j * h;
  SpringSet set;
  const double quarter = 0.25 * density * thickness * h * h;
  const double d = std::sqrt(2.0) * h;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), dd = id(i, j + 1);
      for (int node : {a, b, c, dd}) m.mass(node) += quarter;
      set.Add(a, b, e.k_edge, e.b_edge, h);
      set.Add(b, c, e.k_edge, e.b_edge, h);
      set.Add(c, dd, e.k_edge, e.b_edge, h);
      set.Add(dd, a, e.k_edge, e.b_edge, h);
      set.Add(a, c, e.k_diag, e.b_diag, d);
      set.Add(b, dd, e.k_diag, e.b_diag, d);
    }
  }
  m.springs = set.Take();
  return m;
}

LemMesh GridMesh3D(int nx, int ny, int nz, double h, double density, const LemElement& e) {
  if (nx < 1 || ny < 1 || nz < 1 || !(h > 0) || !(density > 0)) {
    throw std::invalid_argument("GridMesh3D: nx, ny, nz >= 1 and h, density > 0");
  }
  LemMesh m;
  m.dim = 3;
  const int n = (nx + 1) * (ny + 1) * (nz + 1);
  m.rest.resize(3, n);
  m.mass = Eigen::VectorXd::Zero(n);
  m.fixed.assign(n, false);
  auto id = [&](int i, int j, int l) { return i + (nx + 1) * (j + (ny + 1) * l); };
  for (int l = 0; l <= nz; ++l)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) m.rest.col(id(i, j, l)) << i * h, j * h, l * h;
  SpringSet set;
  const double eighth = 0.125 * density * h * h * h;
  for (int l = 0; l < nz; ++l) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        int c[8];
        for (int q = 0; q < 8; ++q) c[q] = id(i + (q & 1), j + ((q >> 1) & 1), l + ((q >> 2) & 1));
        for (int q = 0; q < 8; ++q) m.mass(c[q]) += eighth;
        // Corners differ in 1 (edge), 2 (face diagonal) or 3 (body diagonal) bits.
        for (int p = 0; p < 8; ++p) {
          for (int q = p + 1; q < 8; ++q) {
            const int bits = __builtin_popcount(p ^ q);
            const double len = std::sqrt(static_cast<double>(bits)) * h;
            if (bits == 1) set.Add(c[p], c[q], e.k_edge, e.b_edge, len);
            if (bits == 2) set.Add(c[p], c[q], e.k_diag, e.b_diag, len);
            if (bits == 3) set.Add(c[p], c[q], e.k_body, e.b_body, len);
          }
        }
      }
    }
  }
  m.springs = set.Take();
  return m;
}

namespace {
std::vector<std::vector<int>> Adjacency(const LemMesh& m) {
  std::vector<std::vector<int>> adj(m.num_nodes());
  for (const Spring& s : m.springs) {
    adj[s.i].push_back(s.j);
    adj[s.j].push_back(s.i);
  }
  return adj;
}
}  // namespace

std::vector<int> NodesWithinHops(const LemMesh& m, int start, int hops) {
  const auto adj = Adjacency(m);
  std::vector<int> dist(m.num_nodes(), -1), out;
  std::queue<int> q;
  dist[start] = 0;
  q.push(start);
  while (!q.empty()) {
    const int a = q.front();
    q.pop();
    out.push_back(a);
    if (dist[a] == hops) continue;
    for (int b : adj[a]) {
      if (dist[b] < 0) {
        dist[b] = dist[a] + 1;
        q.push(b);
      }
    }
  }
  return out;
}

std::vector<int> HopsToFixed(const LemMesh& m) {
  const auto adj = Adjacency(m);
  std::vector<int> dist(m.num_nodes(), -1);
  std::queue<int> q;
  for (int a = 0; a < m.num_nodes(); ++a) {
    if (m.fixed[a]) {
      dist[a] = 0;
      q.push(a);
    }
  }
  while (!q.empty()) {
    const int a = q.front();
    q.pop();
    for (int b : adj[a]) {
      if (dist[b] < 0) {
        dist[b] = dist[a] + 1;
        q.push(b);
      }
    }
  }
  return dist;
}

}  // namespace rtw::haptics
