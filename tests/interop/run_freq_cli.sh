#!/bin/sh
# Interop test of the commands poles and zeros: piezolink exports the models (with named outputs)
# and lists their poles and transmission zeros; check_freq_cli.m compares them with GNU Octave's
# control package (eig and zero of the exported state space).
#   usage: run_freq_cli.sh PIEZOLINK SOURCE_DIR
# Exit 0 when the checks passed, 1 on a failure, 77 (ctest: skipped) without octave-cli and its
# control package (scripts/install-deps --interop installs them).
set -u
PL=$1
HERE=$2/tests/interop
export OPENBLAS_NUM_THREADS=1
if ! command -v octave-cli >/dev/null 2>&1 ||
   ! octave-cli --norc --no-history --quiet --eval "pkg load control" >/dev/null 2>&1; then
  echo "SKIPPED: octave not found (octave-cli with the control package; scripts/install-deps --interop)"
  exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run() { "$PL" "$@" >/dev/null 2>"$work/err" || { cat "$work/err"; echo "FAILED: piezolink $*"; exit 1; }; }
# model, then channels "INPUT OUTPUT" (named as on the command line and in the export)
for spec in "amm --modes 5" "fem --elements 6" "fem --elements 6 --damping-beta 1e-4"; do
  dir=$work/$(echo "$spec" | tr ' ' '_')
  mkdir -p "$dir"
  # shellcheck disable=SC2086
  run export --model $spec --output tip_abs --output strain@0.3 --output charge:1 --format mat -o "$dir/model.mat"
  # shellcheck disable=SC2086
  run poles --model $spec --count 100 -o "$dir/poles.csv"
  k=0
  for ch in "torque theta" "torque tip" "torque tip_abs" "tipforce tip" "patch:1 strain@0.3" "patch:1 charge:1"; do
    k=$((k + 1))
    set -- $ch
    # shellcheck disable=SC2086
    run zeros --model $spec --input "$1" --output "$2" -o "$dir/zeros_$k.csv"
    echo "$1 $2" > "$dir/zeros_$k.txt"
  done
  echo "== model $spec"
  octave-cli --norc --no-history --quiet --eval "addpath('$HERE'); check_freq_cli('$dir')" || exit 1
done
echo "interop_freq_cli: all checks passed"
