// Identifiability of a least-squares problem from its Jacobian: rank,
// singular values and condition number of the column-scaled Jacobian, a
// maximal identifiable subset chosen in a preferred order, and for every
// parameter left out the combination of estimated parameters it cannot be
// separated from.
#ifndef RTW_CALIBRATION_IDENTIFIABILITY_H_
#define RTW_CALIBRATION_IDENTIFIABILITY_H_

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace rtw::calibration {

// A parameter that cannot be estimated from the data.
struct Dependency {
  int parameter = -1;  // column index
  // True when the column is zero: the parameter has no effect on the
  // residuals at all.
  bool no_effect = false;
  // A change d of the parameter has the same first-order effect on every
  // residual as changes coefficient * d of these estimated parameters
  // (physical units), i.e. the direction e_parameter - sum(coefficient e_j)
  // lies in the null space. Largest contributions first.
  std::vector<std::pair<int, double>> combination;
  // |J_S c - J_k| / |J_k| after scaling: how exactly the combination holds.
  double relative_residual = 0;
};

struct IdentifiabilityReport {
  int parameters = 0;  // columns considered (user-frozen ones excluded)
  int rank = 0;        // numerical rank at the tolerance
  double tolerance = 0;
  // Singular values of the column-normalised Jacobian of the considered
  // columns, descending (each column scaled to unit norm).
  std::vector<double> singular_values;
  // sigma_max / sigma_min over all considered columns (inf when singular).
  double condition_number_all = 0;
  // sigma_max / sigma_min of the estimated subset.
  double condition_number = 0;
  std::vector<int> estimated;  // column indices kept, in column order
  std::vector<int> frozen;     // column indices not identifiable
  std::vector<Dependency> dependencies;  // one per frozen column
};

// Analyses J (rows: whitened residuals, columns: parameters). `order` lists
// the column indices from most to least preferred to keep: a column joins the
// estimated set when the set stays well conditioned (sigma_min / sigma_max >=
// tolerance of the normalised columns); the last columns of a degenerate
// group are the ones frozen. Columns in `excluded` (user-frozen) are left out
// of everything. `order` must contain every other column exactly once.
IdentifiabilityReport AnalyzeIdentifiability(const Eigen::MatrixXd& jacobian,
                                             const std::vector<int>& order,
                                             const std::vector<int>& excluded,
                                             double tolerance);

// JSON form with parameter names: rank, tolerance, singular_values,
// condition numbers, estimated and unidentifiable parameter names, and the
// named combinations ("offset.motor2 = +1.0 offset.motor1 - 0.5 tool.rz").
nlohmann::json IdentifiabilityToJson(const IdentifiabilityReport& report,
                                     const std::vector<std::string>& names);

// "A - 0.5 B + 2 C" style text of one dependency.
std::string DependencyText(const Dependency& d, const std::vector<std::string>& names);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_IDENTIFIABILITY_H_
