#!/usr/bin/env bash
# The main job of the README on embedded defaults: installs what is missing,
# builds, runs the suturing-box IK of both arms over the built-in motion
# (joint ranges), then renders a headless video of the MuJoCo twin in the
# training box. Outputs go to out/ (override with OUT=dir).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
out=${OUT:-out}
mkdir -p "$out"
build/rtwin demo
build/rtwin render --camera both --out "$out/training_box.mp4" --stats "$out/render_stats.json"
echo "[demo] video: $out/training_box.mp4"
