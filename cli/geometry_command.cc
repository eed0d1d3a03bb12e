// rtwin geometry: print the active geometry, write the serial-equivalent URDF.
#include <iostream>
#include <memory>
#include <stdexcept>

#include "cli/common.h"
#include "cli/core_commands.h"
#include "rtwin/src/geometry_io.h"
#include "rtwin/src/urdf_export.h"

namespace rtw::cli {

void AddGeometryCommand(CLI::App* app) {
  struct Args {
    std::string geometry, urdf;
    bool json = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app->add_subcommand(
      "geometry", "Print the active slave geometry as JSON or write its URDF");
  AddGeometryOption(cmd, &args->geometry);
  cmd->add_flag("--json", args->json, "Print the geometry as one JSON object (SI units)");
  cmd->add_option("--urdf", args->urdf,
                  "Write the 6-DOF serial equivalent of the millirobot (m1..m6) as URDF");
  cmd->callback([args] {
    const SlaveGeometry g = ActiveGeometry(args->geometry);
    if (!args->json && args->urdf.empty()) {
      throw std::invalid_argument("geometry: give --json and/or --urdf OUT.urdf");
    }
    if (!args->urdf.empty()) WriteMillirobotUrdf(g, args->urdf);
    if (args->json) std::cout << GeometryToJson(g).dump(2) << "\n";
  });
}

}  // namespace rtw::cli
