#!/usr/bin/env bash
# Several carried pipelines resumed in one GPU-machine call, one after the other, each for an
# equal share of the call: `device_run.sh continue` once per variant.
#
#   VARIANTS="proposed no_momentum" RUN_SUFFIX=_seed1 bash scripts/device_continue_each.sh <call-seconds> <teacher_s> [<distill_s> [<finetune_s>]]
#
# Why: a teacher started by `device_run.sh start` needs ~775 s of training to reach the ~2450
# iterations of the first seeds' teachers, one full call and a third of another; two such teachers
# (a second seed of two variants) then share their last call instead of taking one each.
#
# VARIANTS: the pipelines, in order (default "proposed no_momentum"). Each one's parts are read
# from <PARTS_ROOT>/run_<variant><RUN_SUFFIX> (PARTS_ROOT default .device), as the start call
# returned them, and its results land in $OUT/<variant>/: pipeline.tar.part.*, train_tail.txt and,
# if the teacher stays open and time is left for it, teacher_rollout.txt (DIAG_TIMEOUT_S, default
# here 400, skips it: the CPU does it later).
# The stage budgets (<teacher_s> ...) are device_run.sh continue's and apply to every variant.
# Each run gets its own scratch folder (WORK_DIR=<WORK_BASE>/w_<variant>, WORK_BASE default /root).
# Other variables (REOPEN, EXTRA_OVERRIDES, TEACHER_MIN_COMPLETION, NUM_ENVS, ...) pass through.
# $OUT takes 8 files at most: with two variants keep each pipeline's parts to two (15 MB each).
# Dry run on a CPU: NUM_ENVS=4 WORK_BASE=/tmp/dc OUT=/tmp/dc/out bash scripts/device_continue_each.sh 140 40
set -u
CALL_S=${1:?call seconds}; shift
[ $# -ge 1 ] || { echo "give the stage budgets: <teacher_s> [<distill_s> [<finetune_s>]] (device_run.sh continue)"; exit 2; }
parts_of() { echo "${PARTS_ROOT:-.device}/run_$1${RUN_SUFFIX:-}"; }  # a variant's carried parts
read -r -a variants <<< "${VARIANTS:-proposed no_momentum}"
[ ${#variants[@]} -ge 1 ] || { echo "VARIANTS is empty"; exit 2; }
for v in "${variants[@]}"; do
  case "$v" in proposed|fixed_T|no_momentum) ;; *) echo "VARIANTS: each must be proposed, fixed_T or no_momentum, got '$v'"; exit 2;; esac
  parts=$(parts_of "$v")
  ls "$parts"/pipeline.tar.part.* > /dev/null 2>&1 || { echo "no parts of '$v' in $parts (copy the start call's pipeline.tar.part.* there and carry it)"; exit 2; }
done
T0=$(date +%s)
share=$(( CALL_S / ${#variants[@]} ))
out_root=${OUT:?OUT must name the folder that comes back (the device sets it; on a CPU e.g. OUT=/tmp/dc/out)}
rc=0
for k in "${!variants[@]}"; do
  v=${variants[$k]}
  # the last variant takes what is left, so an early finisher's spare seconds are not lost
  left=$(( CALL_S - ($(date +%s) - T0) ))
  [ "$k" = $(( ${#variants[@]} - 1 )) ] && call_s=$left || call_s=$(( share < left ? share : left ))
  if [ "$call_s" -lt 60 ]; then  # too short to unpack, build the env and pack again: said, not silent
    echo "$v skipped: $call_s s of the call left (an earlier variant overran its share)"; rc=1; continue
  fi
  mkdir -p "$out_root/$v"
  echo "== $v: $call_s s"
  OUT=$out_root/$v VARIANT=$v RUN_DIR=$(parts_of "$v") WORK_DIR=${WORK_BASE:-/root}/w_$v \
    DIAG_TIMEOUT_S=${DIAG_TIMEOUT_S:-400} bash scripts/device_run.sh continue "$call_s" "$@" > "$out_root/$v.log" 2>&1
  v_rc=$?
  echo "$v: exit $v_rc"; tail -n 6 "$out_root/$v.log"
  rm -f "$out_root/$v.log"  # its tail is train_tail.txt in $OUT/<variant>; the 8-file limit counts every file
  [ "$v_rc" = 0 ] || rc=$v_rc
done
n=$(find "$out_root" -type f | wc -l)
[ "$n" -le 8 ] || echo "WARNING: $n files under \$OUT, only 8 come back"
exit $rc
