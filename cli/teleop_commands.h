// `rtwin teleop evaluate|design|alpha-curve|kalman` (docs/teleop.md).
#ifndef RTW_CLI_TELEOP_COMMANDS_H_
#define RTW_CLI_TELEOP_COMMANDS_H_

#include <CLI/CLI.hpp>

#include "rtwin/src/base/provenance.h"

namespace rtw::cli {

// Adds the `teleop` command group. Bad input throws std::invalid_argument
// (exit 2) before anything is written.
// `provenance`: as AddReplayCommands' (cli/replay_commands.h).
void AddTeleopCommands(CLI::App* app, const Provenance* provenance);

}  // namespace rtw::cli

#endif  // RTW_CLI_TELEOP_COMMANDS_H_
