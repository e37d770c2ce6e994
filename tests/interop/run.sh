#!/bin/sh
# Interop test: export models with piezolink, then check them with GNU Octave
# (+ control) and with Debian's python3 + scipy against piezolink modes, bode and simulate, and run
# the examples. usage: run.sh PIEZOLINK SOURCE_DIR
# Exit 0 when every available client passed, 1 on a failure, 77 (ctest: skipped) when neither
# Octave nor scipy is installed (scripts/install-deps --interop installs them).
set -u
PL=$1
SRC=$2
HERE=$SRC/tests/interop
PY=/usr/bin/python3
export OPENBLAS_NUM_THREADS=1

have_octave=0
have_scipy=0
if command -v octave-cli >/dev/null 2>&1 && octave-cli --norc --no-history --quiet --eval "pkg load control" >/dev/null 2>&1; then
  have_octave=1
else
  echo "SKIPPED: octave not found (octave-cli with the control package; scripts/install-deps --interop)"
fi
if [ -x "$PY" ] && "$PY" -c "import scipy.io, scipy.signal, numpy" >/dev/null 2>&1; then
  have_scipy=1
else
  echo "SKIPPED: scipy not found ($PY with python3-scipy; scripts/install-deps --interop)"
fi
[ $have_octave -eq 0 ] && [ $have_scipy -eq 0 ] && exit 77

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0
for spec in "amm --modes 5" "fem --elements 6"; do
  name=$(echo "$spec" | cut -d' ' -f1)
  dir=$work/$name
  mkdir -p "$dir"
  echo "== model $spec"
  # shellcheck disable=SC2086
  "$PL" export --model $spec --format mat -o "$dir/model.mat" || exit 1
  ndof=$("$PY" -c "import scipy.io; print(scipy.io.loadmat('$dir/model.mat')['Mq'].shape[0])" 2>/dev/null ||
         octave-cli --norc --no-history --quiet --eval "d=load('$dir/model.mat'); printf('%d', rows(d.Mq))")
  # nonzero natural frequencies (rad/s)
  "$PL" modes --model $spec --count "$ndof" | awk '$1 ~ /^[0-9]+$/ && $4 == "elastic" {print $3}' > "$dir/modes.txt"
  [ -s "$dir/modes.txt" ] || { echo "FAILED: piezolink modes gave no elastic mode"; exit 1; }
  # 50 frequencies for three input -> output pairs (1-based indices in the file names)
  "$PL" bode --model $spec --input torque --output theta --fmin 0.5 --fmax 500 --points 50 -o "$dir/bode_1_1.csv" || exit 1
  "$PL" bode --model $spec --input torque --output tip --fmin 0.5 --fmax 500 --points 50 -o "$dir/bode_1_2.csv" || exit 1
  "$PL" bode --model $spec --input tipforce --output tip --fmin 0.5 --fmax 500 --points 50 -o "$dir/bode_6_2.csv" || exit 1
  # linear simulation of a short torque pulse
  "$PL" simulate --model $spec --linear --torque pulse:0.01,0.05 --t-end 0.5 --dt-out 0.001 \
        --rtol 1e-11 --atol 1e-14 -o "$dir/sim.csv" || { echo "FAILED: piezolink simulate --linear"; exit 1; }
  if [ $have_octave -eq 1 ]; then
    octave-cli --norc --no-history --quiet --eval "addpath('$HERE'); check_octave('$dir')" || fail=1
    (cd "$dir" && PIEZOLINK_MODEL="$dir/model.mat" octave-cli --norc --no-history --quiet "$SRC/examples/octave/bode_lqr.m") || fail=1
  fi
  if [ $have_scipy -eq 1 ]; then
    "$PY" "$HERE/check_scipy.py" "$dir" || fail=1
    (cd "$dir" && "$PY" "$SRC/examples/python/bode_lqr.py" "$dir/model.mat") || fail=1
  fi
done
[ $fail -eq 0 ] && echo "interop: all checks passed"
exit $fail
