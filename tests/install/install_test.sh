#!/usr/bin/env bash
# Installs the build tree into a fresh prefix and moves the prefix elsewhere;
# then, against the moved prefix with find_package(rtwin) only, builds and
# runs tests/install/consumer and the C++ examples of examples/, runs the
# installed rtwin on its bundled resources, and checks that the package names
# no path of this machine's build: no absolute path in its CMake files (system
# libraries are found by name when a consumer configures) and no source or
# build folder in any installed binary. Usage: install_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 build=$2
work=$(mktemp -d "${TMPDIR:-/tmp}/rtwin-install.XXXXXX")
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
# The package must work wherever it lands.
mv "$work/prefix" "$work/moved"
prefix=$work/moved

fail() { echo "install_test: $*" >&2; exit 1; }
# Absolute paths in the package's CMake code: only ${_IMPORT_PREFIX} and
# paths computed from the file's own location may appear.
if grep -n -E '(^|[";[:space:]])/(usr|opt|home|work|tmp|root)/' "$prefix"/lib/cmake/rtwin/*.cmake \
    | grep -v -E '^[^:]+:[0-9]+:[[:space:]]*#'; then
  fail "the CMake package names absolute paths of the build machine (above)"
fi

gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
for project in consumer examples; do
  dir=$src/tests/install/consumer
  [ "$project" = examples ] && dir=$src/examples
  if ! out=$(cmake -S "$dir" -B "$work/$project" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release \
               -DCMAKE_PREFIX_PATH="$prefix" 2>&1) ||
     ! out=$(cmake --build "$work/$project" 2>&1); then
    echo "$out" >&2
    fail "building $project against the installed package failed"
  fi
done
arm=$prefix/share/rtwin/mjcf/rtw/rtw_arm.xml
"$work/consumer/consumer" "$arm"
"$work/examples/ik_example" | tail -n 1
"$work/examples/twin_controller_example" "$arm"

# The installed tool finds its resources next to itself.
env -u RTWIN_MJCF_DIR -u RTWIN_SCRIPTS_DIR "$prefix/bin/rtwin" model check >/dev/null
for f in "$prefix/bin/rtwin" "$prefix"/lib/librtw_*.a "$work/examples/ik_example"; do
  for dir in "$src" "$build"; do
    if grep -q -a -F "$(cd "$dir" && pwd -P)" "$f"; then
      fail "$f names $dir"
    fi
  done
done
echo "install_test: ok"
