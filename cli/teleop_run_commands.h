// `rtwin teleop run` and `rtwin teleop compare` (the palpation experiment of
// thesis 4.6 in the twin; docs/teleop.md).
#ifndef RTW_CLI_TELEOP_RUN_COMMANDS_H_
#define RTW_CLI_TELEOP_RUN_COMMANDS_H_

#include <CLI/CLI.hpp>

namespace rtw::cli {

// Adds `run` and `compare` to the `teleop` command group.
void AddTeleopRunCommands(CLI::App* teleop_group);

}  // namespace rtw::cli

#endif  // RTW_CLI_TELEOP_RUN_COMMANDS_H_
