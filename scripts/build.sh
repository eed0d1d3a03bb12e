#!/usr/bin/env bash
# Installs what is missing (scripts/install_deps.sh), configures and builds
# rtwin in build/ (Release). Safe to rerun: only what changed is rebuilt.
# In CI (CI=true) warnings in rtwin's own code are errors (RTW_WERROR).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install_deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
werror=OFF
if [ "${CI:-}" = "true" ]; then werror=ON; fi
launcher=()
if command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
if [ ! -f build/CMakeCache.txt ]; then
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DRTW_WERROR="$werror" "${launcher[@]}"
else
  cmake -S . -B build -DRTW_WERROR="$werror" >/dev/null
fi
cmake --build build -j "$jobs"
echo "[build] ok: build/rtwin"
