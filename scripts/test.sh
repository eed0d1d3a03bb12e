#!/usr/bin/env bash
# The test command of the README: installs what is missing, builds, and runs
# the default CTest suite (everything not labelled `long` or `docs`). Extra
# arguments go to ctest, e.g. `scripts/test.sh -L long` for the long checks.
# With CI=true and no arguments, the docs' blocks (`-L docs`, but not their
# long ones) and the pip package test (`-L package`) run after the suite.
#
# scripts/test.sh --sanitize [ctest args]: the sanitizer job. Builds
# everything with clang, AddressSanitizer and UndefinedBehaviorSanitizer
# (-DRTW_SANITIZE=ON, plus the libFuzzer targets: -DRTW_FUZZ=ON) in its own
# folder build-asan/ (-O1) and runs the same suite there (the real-time UDP
# sessions, label `realtime`, last and alone, up to 3 tries each), with
# EIGEN_MALLOC_ALREADY_ALIGNED set (CMakeLists.txt) and third-party leaks
# suppressed (tests/sanitizer/lsan.supp). Any sanitizer report fails the test
# that triggered it. Options for scripts/fuzz.sh: --configure-only,
# --build DIR.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)
if [ "${1:-}" = "--sanitize" ]; then
  shift
  build=build-asan
  configure_only=0
  while [ $# -gt 0 ]; do
    case "$1" in
      --configure-only) configure_only=1; shift ;;
      --build) build=$2; shift 2 ;;
      *) break ;;
    esac
  done
  bash scripts/install_deps.sh
  launcher=()
  command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  # -O1, as libFuzzer's targets: at -O0 the instrumented suite took an hour on
  # 2 cores and real-time sessions could not keep their rates. Line tables
  # keep file:line in the reports. No Python module: an instrumented
  # extension does not load into the uninstrumented interpreter (undefined
  # __ubsan_* / __asan_* symbols). Configured on every run, so that a folder
  # made with other flags is brought to these.
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
    -DRTW_FUZZ=ON -DRTW_SANITIZE=ON -DRTW_BUILD_BENCHMARKS=OFF -DRTW_BUILD_PYTHON=OFF \
    "${launcher[@]}" >/dev/null
  [ $configure_only -eq 1 ] && exit 0
  cmake --build "$build" -j "$jobs"
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1}
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
  export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$(pwd)/tests/sanitizer/lsan.supp:print_suppressions=0}
  cd "$build"
  if [ $# -gt 0 ]; then
    ctest --output-on-failure -j "$jobs" --timeout 1500 "$@"
    exit 0
  fi
  ctest --output-on-failure -j "$jobs" --timeout 1500 -LE '^(long|realtime)$'
  # Then the real-time sessions, one at a time after the rest, each
  # tried up to 3 times (an instrumented 1 kHz loop can fall behind on a busy
  # machine); a sanitizer report in any try fails the job all the same.
  log=$(mktemp)
  status=0
  ctest --output-on-failure -L '^realtime$' --timeout 300 --repeat until-pass:3 2>&1 | tee "$log" ||
    status=1
  if grep -qE 'AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer|runtime error:' "$log"; then
    echo "test.sh --sanitize: a sanitizer report in a try of a realtime test (above)" >&2
    status=1
  fi
  rm -f "$log"
  exit $status
fi
bash scripts/build.sh
args=("$@")
if [ ${#args[@]} -eq 0 ]; then args=(-LE '^(long|docs)$'); fi
cd build
ctest --output-on-failure -j "$jobs" "${args[@]}"
# In CI the default suite is followed by the docs' shell and Python blocks
# (label `docs`, minutes of CPU: docs/architecture.md, "Docs that run") and
# the pip package test (label `package`, also `long`: a second build of the
# module and the executable).
if [ "${CI:-}" = "true" ] && [ $# -eq 0 ]; then
  ctest --output-on-failure -j "$jobs" -L '^docs$' -LE '^long$'
  ctest --output-on-failure -L package
fi
