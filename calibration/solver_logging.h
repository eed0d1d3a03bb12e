// Ceres logs through glog, which writes to stderr raw ("WARNING: Logging
// before InitGoogleLogging() is written to STDERR", "Covariance matrix is
// near rank deficient ...") and, once initialised, into log files. rtwin
// reports what those lines mean in the fits' status and reasons
// (calibration/fit_status.h) instead, so its front ends (the CLI's main, the
// Python module's init) call InitSolverLogging once before any fit.
#ifndef RTW_CALIBRATION_SOLVER_LOGGING_H_
#define RTW_CALIBRATION_SOLVER_LOGGING_H_

namespace rtw::calibration {

// Initialises glog once per process (unless the process already did) with
// no log files and nothing on stderr below FATAL: INFO, WARNING and ERROR
// lines of Ceres are dropped; a FATAL one (a failed CHECK, which aborts)
// still reaches stderr. Safe to call more than once and from any thread.
void InitSolverLogging();

}  // namespace rtw::calibration

#endif  // RTW_CALIBRATION_SOLVER_LOGGING_H_
