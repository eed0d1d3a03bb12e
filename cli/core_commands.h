// The kinematics subcommands of rtwin: geometry, ik, fk, demo. Each Add*Command registers a CLI11
// subcommand whose callback does the work; errors are thrown and turned into
// exit codes by main.cc (2: bad input, 1: other failures).
#ifndef RTW_CLI_CORE_COMMANDS_H_
#define RTW_CLI_CORE_COMMANDS_H_

#include <CLI/CLI.hpp>

namespace rtw::cli {

void AddGeometryCommand(CLI::App* app);
void AddIkCommand(CLI::App* app);
void AddFkCommand(CLI::App* app);
void AddDemoCommand(CLI::App* app);

}  // namespace rtw::cli

#endif  // RTW_CLI_CORE_COMMANDS_H_
