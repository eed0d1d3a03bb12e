// The provenance of the rtwin command being run (src/base/provenance.h),
// built from what CLI11 parsed.
#ifndef RTW_CLI_PROVENANCE_H_
#define RTW_CLI_PROVENANCE_H_

#include <CLI/CLI.hpp>

#include "rtwin/src/base/provenance.h"

namespace rtw::cli {

// argv, the start time, the seeds (every option whose name holds "seed",
// given or its default) and the inputs: every value of the chosen
// subcommands' options and arguments, given or default, that names an
// existing file or folder (a folder's files up to a bound), but for the
// outputs (--out*, --stats, --urdf) and the plots' --python.
Provenance CommandProvenance(CLI::App& app, int argc, char** argv);

}  // namespace rtw::cli

#endif  // RTW_CLI_PROVENANCE_H_
