#!/usr/bin/env bash
# Installs the build tree into a fresh prefix, builds tests/install/consumer
# against it with find_package(rtwin), runs it, runs the installed rtwin on
# its bundled resources, and checks that no installed binary names the source
# or build folder. Usage: install_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 build=$2
work=$(mktemp -d "${TMPDIR:-/tmp}/rtwin-install.XXXXXX")
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
cmake -S "$src/tests/install/consumer" -B "$work/consumer" "${gen[@]}" \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/consumer" >/dev/null
"$work/consumer/consumer" "$work/prefix/share/rtwin/mjcf/rtw/rtw_arm.xml"
# The installed tool finds its resources next to itself, wherever it is.
mv "$work/prefix" "$work/moved"
env -u RTWIN_MJCF_DIR -u RTWIN_SCRIPTS_DIR "$work/moved/bin/rtwin" model check >/dev/null
for f in "$work/moved/bin/rtwin" "$work/moved"/lib/librtw_*.a; do
  for dir in "$src" "$build"; do
    if grep -q -a -F "$(cd "$dir" && pwd -P)" "$f"; then
      echo "install_test: $f names $dir" >&2
      exit 1
    fi
  done
done
echo "install_test: ok"
