#!/usr/bin/env bash
# Installs what is missing (scripts/install_deps.sh), configures and builds
# rtwin in build/ (Release). Safe to rerun: only what changed is rebuilt.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
if [ ! -f build/CMakeCache.txt ]; then
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
else
  cmake -S . -B build >/dev/null
fi
cmake --build build -j "$jobs"
echo "[build] ok: build/rtwin"
