// The assertion tier of rtwin's three error tiers (docs/kinematics.md,
// "Errors"): internal invariants that no user input can break. A failed
// RTW_DEMAND is a bug in rtwin: it prints the condition and where, and aborts,
// in every build type. RTW_ASSERT is the same in debug builds only, for checks
// on hot paths. Bad user input throws (InputError, std::invalid_argument);
// expected outcomes are status values (Status, StartStatus, ...).
#ifndef RTW_SRC_DEMAND_H_
#define RTW_SRC_DEMAND_H_

namespace rtw::internal {

// Prints "rtwin: internal error: <file>:<line>: RTW_DEMAND(<condition>) failed
// [: <message>]" to stderr and aborts.
[[noreturn]] void DemandFailed(const char* condition, const char* file, int line,
                               const char* message);

}  // namespace rtw::internal

#define RTW_DEMAND(condition)                                                      \
  ((condition) ? static_cast<void>(0)                                              \
               : ::rtw::internal::DemandFailed(#condition, __FILE__, __LINE__, nullptr))
#define RTW_DEMAND_MSG(condition, message)                                         \
  ((condition) ? static_cast<void>(0)                                              \
               : ::rtw::internal::DemandFailed(#condition, __FILE__, __LINE__, message))

#ifdef NDEBUG
#define RTW_ASSERT(condition) static_cast<void>(0)
#else
#define RTW_ASSERT(condition) RTW_DEMAND(condition)
#endif

#endif  // RTW_SRC_DEMAND_H_
