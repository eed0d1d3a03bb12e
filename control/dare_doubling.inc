// The doubling iteration of SolveDare (discrete.cc), included inside an
// anonymous namespace by discrete.cc and by dare_avx2.cc (compiled for
// AVX2/FMA, with Eigen under another namespace name so that none of its
// instantiations mix with the baseline ones). Column-major n x n arrays.
//
// SDA: A0 = A, G0 = B R^-1 B', H0 = Q;  W = I + G H;
// A+ = A W^-1 A, G+ = G + A W^-1 G A', H+ = H + A' H W^-1 A;  H -> X.
// Returns true with h_io = the last iterate once the relative change of H is
// <= tol; false when an iterate is not finite or max_iterations pass.
bool DoublingIterate(int n, const double* a_in, const double* g_in, double* h_io, double tol,
                     int max_iterations) {
  using Mat = Eigen::MatrixXd;
  const Eigen::Map<const Mat> a0(a_in, n, n), g0(g_in, n, n);
  Eigen::Map<Mat> h_out(h_io, n, n);
  Mat ak = a0, gk = g0, hk = h_out;
  const Mat id = Mat::Identity(n, n);
  for (int it = 0; it < max_iterations; ++it) {
    const Eigen::PartialPivLU<Mat> w(id + gk * hk);
    const Mat wa = w.solve(ak);  // W^-1 A
    const Mat wg = w.solve(gk);  // W^-1 G
    const Mat h_next = hk + ak.transpose() * hk * wa;
    const Mat g_next = gk + ak * wg * ak.transpose();
    const Mat a_next = ak * wa;
    if (!h_next.allFinite() || !g_next.allFinite() || !a_next.allFinite()) return false;
    const double change = (h_next - hk).norm();
    hk = 0.5 * (h_next + h_next.transpose());
    gk = 0.5 * (g_next + g_next.transpose());
    ak = a_next;
    const double hn = hk.norm();
    if (change <= tol * (hn > 1e-300 ? hn : 1e-300)) {
      h_out = hk;
      return true;
    }
  }
  return false;
}
