#!/usr/bin/env bash
# Fuzzes rtwin's input readers with libFuzzer (tests/fuzz/README.md).
#
#   scripts/fuzz.sh [--time SECONDS] [--runs N] [--build DIR] [TARGET...]
#       builds the fuzz targets if needed (default DIR build-fuzz/: clang 14,
#       -O1, libFuzzer + ASan + UBSan, configured for the fuzz targets only;
#       --build build-asan uses the sanitizer build of scripts/test.sh
#       --sanitize), makes the generated seed corpora from data/ and the rtwin
#       of that build (or of build/), then runs each target (all by default)
#       for SECONDS (default 600) or N executions (both given: whichever comes
#       first), niced, one at a time, with its dictionary
#       tests/fuzz/dict/TARGET.dict and its committed corpus
#       tests/fuzz/corpus/TARGET/; prints seconds, executions, exec/s and
#       crashes per target. Crash inputs land in DIR/fuzz/artifacts/.
#   scripts/fuzz.sh --no-build ...: the same with the targets as built.
#   scripts/fuzz.sh --corpus-only [--build DIR] TARGET...
#       runs each target once over its corpora (what CTest's fuzz.* tests do).
#
# Targets: rtwin_trial jigsaws dlfd joints_csv geometry_json placement_json
#          recording tissue_curve shard_report teleop_model teleop_gains
#          teleop_packet perturbation
set -euo pipefail
cd "$(dirname "$0")/.."
src=$(pwd)
time_s=600
time_set=0
runs=0
build=build-fuzz
corpus_only=0
no_build=0
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --time) time_s=$2; time_set=1; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    --build) build=$2; shift 2 ;;
    --corpus-only) corpus_only=1; shift ;;
    --no-build) no_build=1; shift ;;
    -h|--help) sed -n 2,22p "$0"; exit 0 ;;
    *) targets+=("$1"); shift ;;
  esac
done
all=(rtwin_trial jigsaws dlfd joints_csv geometry_json placement_json recording tissue_curve shard_report
     teleop_model teleop_gains teleop_packet perturbation)
[ ${#targets[@]} -eq 0 ] && targets=("${all[@]}")
case "$build" in /*) ;; *) build="$src/$build" ;; esac

if [ $corpus_only -eq 0 ] && [ $no_build -eq 0 ]; then
  if [ ! -f "$build/CMakeCache.txt" ]; then
    if [ "$(basename "$build")" = build-asan ]; then
      bash scripts/test.sh --sanitize --configure-only --build "$build"
    else
      # libFuzzer's usual -O1 (at -O0 the readers ran several times slower:
      # docs/benchmarks.md, "Fuzzing"). No tests, benchmarks or Python
      # module: only what the targets link is built.
      launcher=()
      command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
      cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
        -DRTW_FUZZ=ON -DRTW_SANITIZE=ON -DRTW_BUILD_TESTS=OFF -DRTW_BUILD_BENCHMARKS=OFF \
        -DRTW_BUILD_PYTHON=OFF "${launcher[@]}"
    fi
  fi
  nice cmake --build "$build" -j "$(nproc 2>/dev/null || echo 2)" \
    --target $(printf 'fuzz_%s ' "${targets[@]}")
fi

corpus="$build/fuzz/corpus"
shard0="$build/fuzz/shard0"
# Seed corpora: small cuts of the bundled data, and files the rtwin of this
# build writes (geometry, a recording, a replay shard pair).
make_seeds() {
  local c=$corpus
  mkdir -p "$c"/{rtwin_trial,jigsaws,dlfd,joints_csv,geometry_json,placement_json,recording,tissue_curve,shard_report}
  head -n 40 data/trials/synth_target1_seed1.csv > "$c/rtwin_trial/synth_head.csv"
  for f in data/trials/dlfd/Arm*_CPose.csv; do head -n 30 "$f" > "$c/dlfd/$(basename "$f")"; done
  cp data/trials/dlfd/placement.json "$c/placement_json/dlfd_placement.json"
  for f in data/phantom/*/*_A1.csv; do head -n 60 "$f" > "$c/tissue_curve/$(basename "$f")"; done
  printf '# height: 0.02\ndisplacement,force,time\n0.001,0.5,1\n0.002,1.1,2\n' \
    > "$c/tissue_curve/generic.csv"
  # JIGSAWS: two rows of 76 numbers, identity rotations.
  python3 - "$c/jigsaws/two_rows.txt" <<'PY'
import sys
rows = []
for r in range(2):
    v = [0.001 * k for k in range(38)]
    for tool in range(2):
        v += [0.01 * r, 0.02, 0.1] + [1, 0, 0, 0, 1, 0, 0, 0, 1] + [0.01] * 6 + [-0.2]
    rows.append("   " + " ".join(f"{x:.6e}" for x in v))
open(sys.argv[1], "w").write("\n".join(rows) + "\n")
PY
  printf 't,arm,l1,l2,l3,t6,m5,m6,grip\n0,left,0.2,0.2,0.2,0,0,0,0\n0.5,left,0.21,0.2,0.2,0.1,0,0,0\n' \
    > "$c/joints_csv/trajectory.csv"
  local rtwin="$build/rtwin"
  [ -x "$rtwin" ] || rtwin="$src/build/rtwin"  # the Release build, if the sanitizer one has none
  if [ -x "$rtwin" ]; then
    "$rtwin" geometry --json > "$c/geometry_json/reference.json" 2>/dev/null || true
    local tmp="$build/fuzz/seed_runs"
    rm -rf "$tmp" && mkdir -p "$tmp"
    if "$rtwin" synth-recording --seed 1 --samples 20 --out "$tmp/rec" >/dev/null 2>&1; then
      cp "$tmp/rec/recording.csv" "$c/recording/synth.csv"
    fi
    printf 't,arm,x,y,z,qw,qx,qy,qz\n' > "$tmp/a.csv"
    head -n 200 data/trials/synth_target1_seed1.csv | grep -v '^#' | tail -n +2 >> "$tmp/a.csv" || true
    cp "$tmp/a.csv" "$tmp/b.csv"
    for i in 0 1; do
      "$rtwin" replay "$tmp/a.csv" "$tmp/b.csv" --shard $i/2 --no-plots --out "$tmp/s$i" \
        >/dev/null 2>&1 || true
    done
    if [ -f "$tmp/s1/report.json" ]; then
      cp "$tmp/s1/report.json" "$c/shard_report/shard1.json"
      head -n 30 "$tmp/s1/joints_left.csv" > "$c/joints_csv/replay_joints_left.csv" 2>/dev/null || true
      rm -rf "$shard0" && cp -r "$tmp/s0" "$shard0"
    fi
  fi
}
[ -d "$corpus/rtwin_trial" ] || make_seeds
for t in "${targets[@]}"; do mkdir -p "$corpus/$t"; done
# The committed seeds and dictionary of a target (tests/fuzz/corpus, dict).
seeds() { [ -d "$src/tests/fuzz/corpus/$1" ] && echo "$src/tests/fuzz/corpus/$1"; true; }
dict() { [ -f "$src/tests/fuzz/dict/$1.dict" ] && echo "-dict=$src/tests/fuzz/dict/$1.dict"; true; }
export RTW_FUZZ_SHARD0="$shard0"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$src/tests/sanitizer/lsan.supp}

