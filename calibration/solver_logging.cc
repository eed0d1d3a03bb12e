// glog set up for the solver (calibration/solver_logging.h).
#include "rtwin/calibration/solver_logging.h"

#include <mutex>

#include <glog/logging.h>

namespace rtw::calibration {

void InitSolverLogging() {
  static std::once_flag once;
  std::call_once(once, [] {
    // Another library of the process may have initialised glog already;
    // a second InitGoogleLogging is a fatal error.
    if (!google::IsGoogleLoggingInitialized()) google::InitGoogleLogging("rtwin");
    FLAGS_logtostderr = false;
    FLAGS_alsologtostderr = false;
    FLAGS_stderrthreshold = google::GLOG_FATAL;
    FLAGS_minloglevel = google::GLOG_FATAL;
    // An empty base name: no log file of that severity.
    for (google::LogSeverity s : {google::GLOG_INFO, google::GLOG_WARNING, google::GLOG_ERROR,
                                  google::GLOG_FATAL}) {
      google::SetLogDestination(s, "");
    }
  });
}

}  // namespace rtw::calibration
