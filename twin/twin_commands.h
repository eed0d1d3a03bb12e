// rtwin subcommands of the twin: `model check`, `model qpos`, `sim`.
#ifndef RTW_TWIN_TWIN_COMMANDS_H_
#define RTW_TWIN_TWIN_COMMANDS_H_

#include <string>

#include <CLI/CLI.hpp>

namespace rtw::cli {

// The scene used when --scene is not given: mjcf/rtw/scene_training_box.xml
// of the source tree (or $RTWIN_MJCF_DIR/scene_training_box.xml).
std::string DefaultScene();

void AddTwinCommands(CLI::App* app);

}  // namespace rtw::cli

#endif  // RTW_TWIN_TWIN_COMMANDS_H_
