// rtwin subcommands of the calibration library (calibrate, synth-recording).
#ifndef RTW_CLI_CALIBRATION_COMMANDS_H_
#define RTW_CLI_CALIBRATION_COMMANDS_H_

#include <CLI/CLI.hpp>

#include "rtwin/src/base/provenance.h"

namespace rtw::cli {

// `provenance`: as AddReplayCommands' (cli/replay_commands.h).
void AddCalibrationCommands(CLI::App* app, const Provenance* provenance);

}  // namespace rtw::cli

#endif  // RTW_CLI_CALIBRATION_COMMANDS_H_
