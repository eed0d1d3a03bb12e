// What the rtwin subcommands share: the --geometry option, where the bundled
// resources are (MJCF scenes, plotting scripts, the project's Python), and the
// one runner of the matplotlib scripts. Only the CLI layer uses this; the
// libraries take paths and values, never options or environment variables.
#ifndef RTW_CLI_COMMON_H_
#define RTW_CLI_COMMON_H_

#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "rtwin/src/geometry.h"

namespace rtw::cli {

// A command wrote its outputs, but its answer is not usable (a calibration
// fit, calibration/fit_status.h): main prints "rtwin: <what>" (one line) and
// exits with status 3.
class UnusableResultError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Adds `--geometry FILE` to a subcommand.
void AddGeometryOption(CLI::App* command, std::string* path);
// The reference geometry, or the one in `path` when it is not empty.
SlaveGeometry ActiveGeometry(const std::string& path);

// The folder of the bundled resources: `<prefix>/share/rtwin` next to an
// installed `<prefix>/bin/rtwin`, or `<build>/share/rtwin` (links into the
// source tree that CMake makes) for the rtwin of a build tree. Found from the
// running executable, so no source path is compiled into the binary. Throws
// std::runtime_error when neither exists.
std::string ResourceDir();

// The flag of an options field (rtw::OptionError::field): "delay_ms" ->
// "--delay-ms", the CLI's naming of every option it passes on to a library.
// A field's SI unit suffix is not part of its flag ("model_rate_hz" ->
// "--model-rate", "young_pa" -> "--young"; no flag of rtwin ends in one of
// _hz, _s, _m, _n, _pa); the slab's nx and ny are --mesh.
std::string FlagOfField(const std::string& field);

// Adds to every numeric option of `app` and of its subcommands, recursively,
// the checks that no option's own range can make: an integer option's value
// is a decimal integer that fits its type (a negative value of an unsigned
// option, a seed say, or a 20-digit one is an error, never wrapped); a
// floating-point option's value is a finite number (not nan, not inf); no
// numeric value is empty (CLI11 would read '' as 0). A text option given
// an empty value is an error too (an unset shell variable, `--arm $ARM`,
// would otherwise pick the default silently). Errors name the flag:
// "--kp: must be a finite number (got 'nan')", exit status 2.
void GuardNumericOptions(CLI::App* app);

// A CLI11 check: the value is a number in (0, max]; the help shows
// "(0, max]", an error "--young: must be in (0, 1e+09] (got -1)".
CLI::Validator PositiveUpTo(double max);
// $RTWIN_MJCF_DIR when set, else ResourceDir()/mjcf/rtw. Every command that
// opens a bundled model goes through this.
std::string MjcfDir();
// MjcfDir()/scene.xml, the default scene (the training box at target 1, the
// same model as scene_training_box.xml): the scene of `model`, `sim`, `render`.
std::string DefaultScene();
// MjcfDir()/scene_bimanual.xml: the scene of `replay --sim`.
std::string DefaultBimanualScene();
// MjcfDir()/rtw_arm.xml: the single arm of `calibrate` and `synth-recording`.
std::string DefaultArm();

// The Python of the plots: `python_option` when not empty, else
// $RTWIN_PYTHON, else the project's .venv (ResourceDir()/venv), else
// `python3` on PATH.
std::string PlotPython(const std::string& python_option = "");
// $RTWIN_SCRIPTS_DIR/<name> when the variable is set, else
// ResourceDir()/scripts/<name>.
std::string ScriptPath(const std::string& name);

// Runs `python script args...` (an argument vector, no shell; the script's
// stdout goes to stderr) and waits, retrying on EINTR. Returns false with the
// reason in *why when Python, the script or matplotlib (exit status 3) is
// missing or the script fails; callers warn and go on without the plot.
bool RunPlotScript(const std::string& python, const std::string& script,
                   const std::vector<std::string>& args, std::string* why);

}  // namespace rtw::cli

#endif  // RTW_CLI_COMMON_H_
