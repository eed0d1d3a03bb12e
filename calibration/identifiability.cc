#include "rtwin/calibration/identifiability.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <fmt/format.h>

namespace rtw::calibration {
namespace {

Eigen::VectorXd SingularValues(const Eigen::MatrixXd& A) {
  if (A.cols() == 0) return Eigen::VectorXd();
  return Eigen::JacobiSVD<Eigen::MatrixXd>(A).singularValues();
}

double Condition(const Eigen::VectorXd& sv) {
  if (sv.size() == 0) return 1.0;
  const double lo = sv.minCoeff();
  return lo > 0 ? sv.maxCoeff() / lo : std::numeric_limits<double>::infinity();
}

Eigen::MatrixXd Columns(const Eigen::MatrixXd& A, const std::vector<int>& cols) {
  Eigen::MatrixXd out(A.rows(), static_cast<int>(cols.size()));
  for (std::size_t k = 0; k < cols.size(); ++k) out.col(static_cast<int>(k)) = A.col(cols[k]);
  return out;
}

}  // namespace

IdentifiabilityReport AnalyzeIdentifiability(const Eigen::MatrixXd& J,
                                             const std::vector<int>& order,
                                             const std::vector<int>& excluded,
                                             double tolerance) {
  const int n = static_cast<int>(J.cols());
  std::vector<bool> seen(n, false);
  for (int e : excluded) {
    if (e < 0 || e >= n) throw std::invalid_argument("AnalyzeIdentifiability: bad column");
    seen[e] = true;
  }
  for (int c : order) {
    if (c < 0 || c >= n || seen[c]) {
      throw std::invalid_argument("AnalyzeIdentifiability: order must list every column once");
    }
    seen[c] = true;
  }
  if (std::find(seen.begin(), seen.end(), false) != seen.end()) {
    throw std::invalid_argument("AnalyzeIdentifiability: a column is in neither list");
  }

  IdentifiabilityReport r;
  r.tolerance = tolerance;
  r.parameters = static_cast<int>(order.size());

  // Column scales; a column far below the largest has no effect.
  Eigen::VectorXd scale(n);
  double max_scale = 0;
  for (int c = 0; c < n; ++c) {
    scale[c] = J.col(c).norm();
    max_scale = std::max(max_scale, scale[c]);
  }
  const double zero = 1e-9 * max_scale;

  // Work with the triangular factor of the normalised Jacobian: the same
  // singular values, n x n instead of m x n.
  Eigen::MatrixXd Js = J;
  for (int c = 0; c < n; ++c) Js.col(c) /= (scale[c] > zero ? scale[c] : 1.0);
  Eigen::MatrixXd R;
  if (Js.rows() > n) {
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(Js);
    R = qr.matrixQR().topRows(n).triangularView<Eigen::Upper>();
  } else {
    R = Js;
  }

  std::vector<int> considered;
  for (int c : order) {
    if (scale[c] > zero) considered.push_back(c);
  }
  std::sort(considered.begin(), considered.end());
  const Eigen::VectorXd sv_all = SingularValues(Columns(R, considered));
  r.singular_values.assign(sv_all.data(), sv_all.data() + sv_all.size());
  r.condition_number_all = zero > 0 && considered.size() == order.size()
                               ? Condition(sv_all)
                               : std::numeric_limits<double>::infinity();
  if (order.empty()) r.condition_number_all = 1.0;
  for (double s : r.singular_values) {
    if (s >= tolerance * (sv_all.size() ? sv_all.maxCoeff() : 0.0)) ++r.rank;
  }

  // Greedy: keep a column when the kept set stays well conditioned.
  std::vector<int> kept;
  for (int c : order) {
    if (scale[c] <= zero) {
      r.frozen.push_back(c);
      Dependency d;
      d.parameter = c;
      d.no_effect = true;
      r.dependencies.push_back(d);
      continue;
    }
    std::vector<int> trial = kept;
    trial.push_back(c);
    // Eigenvalues of the Gram matrix are the squared singular values, much
    // cheaper than an SVD per trial, and accurate while tolerance^2 stays
    // well above the double precision of the Gram matrix.
    const Eigen::MatrixXd A = Columns(R, trial);
    bool independent;
    if (tolerance >= 1e-6) {
      const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(
                                     A.transpose() * A, Eigen::EigenvaluesOnly)
                                     .eigenvalues();
      independent = ev.minCoeff() >= tolerance * tolerance * ev.maxCoeff();
    } else {  // tolerance^2 would be below the Gram matrix's precision
      const Eigen::VectorXd sv = SingularValues(A);
      independent = sv.minCoeff() >= tolerance * sv.maxCoeff();
    }
    if (independent) {
      kept = trial;
    } else {
      r.frozen.push_back(c);
      Dependency d;
      d.parameter = c;
      const Eigen::MatrixXd A = Columns(R, kept);
      const Eigen::VectorXd coef = A.colPivHouseholderQr().solve(R.col(c));
      d.relative_residual = (A * coef - R.col(c)).norm() / std::max(R.col(c).norm(), 1e-300);
      for (std::size_t k = 0; k < kept.size(); ++k) {
        const double scaled = coef[static_cast<int>(k)];
        if (std::abs(scaled) < 1e-3) continue;
        // Physical units: J_c / s_c = sum coef_k J_k / s_k.
        d.combination.push_back({kept[k], scaled * scale[c] / scale[kept[k]]});
      }
      std::sort(d.combination.begin(), d.combination.end(), [&](const auto& a, const auto& b) {
        return std::abs(a.second * scale[a.first]) > std::abs(b.second * scale[b.first]);
      });
      r.dependencies.push_back(d);
    }
  }
  std::sort(kept.begin(), kept.end());
  r.estimated = kept;
  r.condition_number = Condition(SingularValues(Columns(R, kept)));
  return r;
}

std::string DependencyText(const Dependency& d, const std::vector<std::string>& names) {
  if (d.no_effect) return names[d.parameter] + ": no effect on the measurements";
  std::string s = names[d.parameter] + " =";
  if (d.combination.empty()) return s + " 0 (no effect at this tolerance)";
  bool first = true;
  for (const auto& [k, c] : d.combination) {
    s += fmt::format(" {}{:.4g} {}", first ? (c < 0 ? "-" : "") : (c < 0 ? "- " : "+ "),
                     std::abs(c), names[k]);
    first = false;
  }
  return s;
}

nlohmann::json IdentifiabilityToJson(const IdentifiabilityReport& r,
                                     const std::vector<std::string>& names) {
  nlohmann::json j;
  // Of the column-scaled Jacobian: unitless (docs/formats.md, "Units").
  j["units"] = {{"parameters", "count"},
                {"rank", "count"},
                {"tolerance", "1"},
                {"singular_values", "1"},
                {"condition_number*", "1"},
                {"unidentifiable.same_effect_as.*", "1"},
                {"unidentifiable.relative_residual", "1"}};
  j["parameters"] = r.parameters;
  j["rank"] = r.rank;
  j["tolerance"] = r.tolerance;
  j["singular_values"] = r.singular_values;
  const auto finite_or_null = [](double x) {
    return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);
  };
  j["condition_number_all"] = finite_or_null(r.condition_number_all);
  j["condition_number"] = finite_or_null(r.condition_number);
  nlohmann::json est = nlohmann::json::array();
  for (int k : r.estimated) est.push_back(names[k]);
  j["estimated"] = est;
  nlohmann::json un = nlohmann::json::array();
  for (const Dependency& d : r.dependencies) {
    nlohmann::json e;
    e["parameter"] = names[d.parameter];
    e["no_effect"] = d.no_effect;
    nlohmann::json comb = nlohmann::json::object();
    for (const auto& [k, c] : d.combination) comb[names[k]] = c;
    e["same_effect_as"] = comb;
    e["relative_residual"] = d.relative_residual;
    e["text"] = DependencyText(d, names);
    un.push_back(e);
  }
  j["unidentifiable"] = un;
  return j;
}

}  // namespace rtw::calibration
