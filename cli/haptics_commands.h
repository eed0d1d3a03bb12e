// `rtwin haptics paradigms|reduce|local|multirate` and `rtwin tissue
// lem-from-fem` (thesis ch. 5-6; docs/haptics.md).
#ifndef RTW_CLI_HAPTICS_COMMANDS_H_
#define RTW_CLI_HAPTICS_COMMANDS_H_

#include <CLI/CLI.hpp>

namespace rtw::cli {

void AddHapticsCommands(CLI::App* app);

}  // namespace rtw::cli

#endif  // RTW_CLI_HAPTICS_COMMANDS_H_
