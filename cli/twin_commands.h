// rtwin subcommands of the twin: `model check`, `model qpos`, `model indent`,
// `sim`.
#ifndef RTW_CLI_TWIN_COMMANDS_H_
#define RTW_CLI_TWIN_COMMANDS_H_

#include <CLI/CLI.hpp>

namespace rtw::cli {

void AddTwinCommands(CLI::App* app);

}  // namespace rtw::cli

#endif  // RTW_CLI_TWIN_COMMANDS_H_
