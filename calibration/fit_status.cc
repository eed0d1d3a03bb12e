// The usability of a fit (calibration/fit_status.h).
#include "rtwin/calibration/fit_status.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include <fmt/format.h>

namespace rtw::calibration {

const char* FitStatusName(FitStatus status) {
  switch (status) {
    case FitStatus::kUsable: return "usable";
    case FitStatus::kNotConverged: return "not_converged";
    case FitStatus::kRankDeficient: return "rank_deficient";
    case FitStatus::kOutOfRange: return "out_of_range";
  }
  return "unknown";
}

namespace {

// Higher is more severe; kUsable is 0.
int Severity(FitStatus s) {
  switch (s) {
    case FitStatus::kUsable: return 0;
    case FitStatus::kOutOfRange: return 1;
    case FitStatus::kRankDeficient: return 2;
    case FitStatus::kNotConverged: return 3;
  }
  return 0;
}

}  // namespace

void FitAssessment::Add(FitReason reason) {
  if (Severity(reason.kind) > Severity(status)) status = reason.kind;
  reasons.push_back(std::move(reason));
}

bool FitAssessment::Unusable(const std::string& parameter) const {
  for (const FitReason& r : reasons) {
    if (r.kind == FitStatus::kNotConverged) return true;
    if (std::find(r.parameters.begin(), r.parameters.end(), parameter) != r.parameters.end()) {
      return true;
    }
  }
  return false;
}

std::string FitAssessment::Summary() const {
  if (reasons.empty()) return "";
  // The first reason of the most severe kind.
  const FitReason* first = &reasons.front();
  for (const FitReason& r : reasons) {
    if (r.kind == status) {
      first = &r;
      break;
    }
  }
  const std::size_t more = reasons.size() - 1;
  return more == 0 ? first->message
                   : fmt::format("{} (and {} more reason{})", first->message, more,
                                 more == 1 ? "" : "s");
}

void AssessConvergence(ceres::TerminationType termination, int iterations,
                       FitAssessment* assessment) {
  if (termination == ceres::CONVERGENCE) return;
  FitReason r;
  r.kind = FitStatus::kNotConverged;
  r.message = fmt::format("the solver ended with {} after {} iterations{}",
                          ceres::TerminationTypeToString(termination), iterations,
                          termination == ceres::NO_CONVERGENCE ? " (the iteration limit)" : "");
  assessment->Add(std::move(r));
}

void AssessRank(const IdentifiabilityReport& at_solution, const std::vector<std::string>& names,
                FitAssessment* assessment) {
  for (const Dependency& d : at_solution.dependencies) {
    FitReason r;
    r.kind = FitStatus::kRankDeficient;
    r.parameters.push_back(names[d.parameter]);
    for (const auto& [k, c] : d.combination) r.parameters.push_back(names[k]);
    r.message = d.no_effect
                    ? fmt::format("{} has no effect on the residuals at the solution",
                                  names[d.parameter])
                    : fmt::format("{} cannot be told apart at the solution: {}",
                                  names[d.parameter], DependencyText(d, names));
    assessment->Add(std::move(r));
  }
}

void AssessRange(const std::string& name, double value, const ParameterRange& range,
                 FitAssessment* assessment, double sigma) {
  constexpr double kBoundTolerance = 1e-9;
  constexpr double kSigmas = 3;
  const std::string unit = range.unit[0] != '\0' ? std::string(" ") + range.unit : "";
  const auto on = [&](double bound) {
    return std::abs(value - bound) <= kBoundTolerance * std::max(1.0, std::abs(bound));
  };
  // Outside by more than kSigmas sigma (any distance when sigma is unknown).
  const auto beyond = [&](double distance) {
    return !(std::isfinite(sigma) && sigma > 0) || distance > kSigmas * sigma;
  };
  std::string what;
  if (!std::isfinite(value)) {
    what = "is not finite";
  } else if (value < range.lo && beyond(range.lo - value)) {
    what = fmt::format("is below {:.6g}{}", range.lo, unit);
  } else if (value > range.hi && beyond(value - range.hi)) {
    what = fmt::format("is above {:.6g}{}", range.hi, unit);
  } else if (range.lo_is_bound && on(range.lo)) {
    what = fmt::format("is at its lower bound {:.6g}{}", range.lo, unit);
  } else if (range.hi_is_bound && on(range.hi)) {
    what = fmt::format("is at its upper bound {:.6g}{}", range.hi, unit);
  } else {
    return;
  }
  FitReason r;
  r.kind = FitStatus::kOutOfRange;
  r.parameters = {name};
  r.value = value;
  const std::string with_sigma =
      std::isfinite(sigma) && std::isfinite(value) ? fmt::format(" (sigma {:.2g})", sigma) : "";
  r.message =
      fmt::format("{} = {:.6g}{}{} {} ({})", name, value, unit, with_sigma, what, range.why);
  assessment->Add(std::move(r));
}

void AddFitStatusJson(const FitAssessment& a, nlohmann::json* report) {
  using nlohmann::json;
  json reasons = json::array();
  for (const FitReason& r : a.reasons) {
    reasons.push_back({{"kind", FitStatusName(r.kind)},
                       {"parameters", r.parameters},
                       {"value", std::isfinite(r.value) ? json(r.value) : json(nullptr)},
                       {"message", r.message}});
  }
  (*report)["status"] = FitStatusName(a.status);
  (*report)["reasons"] = reasons;
}

const char* ParameterStatusName(const FitAssessment& a, const std::string& name, bool estimated,
                                bool user_frozen) {
  if (estimated) return a.Unusable(name) ? "unusable" : "estimated";
  return user_frozen ? "frozen" : "unidentifiable";
}

}  // namespace rtw::calibration
