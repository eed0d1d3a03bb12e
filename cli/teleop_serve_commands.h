// `rtwin teleop serve` and `rtwin teleop master` (docs/teleop_serve.md).
#ifndef RTW_CLI_TELEOP_SERVE_COMMANDS_H_
#define RTW_CLI_TELEOP_SERVE_COMMANDS_H_

#include <CLI/CLI.hpp>

#include "rtwin/src/base/provenance.h"

namespace rtw::cli {

// Adds `serve` and `master` to the `teleop` command group.
// `provenance`: as AddReplayCommands' (cli/replay_commands.h).
void AddTeleopServeCommands(CLI::App* teleop_group, const Provenance* provenance);

}  // namespace rtw::cli

#endif  // RTW_CLI_TELEOP_SERVE_COMMANDS_H_
