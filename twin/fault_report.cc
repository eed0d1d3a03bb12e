#include "rtwin/twin/fault_report.h"

#include <algorithm>

#include <fmt/format.h>

namespace rtw::twin {

nlohmann::json FaultToJson(const Fault& fault) {
  return {{"time_s", fault.time_s}, {"cause", fault.cause}};
}

void MarkCompletion(nlohmann::json* report, const std::optional<Fault>& fault) {
  (*report)["complete"] = !fault.has_value();
  if (fault) {
    (*report)["fault"] = FaultToJson(*fault);
  } else {
    report->erase("fault");
  }
}

std::string IncompleteCsvLine(const Fault& fault) {
  std::string cause = fault.cause;
  std::replace(cause.begin(), cause.end(), '\n', ' ');
  std::replace(cause.begin(), cause.end(), '\r', ' ');
  return fmt::format("# incomplete: simulation stopped at t = {:.4f} s: {}\n", fault.time_s, cause);
}

}  // namespace rtw::twin
