#!/bin/sh
# Interop test of the commands design lqr|kalman|lqg and reduce: piezolink exports the models and
# writes the controllers and the reduced model, check_design_cli.m checks them against GNU
# Octave's control package (lqr, dlqr, kalman, hsvd, btamodred) on the exported matrices.
#   usage: run_design_cli.sh PIEZOLINK SOURCE_DIR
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
AMM="--model amm --modes 4"
FEM="--model fem --elements 8 --damping-beta 1e-5"
run export $AMM --format mat -o "$work/model.mat"
run export $AMM --damping-beta 1e-4 --format mat -o "$work/damped.mat"
run export $FEM --format mat -o "$work/fem.mat"
run design lqr $AMM --weight theta=1 --weight tip=1e4 --input-weight tau=1 -o "$work/lqr1.mat"
run design lqr $AMM --weight theta=1 --weight tip=1e4 --weight strain=10 --input-weight tau=1 \
  --input-weight V1=1e-6 --input-weight V2=1e-6 --input-weight V3=1e-6 --input-weight V4=1e-6 \
  --sample-time 1e-3 -o "$work/lqr2.mat"
run design lqr $AMM --weight theta=1 --weight tip_dot=10 --weight q1=50 --input-weight tau=1 \
  --input-weight F_tip=1e-2 -o "$work/lqr3.mat"
run design lqr $FEM --weight theta=1 --weight tip=1e4 --input-weight tau=1 -o "$work/lqr4.mat"
NOISE="--process-noise tau=1e-2 --process-noise F_tip=1e-4"
run design kalman $AMM $NOISE --measurement-noise theta=1e-6 --measurement-noise tip=1e-8 \
  --measurement-noise strain=1e-6 -o "$work/kalman1.mat"
run design kalman $AMM $NOISE --measurement-noise theta=1e-6 --measurement-noise tip=1e-8 \
  --measurement-noise strain=1e-6 --sample-time 1e-3 -o "$work/kalman2.mat"
LQG="--weight theta=1 --weight tip=1e4 --input-weight tau=1 $NOISE --measurement-noise theta=1e-6 --measurement-noise tip=1e-8"
run design lqg $AMM $LQG -o "$work/lqg1.mat"
run design lqg $AMM $LQG --sample-time 2e-3 -o "$work/lqg2.mat"
run reduce $AMM --damping-beta 1e-4 --order 6 -o "$work/reduced.mat"
run export --model fem-full --elements 4 --format mat -o "$work/fem_full.mat"
run design lqr --model fem-full --elements 4 --weight theta=1 --weight tip=1e4 --input-weight tau=1 -o "$work/lqr5.mat"
octave-cli --norc --no-history --quiet --eval "addpath('$HERE'); check_design_cli('$work')" || exit 1
echo "interop_design_cli: all checks passed"