status=0
if [ $corpus_only -eq 1 ]; then
  for t in "${targets[@]}"; do
    "$build/fuzz/fuzz_$t" -runs=0 "$corpus/$t" $(seeds "$t") || status=1
  done
  exit $status
fi

mkdir -p "$build/fuzz/artifacts" "$build/fuzz/logs"
# --runs and --time together: whichever comes first.
limit=()
[ "$runs" -gt 0 ] && limit+=(-runs="$runs")
if [ "$runs" -eq 0 ] || [ $time_set -eq 1 ]; then limit+=(-max_total_time="$time_s"); fi
# exec/s is per second of wall time; exec/cpu-s per second of the target's own
# CPU time (user + system), the figure that stays comparable on a shared machine.
printf '%-16s %8s %8s %12s %8s %11s %8s %s\n' target seconds cpu-s executions exec/s exec/cpu-s crashes log
for t in "${targets[@]}"; do
  log="$build/fuzz/logs/$t.log"
  mkdir -p "$build/fuzz/work/$t" "$build/fuzz/artifacts/$t"
  before=$(ls "$build/fuzz/artifacts/$t" | wc -l)
  # Corpus growth goes to work/; the seeds stay as they are.
  start=$(date +%s)
  # shellcheck disable=SC2046  # seeds and dict are one word or none
  cpu_file="$build/fuzz/logs/$t.cpu"
  TIMEFORMAT='%U %S'
  { time nice -n 10 "$build/fuzz/fuzz_$t" "${limit[@]}" -timeout=10 -rss_limit_mb=2048 \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="$build/fuzz/artifacts/$t/" \
    $(dict "$t") -close_fd_mask=1 "$build/fuzz/work/$t" "$corpus/$t" $(seeds "$t") > "$log" 2>&1 \
    || status=1; } 2> "$cpu_file"
  secs=$(( $(date +%s) - start ))
  cpu=$(awk '{printf "%.1f", $1 + $2}' "$cpu_file")
  # A finding prints the final stats twice: the last count.
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | tail -n 1 | grep -o '[0-9]*$' || echo '?')
  rate='?'
  cpu_rate='?'
  case "$execs" in
    ''|*[!0-9]*) ;;
    *) rate=$(( execs / (secs > 0 ? secs : 1) ))
       cpu_rate=$(awk -v n="$execs" -v c="$cpu" 'BEGIN {printf "%d", n / (c > 0 ? c : 0.1)}') ;;
  esac
  after=$(ls "$build/fuzz/artifacts/$t" | wc -l)
  printf '%-16s %8s %8s %12s %8s %11s %8s %s\n' "$t" "$secs" "$cpu" "${execs:-?}" "$rate" "$cpu_rate" \
    "$((after - before))" "$log"
done
exit $status
