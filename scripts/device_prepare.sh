#!/usr/bin/env bash
# Everything the GPU calls of docs/device/README.md carry, rebuilt in a checkout that has no
# .device/ (it is not under git: a new checkout of the repository starts without it).
#
#   bash scripts/device_prepare.sh          # what is missing only; ~4 minutes on 2 cores
#   FORCE=1 bash scripts/device_prepare.sh  # all of it again (the wheels too)
#
# It makes, each only where it is missing:
#   .device/w1..w3      the wheels (../shared/device/stage.sh, plus gymnasium and its two
#                       dependencies, which the task registry imports)
#   .device/s1..s3      the site archive in two bootstrap parts (scripts/device_stage.sh), sized
#                       for the working tree with docs/, policies/ and runs/ moved aside, as every
#                       call is made (the tree is then ~1.2 MB)
#   .device/continue_init/proposed5981_nmcritic.pt
#                       the start state of the continuation call: the shipped proposed student's
#                       actor with the critic of the no-momentum finetune at 4169 iterations, whose
#                       parts are tracked in runs/no_momentum_s16/
#   .device/rsl6/       the rsl-rl-lib 6.1.0 wheel for scripts/device_rsl_rl6_check.sh
# The warp kernel cache (.device/warp_cache.tgz) cannot be rebuilt here: the first work call on a
# fresh machine returns one (its env build compiles the kernels, ~76 s), which then goes to .device/.
# Ends with scripts/device_carry.sh for the calls of the plan.
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
force=${FORCE:-}
# device_stage.sh checks the unpacked site by importing it, torch from this machine's Python
python -c "import torch" 2> /dev/null \
  || { echo "torch is not installed here: pip install torch==2.13.0 first (README), then rerun" >&2; exit 2; }
# docs/, policies/ and runs/ are moved aside while the parts are cut and the carry is counted,
# and always put back (the EXIT trap): the calls are made with them aside, the commits with them in
aside=$(mktemp -d "${TMPDIR:-/tmp}/robot_rl_aside.XXXXXX")
moved=()
move_aside() {
  for d in docs policies runs; do
    if [ -e "$d" ]; then mv "$d" "$aside/$d"; moved+=("$d"); fi
  done
}
restore() {
  for d in "${moved[@]}"; do mv "$aside/$d" "$root/$d"; done
  moved=()
}
trap 'restore; rmdir "$aside" 2>/dev/null || true' EXIT

if [ -n "$force" ] || ! ls .device/w*/warp.part.* > /dev/null 2>&1; then
  # the shared stage script starts with `rm -rf .device`: keep what was built before
  keep=$(mktemp -d "${TMPDIR:-/tmp}/robot_rl_device_keep.XXXXXX")
  for p in continue_init rsl6 warp_cache.tgz; do [ -e ".device/$p" ] && mv ".device/$p" "$keep/"; done
  bash ../shared/device/stage.sh gymnasium==1.4.0 farama-notifications==0.0.6 cloudpickle==3.1.3
  for p in "$keep"/* ; do [ -e "$p" ] && mv "$p" .device/; done
  rmdir "$keep"  # (the site parts went with the rest of .device/: the next step cuts them again)
fi

if [ -n "$force" ] || [ ! -f .device/s3/site.sha256 ] || [ ! -f .device/s1/site.part.00 ]; then
  move_aside
  bash scripts/device_stage.sh
  restore
fi

init=.device/continue_init/proposed5981_nmcritic.pt
if [ -n "$force" ] || [ ! -f "$init" ]; then
  parts=(runs/no_momentum_s16/pipeline.tar.part.*)
  [ -f "${parts[0]}" ] || { echo "runs/no_momentum_s16/pipeline.tar.part.* missing: the critic of the start state comes from there" >&2; exit 2; }
  nm=$(mktemp -d "${TMPDIR:-/tmp}/robot_rl_nm.XXXXXX")
  cat "${parts[@]}" | tar -xz -C "$nm"
  critic=$(find "$nm" -path '*no_momentum/finetune/*' -name 'model_4168.pt' | head -n 1)
  [ -n "$critic" ] || { echo "no finetune/model_4168.pt in runs/no_momentum_s16" >&2; exit 2; }
  mkdir -p "$(dirname "$init")"
  python scripts/compose_checkpoint.py --actor policies/g1_stones_student_finetuned/model_5981.pt \
    --critic "$critic" --out "$init"
  rm -rf "$nm"
fi

if [ -n "$force" ] || ! ls .device/rsl6/rsl_rl_lib-6.*.whl > /dev/null 2>&1; then
  python -m pip download -q rsl-rl-lib==6.1.0 --no-deps -d .device/rsl6
fi

# what each call of the plan carries, with docs/, policies/ and runs/ aside as when it is made
move_aside
status=0
echo "call 1 (bootstrap):";          bash scripts/device_carry.sh .device/s1 .device/s3 || status=1
cache=(); [ -f .device/warp_cache.tgz ] && cache=(.device/warp_cache.tgz)
echo "call 2 (continuation):";       bash scripts/device_carry.sh .device/s2 "${cache[@]}" .device/continue_init || status=1
echo "call 2' (rsl-rl 6.x check):";  bash scripts/device_carry.sh .device/s2 "${cache[@]}" .device/rsl6 || status=1
exit $status
