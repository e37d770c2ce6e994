#!/bin/sh
# make check: install piezolink into a temporary prefix, check that the installed CLI runs (it
# finds the installed library by its RPATH, no LD_LIBRARY_PATH), then build the C examples
# against the INSTALLED library through pkg-config (and a CMake find_package consumer), and run
# them.
#   tests/examples.sh BUILD_DIR SOURCE_DIR
set -eu
build=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
pc=$(find "$tmp/prefix" -name piezolink.pc | head -n 1)
[ -n "$pc" ] || { echo "piezolink.pc was not installed"; exit 1; }
cp -r "$src/examples" "$tmp/examples"
libdir=$(dirname "$(dirname "$pc")")
# the installed CLI, moved with its prefix: the RPATH is relative to the binary
mv "$tmp/prefix" "$tmp/moved"
out=$(env -u LD_LIBRARY_PATH "$tmp/moved/bin/piezolink" modes --model amm --modes 4 --count 2) ||
  { echo "the installed piezolink did not run"; exit 1; }
case $out in *3.38*) ;; *) echo "the installed piezolink printed: $out"; exit 1 ;; esac
mv "$tmp/moved" "$tmp/prefix"
[ -f "$tmp/prefix/include/piezolink_version.h" ] || { echo "piezolink_version.h was not installed"; exit 1; }
# a sanitizer build installs an instrumented library: the examples need the same flags
extra=${PL_EXAMPLE_CFLAGS:-}
# (run without LD_LIBRARY_PATH: the Makefile sets the RPATH from the .pc's libdir)
# the state-feedback gain: designed by scipy on the exported model (examples/python/lqr_gain.py)
# when python3-scipy is installed, else by the installed CLI's design lqr
"$tmp/prefix/bin/piezolink" export --model amm --modes 6 --format mat -o "$tmp/robot.mat" 2>/dev/null
if /usr/bin/python3 -c 'import scipy' 2>/dev/null; then
  /usr/bin/python3 "$src/examples/python/lqr_gain.py" "$tmp/robot.mat" "$tmp/K.mat"
else
  "$tmp/prefix/bin/piezolink" design lqr --model amm --modes 6 --weight theta=1 --weight tip=1e4 \
    --input-weight tau=1 -o "$tmp/K.mat" >/dev/null
fi
PKG_CONFIG_PATH=$(dirname "$pc") env -u LD_LIBRARY_PATH \
  make -s -C "$tmp/examples" run GAIN="$tmp/K.mat" CFLAGS="-O2 -std=c17 -Wall -Wextra -Wpedantic $extra"
# the CMake package: find_package(piezolink) -> piezolink::piezolink
mkdir -p "$tmp/cm"
cat > "$tmp/cm/CMakeLists.txt" <<'CM'
cmake_minimum_required(VERSION 3.20)
project(consumer C)
find_package(piezolink REQUIRED)
add_executable(basic basic.c)
target_link_libraries(basic PRIVATE piezolink::piezolink m)
CM
cp "$src/examples/basic.c" "$tmp/cm/"
cmake -S "$tmp/cm" -B "$tmp/cm/build" -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_C_FLAGS="$extra" >/dev/null
cmake --build "$tmp/cm/build" >/dev/null
LD_LIBRARY_PATH=$libdir "$tmp/cm/build/basic" >/dev/null
echo "examples: the installed CLI ran; built against the installed library (pkg-config and find_package) and ran"
