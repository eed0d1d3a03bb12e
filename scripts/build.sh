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
# The Python package: build/python on the .venv's path, so `.venv/bin/python
# -c "import rtwin"` works (docs/python.md).
if [ -d build/python/rtwin ]; then
  site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
  echo "$(pwd)/build/python" > "$site/rtwin-build.pth"
fi
echo "[build] ok: build/rtwin, Python package rtwin in .venv"
