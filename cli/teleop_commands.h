// `rtwin teleop evaluate|design|alpha-curve|kalman` (docs/teleop.md).
#ifndef RTW_CLI_TELEOP_COMMANDS_H_
#define RTW_CLI_TELEOP_COMMANDS_H_

#include <CLI/CLI.hpp>

namespace rtw::cli {

// Adds the `teleop` command group. Bad input throws std::invalid_argument
// (exit 2) before anything is written.
void AddTeleopCommands(CLI::App* app);

}  // namespace rtw::cli

#endif  // RTW_CLI_TELEOP_COMMANDS_H_
