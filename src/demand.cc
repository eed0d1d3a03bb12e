#include "rtwin/src/demand.h"

#include <cstdio>
#include <cstdlib>

namespace rtw::internal {

void DemandFailed(const char* condition, const char* file, int line, const char* message) {
  std::fprintf(stderr, "rtwin: internal error: %s:%d: RTW_DEMAND(%s) failed%s%s\n", file, line,
               condition, message != nullptr ? ": " : "", message != nullptr ? message : "");
  std::fflush(stderr);
  std::abort();
}

}  // namespace rtw::internal
