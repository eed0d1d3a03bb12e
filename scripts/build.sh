#!/usr/bin/env bash
# Installs what is missing (scripts/install_deps.sh), configures and builds
# rtwin in build/ (Release). Safe to rerun: only what changed is rebuilt.
# Arguments are CMake targets to build instead of all of them (scripts/demo.sh
# builds only `rtwin`: no tests, benchmarks or Python module).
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
targets=()
if [ $# -gt 0 ]; then targets=(--target "$@"); fi
cmake --build build -j "$jobs" "${targets[@]}"
# The Python package: build/python on the .venv's path, so `.venv/bin/python
# -c "import rtwin"` works (docs/python.md).
if [ -d build/python/rtwin ]; then
  site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
  echo "$(pwd)/build/python" > "$site/rtwin-build.pth"
fi
if [ $# -gt 0 ]; then
  echo "[build] ok: $*"
else
  echo "[build] ok: build/rtwin, Python package rtwin in .venv"
fi
