// rtwin: the command-line front end over the rtw libraries.
#include <cstdio>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include "cli/calibration_commands.h"
#include "cli/common.h"
#include "cli/core_commands.h"
#include "cli/haptics_commands.h"
#include "cli/media_commands.h"
#include "cli/provenance.h"
#include "cli/replay_commands.h"
#include "cli/teleop_commands.h"
#include "cli/twin_commands.h"
#include "rtwin/calibration/solver_logging.h"
#include "rtwin/src/base/csv.h"
#include "rtwin/src/base/errors.h"
#include "rtwin/src/base/text.h"
#include "rtwin/twin/model.h"

int main(int argc, char** argv) {
  // Ceres' glog lines never reach stderr raw (calibration/solver_logging.h).
  rtw::calibration::InitSolverLogging();
  CLI::App app{
      "rtwin: digital twin of the UC Berkeley/UCSF RTW slave robot (kinematics, "
      "replay, simulation). Units: SI (m, rad, s)."};
  app.require_subcommand(1);
  app.set_version_flag("--version",
                       fmt::format("rtwin 0.1.0 (MuJoCo {})", mj_versionString()));
  rtw::cli::AddGeometryCommand(&app);
  rtw::cli::AddIkCommand(&app);
  rtw::cli::AddFkCommand(&app);
  rtw::cli::AddDemoCommand(&app);
  // Built once parsing is done, before the command's callback runs; the
  // commands pass it to every report they write (src/base/provenance.h).
  rtw::Provenance provenance;
  rtw::cli::AddReplayCommands(&app, &provenance);
  rtw::cli::AddTwinCommands(&app, &provenance);
  rtw::cli::AddCalibrationCommands(&app, &provenance);
  rtw::cli::AddMediaCommands(&app, &provenance);
  rtw::cli::AddTeleopCommands(&app, &provenance);
  rtw::cli::AddHapticsCommands(&app, &provenance);
  rtw::cli::GuardNumericOptions(&app);
  app.parse_complete_callback([&] { provenance = rtw::cli::CommandProvenance(app, argc, argv); });
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::RequiredError& e) {
    // CLI11 reports "A subcommand is required" before the word that named
    // none (`rtwin fly`, `rtwin teleop fly`): name the word instead.
    const std::vector<std::string> extra = app.remaining(true);
    if (!extra.empty()) {
      std::fprintf(stderr, "rtwin: error: unknown command or option '%s' (rtwin --help lists the commands)\n",
                   rtw::Clip(extra.front()).c_str());
      return 2;
    }
    app.exit(e);
    return 2;
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints the message and usage hint to stderr
    return 2;
  } catch (const rtw::InputError& e) {
    std::fprintf(stderr, "rtwin: error: %s\n", e.what());
    return 2;
  } catch (const rtw::OptionError& e) {
    // A library names the field of its options; the CLI, its flag.
    std::fprintf(stderr, "rtwin: error: %s: %s\n", rtw::cli::FlagOfField(e.field()).c_str(), e.detail().c_str());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "rtwin: error: %s\n", e.what());
    return 2;
  } catch (const rtw::twin::SimulationError& e) {
    std::fprintf(stderr, "rtwin: simulation stopped %s\n", e.what());
    return 3;
  } catch (const rtw::cli::UnusableResultError& e) {
    std::fprintf(stderr, "rtwin: %s\n", e.what());
    return 3;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rtwin: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
