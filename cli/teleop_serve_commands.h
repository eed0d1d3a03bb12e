// `rtwin teleop serve` and `rtwin teleop master` (docs/teleop_serve.md).
#ifndef RTW_CLI_TELEOP_SERVE_COMMANDS_H_
#define RTW_CLI_TELEOP_SERVE_COMMANDS_H_

#include <CLI/CLI.hpp>

namespace rtw::cli {

// Adds `serve` and `master` to the `teleop` command group.
void AddTeleopServeCommands(CLI::App* teleop_group);

}  // namespace rtw::cli

#endif  // RTW_CLI_TELEOP_SERVE_COMMANDS_H_
