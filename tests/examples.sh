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
PKG_CONFIG_PATH=$(dirname "$pc") env -u LD_LIBRARY_PATH \
  make -s -C "$tmp/examples" run CFLAGS="-O2 -std=c17 -Wall -Wextra -Wpedantic $extra"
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
