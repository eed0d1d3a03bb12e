#include "rtwin/control/norms.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <functional>
#include <limits>
#include <stdexcept>
#include <vector>

#include "rtwin/control/lyapunov.h"

namespace rtw::control {

namespace {

// Poles and residues of a system with a block-diagonal A, block by block:
// G(s) = D + sum_i cv_i wb_i' / (s - p_i) (rank-one residues; cv_i has the
// outputs, wb_i the inputs). False when A is one block, a block is larger
// than 64 states, or its eigenvectors are too ill-conditioned (infinity-norm
// condition number >= 1e6) for the residues to be trusted.
struct Residues {
  std::vector<std::complex<double>> p;
  std::vector<Eigen::VectorXcd> cv, wb;
  double cond = 1.0;  // the largest block's eigenvector condition number
};

bool PoleResidues(const StateSpace& g, Residues* out) {
  const std::vector<int> start = DiagonalBlockStarts(g.A);
  if (start.size() <= 2) return false;  // one block: nothing to exploit
  for (size_t b = 0; b + 1 < start.size(); ++b) {
    const int s = start[b], nb = start[b + 1] - s;
    if (nb > 64) return false;
    const Eigen::MatrixXd ab = g.A.block(s, s, nb, nb);
    Eigen::EigenSolver<Eigen::MatrixXd> es(ab);
    if (es.info() != Eigen::Success) return false;
    const Eigen::MatrixXcd v = es.eigenvectors();
    const Eigen::MatrixXcd vinv = Eigen::PartialPivLU<Eigen::MatrixXcd>(v).inverse();
    const double cond = v.cwiseAbs().rowwise().sum().maxCoeff() *
                        vinv.cwiseAbs().rowwise().sum().maxCoeff();
    if (!(cond < 1e6)) return false;
    out->cond = std::max(out->cond, cond);
    const Eigen::MatrixXcd cv = g.C.middleCols(s, nb).cast<std::complex<double>>() * v;
    const Eigen::MatrixXcd vb = vinv * g.B.middleRows(s, nb).cast<std::complex<double>>();
    for (int i = 0; i < nb; ++i) {
      out->p.push_back(es.eigenvalues()(i));
      out->cv.push_back(cv.col(i));
      out->wb.push_back(vb.row(i).transpose());
    }
  }
  return true;
}

// sigma_max of a rows x cols complex matrix (column-major in m), closed
// form for 1 x 1 and 2 x 2 (the largest eigenvalue of M^H M).
double MaxSingular(const std::complex<double>* m, int rows, int cols) {
  if (rows == 1 && cols == 1) return std::abs(m[0]);
  if (rows == 2 && cols == 2) {
    const double a = std::norm(m[0]) + std::norm(m[1]), d = std::norm(m[2]) + std::norm(m[3]);
    const std::complex<double> b = std::conj(m[0]) * m[2] + std::conj(m[1]) * m[3];
    const double half = 0.5 * (a - d);
    return std::sqrt(std::max(0.0, 0.5 * (a + d) + std::sqrt(half * half + std::norm(b))));
  }
  const Eigen::Map<const Eigen::MatrixXcd> mm(m, rows, cols);
  return Eigen::JacobiSVD<Eigen::MatrixXcd>(mm).singularValues()(0);
}

// The structured certificate of HinfNorm (norms.h): raises *lb (through
// probe, which evaluates sigma_max in the block form) at the centre of every
// interval it bounds and returns true once every frequency is bounded by
// (1 + 2 tol) *lb; false (nothing certified) past kMaxIntervals.
bool BoundSearch(const Residues& z, const Eigen::MatrixXd& d, double sigma_d,
                 const std::function<double(double)>& probe, double tol, const double* lb,
                 std::int64_t* intervals) {
  constexpr std::int64_t kMaxIntervals = 200000;  // about one Hamiltonian of n = 500
  const size_t n = z.p.size();
  // What the arithmetic can resolve at a frequency: the round-off of
  // sigma(G_c) as a sum of terms (a system that is a small difference of
  // large parts, G - G_r, cannot be bounded closer than that).
  const double noise_per_scale = 16.0 * std::numeric_limits<double>::epsilon();
  std::vector<double> rn(n);  // ||residue_i||_2
  double r_sum = 0.0, p_max = 0.0;
  for (size_t i = 0; i < n; ++i) {
    rn[i] = z.cv[i].norm() * z.wb[i].norm();
    r_sum += rn[i];
    p_max = std::max(p_max, std::abs(z.p[i]));
  }
  *intervals = 0;
  const auto level = [&] { return (1.0 + 2.0 * tol) * *lb; };
  if (r_sum == 0.0) return true;  // G = D
  const double room = level() - sigma_d;
  if (!(room > 0.0)) return false;
  // Beyond w_top, sigma(G(jw)) <= sigma(D) + sum ||r_i|| / (w - |p_i|) <= the level.
  const double w_top = p_max + r_sum / room;
  if (!std::isfinite(w_top)) return false;
  // Natural breaks at the poles' frequencies.
  std::vector<double> cuts{0.0, w_top};
  for (const auto& q : z.p) {
    if (q.imag() > 0.0 && q.imag() < w_top) cuts.push_back(q.imag());
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  std::vector<std::pair<double, double>> stack;
  for (size_t k = cuts.size() - 1; k > 0; --k) stack.push_back({cuts[k - 1], cuts[k]});
  const int rows = static_cast<int>(d.rows()), cols = static_cast<int>(d.cols()), size = rows * cols;
  std::complex<double> gc[16], dc[16], d2c[16], plus[16], minus[16];
  while (!stack.empty()) {
    if (++*intervals > kMaxIntervals) return false;
    const auto [a, b] = stack.back();
    stack.pop_back();
    const double c = 0.5 * (a + b), h = 0.5 * (b - a);
    // G(j(c + t)) = G_c + j t G'_c - t^2 / 2 G''_c + R with
    // ||R|| <= |t|^3 / 6 sup ||G'''|| on the interval, G''' = -6 sum r_i /
    // (s - p_i)^4; sigma(G_c + j t G'_c) is convex in t, so its largest value
    // on [-h, h] is at an end. G'_c and G''_c are summed with their signs, so
    // a small difference of large systems (G - G_r) keeps a small bound; only
    // the cubic remainder adds magnitudes.
    const std::complex<double> s(0.0, c);
    for (int k = 0; k < size; ++k) {
      gc[k] = d(k % rows, k / rows);
      dc[k] = 0.0;
      d2c[k] = 0.0;
    }
    double scale = sigma_d, remainder = 0.0;
    for (size_t i = 0; i < n; ++i) {
      const std::complex<double> w = s - z.p[i];  // |w| >= |Re p_i| > 0
      const std::complex<double> q = std::conj(w) / std::norm(w);
      const std::complex<double> q2 = q * q, q3 = 2.0 * q2 * q;
      for (int l = 0; l < cols; ++l) {
        const std::complex<double> wl = z.wb[i](l);
        for (int k = 0; k < rows; ++k) {
          const std::complex<double> rkl = z.cv[i](k) * wl;
          gc[k + rows * l] += rkl * q;
          dc[k + rows * l] -= rkl * q2;
          d2c[k + rows * l] += rkl * q3;
        }
      }
      scale += rn[i] * std::abs(q);
      const double re = z.p[i].real(), im = z.p[i].imag();
      const double dy = im < a ? a - im : im > b ? im - b : 0.0;
      const double dist2 = re * re + dy * dy;
      remainder += rn[i] / (dist2 * dist2);
    }
    const std::complex<double> step(0.0, h);
    for (int k = 0; k < size; ++k) {
      plus[k] = gc[k] + step * dc[k];
      minus[k] = gc[k] - step * dc[k];
    }
    const double sigma_c = MaxSingular(gc, rows, cols);
    // Near the bound, the centre in the block form (accurate; raises lb).
    if (sigma_c >= (1.0 - 1e-6) * *lb) probe(c);
    const double upper = std::max(MaxSingular(plus, rows, cols), MaxSingular(minus, rows, cols)) +
                         0.5 * h * h * MaxSingular(d2c, rows, cols) + h * h * h * remainder;
    if (upper <= level() + noise_per_scale * scale) continue;
    if (!(h > 1e-15 * std::max(1.0, c))) return false;  // cannot split further
    stack.push_back({c, b});
    stack.push_back({a, c});
  }
  return true;
}

}  // namespace

HinfResult HinfNorm(const StateSpace& g, const HinfOptions& opt) {
  if (g.discrete()) throw std::invalid_argument("HinfNorm: continuous-time systems only");
  HinfResult r;
  const double inf = std::numeric_limits<double>::infinity();
  const int n = g.states();
  const double sigma_d = g.D.size() == 0 ? 0.0 : Eigen::JacobiSVD<Eigen::MatrixXd>(g.D).singularValues()(0);
  if (n == 0) {
    r.norm = sigma_d;
    r.peak_frequency = 0.0;
    return r;
  }
  const Eigen::VectorXcd poles = BlockEigenvalues(g.A);  // O(n) in modal coordinates
  for (const auto& p : poles) {
    if (!(p.real() < 0.0)) {
      r.norm = inf;
      r.peak_frequency = std::abs(p.imag());
      return r;
    }
  }
  const FrequencyResponse fr(g);
  // Initial lower bound: w = 0, w -> inf, and the frequencies of the poles
  // (Bruinsma-Steinbuch: the pole with the largest |Im/Re| / |p| first).
  double lb = sigma_d, w_peak = inf;
  auto probe = [&](double w) {
    const double s = fr.MaxSingularValue(w);
    if (s > lb) {
      lb = s;
      w_peak = w;
    }
    return s;
  };
  // A local maximum of sigma(w) in [a, b] by golden-section search. An
  // evaluation costs O(n^2) (Hessenberg form), a Hamiltonian eigenvalue
  // problem O((2n)^3): a lower bound at a peak to full precision saves the
  // level-set iterations that would otherwise creep up to it (lightly damped
  // tissue modes have sharp peaks).
  auto refine = [&](double a, double b) {
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = probe(x1), f2 = probe(x2);
    for (int k = 0; k < 80 && b - a > 1e-10 * std::max(b, 1e-300); ++k) {
      if (f1 < f2) {
        a = x1;
        x1 = x2;
        f1 = f2;
        x2 = a + g * (b - a);
        f2 = probe(x2);
      } else {
        b = x2;
        x2 = x1;
        f2 = f1;
        x1 = b - g * (b - a);
        f1 = probe(x1);
      }
    }
  };
  probe(0.0);
  struct Candidate {
    double score, w, half_width, sigma = 0.0;
  };
  std::vector<Candidate> cand;
  for (const auto& p : poles) {
    if (p.imag() < 0.0) continue;
    cand.push_back({std::abs(p.imag() / p.real()) / std::max(std::abs(p), 1e-300), std::abs(p),
                    std::abs(p.real())});
  }
  std::sort(cand.begin(), cand.end(), [](auto& a, auto& b) { return a.score > b.score; });
  // Every resonance up to a few hundred: a probe is far cheaper than one more
  // Hamiltonian iteration.
  const size_t probes = std::min<size_t>(cand.size(), 400);
  for (size_t i = 0; i < probes; ++i) cand[i].sigma = probe(cand[i].w);
  // The best few resonances, each searched over its half-power band and more.
  std::sort(cand.begin(), cand.begin() + probes,
            [](auto& a, auto& b) { return a.sigma > b.sigma; });
  for (size_t i = 0; i < std::min<size_t>(probes, 5); ++i) {
    if (cand[i].sigma <= 0.0) continue;
    refine(std::max(0.0, cand[i].w - 3.0 * cand[i].half_width), cand[i].w + 3.0 * cand[i].half_width);
  }
  if (lb == 0.0) {
    probe(1.0);
    for (const auto& p : poles) probe(std::abs(p) + 1.0);
  }
  if (lb == 0.0) {
    // A rational G that vanishes at all these points is zero.
    r.norm = 0.0;
    r.peak_frequency = 0.0;
    return r;
  }
  // Below 32 states a Hamiltonian costs less than a search.
  if (opt.structured && n >= 32 && g.inputs() * g.outputs() <= 16) {
    Residues z;
    const Eigen::MatrixXd d =
        g.D.size() == 0 ? Eigen::MatrixXd::Zero(g.outputs(), g.inputs()) : g.D;
    if (PoleResidues(g, &z) && BoundSearch(z, d, sigma_d, probe, opt.tolerance, &lb, &r.intervals)) {
      r.norm = lb;
      r.peak_frequency = w_peak;
      r.iterations = 0;
      return r;
    }
    r.intervals = 0;
  }
  const Eigen::MatrixXd& A = g.A;
  const Eigen::MatrixXd& B = g.B;
  const Eigen::MatrixXd& C = g.C;
  const Eigen::MatrixXd& D = g.D;
  const int m = g.inputs();
  for (r.iterations = 1; r.iterations <= opt.max_iterations; ++r.iterations) {
    const double gamma = (1.0 + 2.0 * opt.tolerance) * lb;
    // Hamiltonian (Zhou-Doyle-Glover, Lemma 4.7), R = gamma^2 I - D'D.
    const Eigen::MatrixXd R = gamma * gamma * Eigen::MatrixXd::Identity(m, m) - D.transpose() * D;
    const Eigen::LLT<Eigen::MatrixXd> rl(R);
    const Eigen::MatrixXd rinv_dtc = rl.solve(D.transpose() * C);
    const Eigen::MatrixXd rinv_bt = rl.solve(B.transpose());
    const Eigen::MatrixXd a11 = A + B * rinv_dtc;
    Eigen::MatrixXd h(2 * n, 2 * n);
    h.topLeftCorner(n, n) = a11;
    h.topRightCorner(n, n) = B * rinv_bt;
    h.bottomLeftCorner(n, n) =
        -(C.transpose() * C + C.transpose() * D * rl.solve(D.transpose() * C));
    h.bottomRightCorner(n, n) = -a11.transpose();
    const Eigen::VectorXcd ev = Eigenvalues(h);
    std::vector<double> ws;
    for (const auto& e : ev) {
      if (e.imag() >= 0.0 && std::abs(e.real()) <= opt.imaginary_tolerance * std::max(1.0, std::abs(e))) {
        ws.push_back(e.imag());
      }
    }
    if (ws.empty()) break;
    std::sort(ws.begin(), ws.end());
    // Candidates and midpoints between consecutive ones; then the intervals
    // above gamma with the highest midpoints searched for their peaks.
    std::vector<std::pair<double, size_t>> above;  // (sigma at the midpoint, i)
    for (size_t i = 0; i < ws.size(); ++i) {
      probe(ws[i]);
      if (i + 1 < ws.size()) {
        const double mid = (ws[i] > 0.0) ? std::sqrt(ws[i] * ws[i + 1]) : 0.5 * (ws[i] + ws[i + 1]);
        const double s = std::max(probe(mid), probe(0.5 * (ws[i] + ws[i + 1])));
        if (s > gamma) above.push_back({s, i});
      }
    }
    std::sort(above.begin(), above.end(), [](auto& a, auto& b) { return a.first > b.first; });
    for (size_t k = 0; k < std::min<size_t>(above.size(), 3); ++k) {
      refine(ws[above[k].second], ws[above[k].second + 1]);
    }
    if (lb <= gamma * (1.0 + opt.tolerance)) break;  // no midpoint above gamma: the bound stalls
  }
  r.norm = lb;
  r.peak_frequency = w_peak;
  return r;
}

double H2Norm(const StateSpace& g) {
  const double inf = std::numeric_limits<double>::infinity();
  if (g.states() == 0) {
    return g.discrete() ? g.D.norm() : (g.D.isZero(0.0) ? 0.0 : inf);
  }
  if (!IsStable(g)) return inf;
  if (g.discrete()) {
    const Eigen::MatrixXd p = DiscreteLyapunov(g.A, g.B * g.B.transpose());
    return std::sqrt(std::max(0.0, (g.C * p * g.C.transpose() + g.D * g.D.transpose()).trace()));
  }
  if (!g.D.isZero(0.0)) return inf;
  const Eigen::MatrixXd p = ContinuousLyapunov(g.A, g.B * g.B.transpose());
  return std::sqrt(std::max(0.0, (g.C * p * g.C.transpose()).trace()));
}

}  // namespace rtw::control
