// rtwin subcommands of the media library: `render`, `workspace`.
#ifndef RTW_CLI_MEDIA_COMMANDS_H_
#define RTW_CLI_MEDIA_COMMANDS_H_

#include <CLI/CLI.hpp>

namespace rtw::cli {

void AddMediaCommands(CLI::App* app);

}  // namespace rtw::cli

#endif  // RTW_CLI_MEDIA_COMMANDS_H_
