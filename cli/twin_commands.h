// rtwin subcommands of the twin: `model check`, `model qpos`, `model indent`,
// `sim`.
#ifndef RTW_CLI_TWIN_COMMANDS_H_
#define RTW_CLI_TWIN_COMMANDS_H_

#include <CLI/CLI.hpp>

#include "rtwin/src/base/provenance.h"

namespace rtw::cli {

// `provenance`: as AddReplayCommands' (cli/replay_commands.h).
void AddTwinCommands(CLI::App* app, const Provenance* provenance);

}  // namespace rtw::cli

#endif  // RTW_CLI_TWIN_COMMANDS_H_
