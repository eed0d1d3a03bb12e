#!/usr/bin/env bash
# Installs everything rtwin needs on Debian 12: Debian packages (apt) and the
# pinned Python packages (MuJoCo wheel, matplotlib, and for the Python package
# rtwin: nanobind, numpy, Dask, pytest, statsmodels, scikit-build-core) in the project-local virtual
# environment .venv/.
# Safe to rerun: it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

# Exact pins. MuJoCo comes from the official PyPI wheel (libmujoco + C headers).
# 4.1.0 is on PyPI but its mujoco-core==4.1.0 dependency is not, so 4.0.1.
MUJOCO_VERSION=4.0.1
MATPLOTLIB_VERSION=3.9.2
# Test-time oracle and benchmark peer of rtw::control (never linked: SLICOT is GPL).
CONTROL_VERSION=0.10.2
SLYCOT_VERSION=0.7.1
SCIPY_VERSION=1.17.1
# The Python package (python/, docs/python.md): bindings, batch runs, tests.
PY_PACKAGES=(
  nanobind==3.1.0
  numpy==2.4.6
  dask==2026.8.0
  distributed==2026.8.0
  bokeh==3.9.2
  pytest==9.2.0
  # tests/fuzz/batch_manifest_fuzz.py (a binary wheel; 3.0.0 is the newest pip
  # installs for Python 3.11 here).
  atheris==3.0.0
  # Statistics of the controller study (binomial GLM, intervals).
  statsmodels==0.15.0
  # The pip package (pyproject.toml), report schemas, Slurm clusters.
  scikit-build-core==1.2.1
  jsonschema==4.26.0
  dask-jobqueue==0.9.0
)

APT_PACKAGES=(
  cmake g++ make ninja-build pkg-config git
  libeigen3-dev libceres-dev libtinyxml-dev
  liburdfdom-dev liburdfdom-tools
  libosmesa6-dev ffmpeg
  libgtest-dev libgmock-dev libbenchmark-dev
  liborocos-kdl-dev libkdl-parser-dev
  liblapack-dev libblas-dev
  nlohmann-json3-dev libcli11-dev libfmt-dev
  libssl-dev
  python3 python3-venv python3-pip python3-dev
  clang-14 libclang-rt-14-dev
)

missing=()
for p in "${APT_PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[install_deps] apt: installing ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "[install_deps] need root (or sudo) to install: ${missing[*]}" >&2; exit 1; }
    SUDO=sudo
  fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

# Project-local Python environment with the pinned MuJoCo wheel.
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "[install_deps] creating .venv"
  "$PY" -m venv .venv
fi
want=("mujoco==${MUJOCO_VERSION}" "matplotlib==${MATPLOTLIB_VERSION}"
      "control==${CONTROL_VERSION}" "slycot==${SLYCOT_VERSION}" "scipy==${SCIPY_VERSION}"
      "${PY_PACKAGES[@]}")
if ! .venv/bin/python - "${want[@]}" <<'PYEOF' 2>/dev/null
import sys
from importlib.metadata import version
for pin in sys.argv[1:]:
    name, wanted = pin.split("==")
    assert version(name) == wanted, pin
PYEOF
then
  echo "[install_deps] pip: installing ${want[*]}"
  .venv/bin/python -m pip install -q --disable-pip-version-check --only-binary=slycot "${want[@]}"
fi
echo "[install_deps] ok (mujoco ${MUJOCO_VERSION})"
