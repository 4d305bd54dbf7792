#!/usr/bin/env bash
# Runs ON the GPU machine at the start of the work call (after the two bootstrap calls of
# scripts/device_stage.sh): joins the archive parts (/root/parts/site.part.00, .01 and the carried
# .device/s3/site.part.02), checks them against the staged checksum and unpacks them into
# /root/site. A warm machine that has /root/site already skips all of it.
set -euo pipefail
SITE=${SITE:-/root/site}; PARTS=${PARTS:-/root/parts}
stack_ready() {  # the stack imports, warp from $SITE (not from some other installation)
  PYTHONPATH=$SITE python3 -c "import sys, warp, mujoco, mujoco_warp, rsl_rl
if not warp.__file__.startswith(sys.argv[1]):
    sys.exit(f'warp comes from {warp.__file__}')
print('device stack ready: warp', warp.__version__, 'mujoco', mujoco.__version__)" "$SITE"
}
if stack_ready > /dev/null 2>&1; then echo "device stack already in $SITE"; exit 0; fi
for i in 00 01; do
  [ -f "$PARTS/site.part.$i" ] || { echo "missing $PARTS/site.part.$i: the machine was given back" \
    "between calls; start again with bootstrap call 1" >&2; exit 3; }
done
files=("$PARTS/site.part.00" "$PARTS/site.part.01")
[ -f .device/s3/site.part.02 ] && files+=(.device/s3/site.part.02)
[ -f .device/s3/site.sha256 ] || { echo "no .device/s3/site.sha256: the work call carries .device/s3" \
  "(checksum and any third part)" >&2; exit 3; }
[ "$(cat "${files[@]}" | sha256sum | cut -d' ' -f1)" = "$(cat .device/s3/site.sha256)" ] \
  || { echo "the joined parts do not match .device/s3/site.sha256: stage again" \
    "(scripts/device_stage.sh) or carry .device/s3" >&2; exit 3; }
mkdir -p "$SITE"
# Python's own xz and tar: the machine need not have xz
cat "${files[@]}" | python3 -c "import sys, tarfile
tarfile.open(fileobj=sys.stdin.buffer, mode='r|xz').extractall(sys.argv[1], filter='fully_trusted')" "$SITE"
stack_ready
