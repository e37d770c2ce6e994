#!/bin/sh
# Interop test of the control design routines: export the assumed-modes model with piezolink
# (undamped and with stiffness damping) and the reduced FEM, let check_design.m pose LQR, Kalman and balanced
# truncation problems on it, solve them with the library (design_dump) and check the results
# against GNU Octave's control package.  usage: run_design.sh PIEZOLINK DESIGN_DUMP SOURCE_DIR
# Exit 0 when the checks passed, 1 on a failure, 77 (ctest: skipped) without octave-cli and its
# control package (scripts/install-deps --interop installs them).
set -u
PL=$1
DUMP=$2
HERE=$3/tests/interop
export OPENBLAS_NUM_THREADS=1
if ! command -v octave-cli >/dev/null 2>&1 ||
   ! octave-cli --norc --no-history --quiet --eval "pkg load control" >/dev/null 2>&1; then
  echo "SKIPPED: octave not found (octave-cli with the control package; scripts/install-deps --interop)"
  exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$PL" export --model amm --modes 4 --format mat -o "$work/model.mat" || exit 1
"$PL" export --model amm --modes 4 --damping-beta 1e-4 --format mat -o "$work/damped.mat" || exit 1
"$PL" export --model fem --elements 8 --damping-beta 1e-5 --format mat -o "$work/fem.mat" || exit 1
oct() { octave-cli --norc --no-history --quiet --eval "addpath('$HERE'); check_design('$1', '$work')"; }
oct prepare || exit 1
"$DUMP" "$work/problems.mat" "$work/results.mat" || { echo "FAILED: design_dump"; exit 1; }
oct compare || exit 1
echo "interop_design: all checks passed"
