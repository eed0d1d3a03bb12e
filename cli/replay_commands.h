// rtwin subcommands of the replay library (replay, synth-trial, ports, ...).
#ifndef RTW_CLI_REPLAY_COMMANDS_H_
#define RTW_CLI_REPLAY_COMMANDS_H_

#include <CLI/CLI.hpp>

#include "rtwin/src/base/provenance.h"

namespace rtw::cli {

// `provenance` (src/base/provenance.h) is filled once parsing is done, before
// any command runs; every report a command writes carries it.
void AddReplayCommands(CLI::App* app, const Provenance* provenance);

}  // namespace rtw::cli

#endif  // RTW_CLI_REPLAY_COMMANDS_H_
