// rtwin subcommands of the calibration library (calibrate, synth-recording).
#ifndef RTW_CLI_CALIBRATION_COMMANDS_H_
#define RTW_CLI_CALIBRATION_COMMANDS_H_

#include <CLI/CLI.hpp>

namespace rtw::cli {

void AddCalibrationCommands(CLI::App* app);

}  // namespace rtw::cli

#endif  // RTW_CLI_CALIBRATION_COMMANDS_H_
