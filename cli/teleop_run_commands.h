// `rtwin teleop run` and `rtwin teleop compare` (the palpation experiment of
// thesis 4.6 in the twin; docs/teleop.md).
#ifndef RTW_CLI_TELEOP_RUN_COMMANDS_H_
#define RTW_CLI_TELEOP_RUN_COMMANDS_H_

#include <CLI/CLI.hpp>

#include "rtwin/src/base/provenance.h"

namespace rtw::cli {

// Adds `run` and `compare` to the `teleop` command group.
// `provenance`: as AddReplayCommands' (cli/replay_commands.h).
void AddTeleopRunCommands(CLI::App* teleop_group, const Provenance* provenance);

}  // namespace rtw::cli

#endif  // RTW_CLI_TELEOP_RUN_COMMANDS_H_
