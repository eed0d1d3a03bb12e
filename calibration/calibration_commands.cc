#include "calibration/calibration_commands.h"

namespace rtw::cli {

void AddCalibrationCommands(CLI::App* /*app*/) {}

}  // namespace rtw::cli
