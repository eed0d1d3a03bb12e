#!/usr/bin/env bash
# The pip package from a user's side: builds the wheel of SOURCE_DIR with pip
# (pyproject.toml, scikit-build-core), installs it into a fresh virtual
# environment and, from a folder outside the repository with nothing of the
# build on any path, imports rtwin, runs the walk-through of docs/python.md,
# the Python examples and the installed `rtwin` executable with its plots.
#
#   package_test.sh SOURCE_DIR BUILD_DIR PYTHON [CXX] [WERROR]
#
# PYTHON: an interpreter whose environment has the build requirements and the
# dependencies (the project's .venv). The test runs offline: the fresh venv
# sees that environment's packages through a .pth file placed after its own
# site-packages (so the rtwin installed into it is the one imported), pip
# builds without isolation and installs with --no-deps, and `pip check` then
# proves the declared dependencies are all met. The wheel is built in
# BUILD_DIR-pip (kept: a rerun rebuilds what changed), with the C++ compiler
# CXX and RTW_WERROR of the main build so that ccache's entries serve both.
set -euo pipefail
src=$(cd "$1" && pwd -P) build=$(cd "$2" && pwd -P) python=$3
cxx=${4:-c++} werror=${5:-OFF}
work=$(mktemp -d "${TMPDIR:-/tmp}/rtwin-package.XXXXXX")
trap 'rm -rf "$work"' EXIT
fail() { echo "package_test: $*" >&2; exit 1; }
unset PYTHONPATH RTWIN_MJCF_DIR RTWIN_SCRIPTS_DIR RTWIN_PYTHON
export RTWIN_CACHE=$work/cache MPLBACKEND=Agg

"$python" -m venv "$work/venv"
venv_py=$work/venv/bin/python
site=$("$venv_py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
shared=$("$python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
echo "$shared" > "$site/zz-build-environment.pth"

start=$(date +%s)
if ! CXX=$cxx CMAKE_BUILD_PARALLEL_LEVEL=${CMAKE_BUILD_PARALLEL_LEVEL:-$(nproc)} \
    "$venv_py" -m pip wheel --no-build-isolation --no-deps --no-index -q -w "$work/wheels" \
    --config-settings=build-dir="$build-pip" \
    --config-settings=cmake.define.RTW_WERROR="$werror" "$src" > "$work/pip.log" 2>&1; then
  tail -n 60 "$work/pip.log" >&2
  fail "pip wheel failed"
fi
echo "package_test: pip wheel took $(( $(date +%s) - start )) s"
wheel=$(ls "$work"/wheels/rtwin-*.whl)
"$venv_py" -m pip install --no-deps --no-index -q "$wheel"
"$venv_py" -m pip check || fail "the installed package's dependencies are not met"

# Outside the repository, nothing of the source or build tree on a path.
mkdir "$work/user" && cd "$work/user"
"$venv_py" - "$site" <<'PY'
import os, sys
import rtwin, rtwin._rtwin
site = os.path.realpath(sys.argv[1])
pkg = os.path.dirname(os.path.realpath(rtwin.__file__))
assert pkg == os.path.join(site, "rtwin"), f"imported {pkg}, not the installed package"
for d in (rtwin.MJCF_DIR, rtwin.SCRIPTS_DIR, rtwin.DATA_DIR):
    assert os.path.realpath(d).startswith(pkg), f"{d} is outside the package"
for f in ("_rtwin.pyi", "py.typed", "bin/rtwin", "share/rtwin/mjcf/rtw/scene_bimanual.xml",
          "share/rtwin/scripts/plot_replay.py", "share/rtwin/data/trials/synth_target1_seed1.csv"):
    assert os.path.exists(os.path.join(pkg, f)), f"the package lacks {f}"
print("package_test: rtwin", rtwin.__version__, "MuJoCo", rtwin.MUJOCO_VERSION, "from", pkg)
PY
"$venv_py" "$src/tests/install/run_walkthrough.py" "$src/docs/python.md" \
  "Kinematics" "Replay a trial and plot the joint ranges" "The twin" "The dynamic replay in the twin"
[ -s ranges.png ] && [ -s out/py_replay/report.json ] || fail "the walk-through wrote no ranges.png or report.json"
"$venv_py" "$src/examples/replay.py" --out example_replay
"$venv_py" "$src/examples/dask_sweep.py" --out example_sweep
[ -s example_sweep/sweep.csv ] || fail "dask_sweep.py wrote no sweep.csv"

# The console script runs the bundled executable; its plots use this venv's
# Python (which has matplotlib), whatever python3 is on PATH.
rtwin=$work/venv/bin/rtwin
"$rtwin" --help > /dev/null
"$rtwin" replay "$("$venv_py" -c 'import rtwin; print(rtwin.DATA_DIR)')/trials/synth_target1_seed1.csv" \
  --out cli_replay > cli_replay.log 2>&1 || { cat cli_replay.log >&2; fail "rtwin replay failed"; }
if grep -q "plots skipped" cli_replay.log || ! ls cli_replay/*.png > /dev/null 2>&1; then
  cat cli_replay.log >&2
  fail "the installed rtwin drew no plots"
fi
for f in "$site/rtwin/bin/rtwin" "$site"/rtwin/_rtwin*.so; do
  for dir in "$src" "$build"; do
    if grep -q -a -F "$dir" "$f"; then fail "$f names $dir"; fi
  done
done
echo "package_test: ok"
