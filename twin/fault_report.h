// Marking the outputs of a run that a fault stopped (docs/twin.md, "Faults
// during a run"; docs/formats.md, "Incomplete outputs"). Every command that
// drives the twin keeps what it wrote up to the fault, marks it with these,
// and exits non-zero; never a silent success.
#ifndef RTW_TWIN_FAULT_REPORT_H_
#define RTW_TWIN_FAULT_REPORT_H_

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "rtwin/twin/model.h"

namespace rtw::twin {

// {"time_s": ..., "cause": "..."}.
nlohmann::json FaultToJson(const Fault& fault);

// Sets (*report)["complete"] = true when there is no fault, else false and
// (*report)["fault"] = FaultToJson(*fault).
void MarkCompletion(nlohmann::json* report, const std::optional<Fault>& fault);

// The comment line that opens a CSV output cut short by `fault`:
// "# incomplete: simulation stopped at t = 0.1920 s: <cause>\n" (one line:
// line breaks in the cause become spaces).
std::string IncompleteCsvLine(const Fault& fault);

}  // namespace rtw::twin

#endif  // RTW_TWIN_FAULT_REPORT_H_
