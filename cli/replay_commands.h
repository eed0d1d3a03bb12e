// rtwin subcommands of the replay library (replay, synth-trial, ports, ...).
#ifndef RTW_CLI_REPLAY_COMMANDS_H_
#define RTW_CLI_REPLAY_COMMANDS_H_

#include <CLI/CLI.hpp>

namespace rtw::cli {

void AddReplayCommands(CLI::App* app);

}  // namespace rtw::cli

#endif  // RTW_CLI_REPLAY_COMMANDS_H_
