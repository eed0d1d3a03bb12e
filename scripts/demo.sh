#!/usr/bin/env bash
# The main job of the README on embedded defaults: installs what is missing,
# builds, then runs the suturing-box IK over the built-in trajectory and
# prints the joint ranges both arms need.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
exec build/rtwin demo "$@"
