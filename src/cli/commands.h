// Subcommands of the rtwin front end. Each Add*Command registers a CLI11
// subcommand whose callback does the work; errors are thrown and turned into
// exit codes by main.cc (2: bad input, 1: other failures).
#ifndef RTW_SRC_CLI_COMMANDS_H_
#define RTW_SRC_CLI_COMMANDS_H_

#include <string>

#include <CLI/CLI.hpp>

#include "src/geometry.h"

namespace rtw::cli {

// Adds `--geometry FILE` to a subcommand.
void AddGeometryOption(CLI::App* command, std::string* path);
// The reference geometry, or the one in `path` when it is not empty.
SlaveGeometry ActiveGeometry(const std::string& path);

void AddGeometryCommand(CLI::App* app);
void AddIkCommand(CLI::App* app);
void AddFkCommand(CLI::App* app);
void AddDemoCommand(CLI::App* app);

}  // namespace rtw::cli

#endif  // RTW_SRC_CLI_COMMANDS_H_
