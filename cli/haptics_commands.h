// `rtwin haptics paradigms|reduce|local|multirate` and `rtwin tissue
// lem-from-fem` (thesis ch. 5-6; docs/haptics.md).
#ifndef RTW_CLI_HAPTICS_COMMANDS_H_
#define RTW_CLI_HAPTICS_COMMANDS_H_

#include <CLI/CLI.hpp>

#include "rtwin/src/base/provenance.h"

namespace rtw::cli {

// `provenance`: as AddReplayCommands' (cli/replay_commands.h).
void AddHapticsCommands(CLI::App* app, const Provenance* provenance);

}  // namespace rtw::cli

#endif  // RTW_CLI_HAPTICS_COMMANDS_H_
