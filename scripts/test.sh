#!/usr/bin/env bash
# The test command of the README: installs what is missing, builds, and runs
# the default CTest suite (everything not labelled `long`). Extra arguments go
# to ctest, e.g. `scripts/test.sh -L long` for the long checks.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
jobs=$(nproc 2>/dev/null || echo 2)
args=("$@")
if [ ${#args[@]} -eq 0 ]; then args=(-LE long); fi
cd build
ctest --output-on-failure -j "$jobs" "${args[@]}"
