#include "replay/replay_commands.h"

namespace rtw::cli {

void AddReplayCommands(CLI::App* /*app*/) {}

}  // namespace rtw::cli
