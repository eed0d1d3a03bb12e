#!/usr/bin/env bash
# The main job of the README on embedded defaults: installs what is missing,
# builds, replays the bundled synthetic suturing trial through the slave IK
# (joint ranges, limits, singularity: the Table 3.2-style summary, report.json,
# plots), drives the MuJoCo twin with the resulting joint trajectory, and
# renders a headless video of the replay (laparoscope and overview side by
# side). Outputs go to out/ (override with OUT=dir).
set -euo pipefail
cd "$(dirname "$0")/.."
# Only what the main job runs: the tests and benchmarks are the test command's.
bash scripts/build.sh rtwin
out=${OUT:-out}
mkdir -p "$out"
start=$SECONDS
build/rtwin replay data/trials/synth_target1_seed1.csv --sim --out "$out/replay"
replayed=$SECONDS
# The render's default quality, fast: no shadows or antialiasing and coarser
# built-in shapes, about 40 ms of CPU per side-by-side frame on llvmpipe.
build/rtwin render --replay "$out/replay" --camera both --width 480 --height 360 --fps 15 \
  --out "$out/replay.mp4" --stats "$out/render_stats.json"
echo "[demo] replay $((replayed - start)) s, video $((SECONDS - replayed)) s after the build"
echo "[demo] report: $out/replay/report.json, plots: $out/replay/*.png, video: $out/replay.mp4"
