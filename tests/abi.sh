#!/bin/sh
# The exported ABI: the dynamic symbols that libpiezolink.so defines are exactly the functions
# that include/piezolink.h declares (PL_API and -fvisibility=hidden), no more and no fewer.
#   tests/abi.sh LIBRARY INCLUDE_DIR GENERATED_INCLUDE_DIR CC
# The declared functions come from the compiler (GCC's -aux-info lists every prototype with its
# file); other compilers fall back to the PL_API lines of the header.
set -eu
lib=$1
inc=$2
gen=$3
cc=$4
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '#include <piezolink.h>\n' >"$tmp/h.c"
if "$cc" -std=c17 -I"$inc" -I"$gen" -aux-info "$tmp/aux" -fsyntax-only "$tmp/h.c" 2>/dev/null &&
   [ -s "$tmp/aux" ]; then
  grep 'piezolink\.h:' "$tmp/aux" | sed -n 's/.*[ *]\(pl_[a-z0-9_]*\) (.*/\1/p' | sort -u >"$tmp/declared"
else
  # a declaration starts with PL_API on its own line; the name is the last word before '('
  sed -n 's/^PL_API[^(]*[ *]\(pl_[a-z0-9_]*\)(.*/\1/p' "$inc/piezolink.h" | sort -u >"$tmp/declared"
fi
# sanitizer builds add their own instrumentation symbols (__asan_*, __odr_asan_*, __ubsan_*)
nm -D --defined-only "$lib" | awk 'NF >= 3 { print $3 }' | grep -v '^__\(asan\|odr_asan\|ubsan\|sanitizer\)' |
  sort -u >"$tmp/exported"
n=$(wc -l <"$tmp/declared")
if [ "$n" -lt 50 ]; then
  echo "abi: only $n functions found in piezolink.h: the declaration scan is broken"
  exit 1
fi
if ! diff "$tmp/declared" "$tmp/exported" >"$tmp/diff"; then
  echo "abi: the exported symbols of $lib differ from the functions of piezolink.h"
  echo "  (< declared, not exported: PL_API missing or no definition; > exported, not declared)"
  sed -n 's/^[<>] .*/  &/p' "$tmp/diff"
  exit 1
fi
echo "abi: $n functions declared in piezolink.h, exactly these exported by $(basename "$lib")"
