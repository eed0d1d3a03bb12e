// Whether a calibration fit's answer is usable (docs/calibration.md, "Fit
// status"): every fit (kinematics, dynamics, tissue) ends with a FitAssessment
// built from Ceres' termination, the rank of the information at the
// solution, and the estimated values against their bounds and physical
// ranges. The report carries it as "status" and "reasons"; a parameter a
// reason names is reported "unusable", never "estimated"; `rtwin calibrate`
// exits 3 for any status but kUsable.
#ifndef RTW_CALIBRATION_FIT_STATUS_H_
#define RTW_CALIBRATION_FIT_STATUS_H_

#include <limits>
#include <string>
#include <vector>

#include <ceres/types.h>
#include <nlohmann/json.hpp>

#include "rtwin/calibration/identifiability.h"

namespace rtw::calibration {

// In order of severity: a fit with several reasons has the status of the
// most severe.
enum class FitStatus {
  kUsable,
  kNotConverged,   // Ceres ended other than CONVERGENCE
  kRankDeficient,  // the estimated set is not identifiable at the solution
  kOutOfRange,     // an estimate at a bound or outside its physical range
};

// "usable", "not_converged", "rank_deficient", "out_of_range".
const char* FitStatusName(FitStatus status);

struct FitReason {
  FitStatus kind = FitStatus::kUsable;
  // The parameters it concerns (the first is the one the reason is about;
  // the others cannot be separated from it); empty for the whole fit.
  std::vector<std::string> parameters;
  double value = std::numeric_limits<double>::quiet_NaN();  // the estimate, when one
  std::string message;  // one line, e.g. "cable.timeconst = 5.3e+24 s is above ..."
};

struct FitAssessment {
  FitStatus status = FitStatus::kUsable;
  std::vector<FitReason> reasons;  // in the order found

  bool usable() const { return status == FitStatus::kUsable; }
  // Adds a reason; the status becomes the most severe one seen.
  void Add(FitReason reason);
  // Whether a reason names `parameter`, or the fit did not converge (then no
  // estimate is usable).
  bool Unusable(const std::string& parameter) const;
  // The first reason's message, with the count of the others: the CLI's
  // one-line summary. "" when usable.
  std::string Summary() const;
};

// kNotConverged unless `termination` is CONVERGENCE.
void AssessConvergence(ceres::TerminationType termination, int iterations,
                       FitAssessment* assessment);

// kRankDeficient for every parameter the analysis at the solution cannot
// keep: `at_solution` is AnalyzeIdentifiability of the Jacobian at the
// solution over the estimated columns only (the others excluded), so any
// column it freezes was estimated. `names` are the column names.
void AssessRank(const IdentifiabilityReport& at_solution, const std::vector<std::string>& names,
                FitAssessment* assessment);

// A physical range [lo, hi] of an estimate and where it comes from. A
// bound the solver enforces (Ceres' parameter bounds) is a closed end that
// the estimate must not sit on: `lo_is_bound` / `hi_is_bound`.
struct ParameterRange {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_is_bound = false, hi_is_bound = false;
  const char* unit = "";  // "s", "N", "" for a ratio
  std::string why;        // where the range comes from, for the message
};

// kOutOfRange when `value` is not finite, on one of the range's enforced
// bounds (within 1e-9 relative to max(1, |bound|)), or outside the range by
// more than 3 `sigma` (its standard deviation; NaN when unknown: then any
// distance). An estimate outside its range by less is not determined well
// enough to contradict the range: its sigma says so in the report.
void AssessRange(const std::string& name, double value, const ParameterRange& range,
                 FitAssessment* assessment,
                 double sigma = std::numeric_limits<double>::quiet_NaN());

// {"status": "...", "reasons": [{"kind", "parameters", "value", "message"}]}
// merged into `report`.
void AddFitStatusJson(const FitAssessment& assessment, nlohmann::json* report);

// The "status" of a parameter in a report: "estimated", "unusable" (a reason
// names it), "frozen" (by the user) or "unidentifiable".
const char* ParameterStatusName(const FitAssessment& assessment, const std::string& name,
                                bool estimated, bool user_frozen);

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_FIT_STATUS_H_
