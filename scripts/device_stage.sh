#!/usr/bin/env bash
# Packs the GPU machine's Python stack for two bootstrap calls instead of four.
#
#   bash ../shared/device/stage.sh gymnasium==1.4.0 farama-notifications==0.0.6 cloudpickle==3.1.3
#   bash scripts/device_stage.sh
#
# The wheels the shared stage script downloads (.device/w1 ... w5, any layout) are unpacked into
# one site tree (what `pip install --target` makes of them: none has a .data folder, none needs a
# build step), which is tarred and xz-compressed: warp's 149 MB wheel is deflate-compressed, its
# 390 MB of libraries compress to 101 MB with xz. The archive is split into
#   .device/s1/site.part.00, .device/s2/site.part.01   one bootstrap call each,
#   .device/s3/site.part.02                            the rest, carried by the work call,
# sized so that each bootstrap call (part + working tree) fits the 64 MiB a call carries. On the
# GPU machine: call 1 `mkdir -p /root/parts && cp .device/s1/* /root/parts/` carry [".device/s1"],
# call 2 the same with s2, then the work call carries [".device/s3", ...] and starts with
# `bash scripts/device_install.sh`, which unpacks the parts into /root/site.
# Rerun after the tree grows by more than the margin (it keeps .device/w*, run, the cache); files
# absent from the working tree (e.g. policies/ moved aside for the bootstrap calls) do not count.
# Careful: the shared stage script starts with `rm -rf .device`, the carried pipeline (.device/run)
# and the kernel cache included: move those aside before staging the wheels again.
set -euo pipefail
root=$(git rev-parse --show-toplevel)
cd "$root"
shopt -s nullglob
wheels=(.device/w*/*.whl)
[ ${#wheels[@]} -gt 0 ] || { echo "no wheels under .device/w*: run ../shared/device/stage.sh first" >&2; exit 2; }
stage=.device/stage
rm -rf "$stage" .device/s1 .device/s2 .device/s3 && mkdir -p "$stage/site" .device/s1 .device/s2 .device/s3
# warp's wheel travels in pieces (warp.part.NN, in any of the folders): join them in order
pieces=$(ls .device/w*/warp.part.* 2>/dev/null | awk -F/ '{print $NF, $0}' | sort | cut -d' ' -f2)
if [ -n "$pieces" ]; then
  cat $pieces > "$stage/warp_lang-joined.whl"
  wheels+=("$stage/warp_lang-joined.whl")
fi
declare -A seen=()
for w in "${wheels[@]}"; do
  name=$(basename "$w")
  [ -n "${seen[$name]:-}" ] && continue  # the same wheel staged in two folders
  seen[$name]=1
  python3 - "$w" "$stage/site" <<'PY'
import sys, zipfile
wheel, target = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(wheel) as z:
    if any(".data/" in n for n in z.namelist()):
        sys.exit(f"{wheel} has a .data folder: install it with pip, not by unpacking")
    z.extractall(target)
PY
done
for extra in .device/w*/site; do cp -r "$extra/." "$stage/site/"; done  # the G1 package without meshes
python3 -c "import sys; sys.path.insert(0, sys.argv[1]); import warp, rsl_rl, tensordict, gymnasium" "$stage/site" \
  || { echo "the unpacked site does not import (warp, rsl_rl, tensordict, gymnasium); the check imports" \
       "torch from this machine's Python (a new machine has none: pip install torch==2.13.0 first)" >&2; exit 2; }
echo "unpacked $(ls "$stage/site" | wc -l) entries, $(du -sh "$stage/site" | cut -f1); compressing (a few minutes)"
tar -cf - -C "$stage/site" . | xz -T0 -9e > "$stage/site.tar.xz"
# a bootstrap call carries the tree too: each part gets what the tree leaves of 64 MiB, less a
# margin for the tree to grow into before the parts must be cut again (TREE_MARGIN_MB, default 1)
# (du fails on tracked files that are not on disk: it still counts the others)
tree=$( (git ls-files -z; git ls-files -z --others --exclude-standard) | { xargs -0 du -cb 2>/dev/null || true; } | tail -n 1 | cut -f1)
margin_mb=${TREE_MARGIN_MB:-1}
[[ "$margin_mb" =~ ^[0-9]+$ ]] || { echo "TREE_MARGIN_MB must be a whole number of MB, got '$margin_mb'" >&2; exit 2; }
part=$(( 64 * 1024 * 1024 - tree - margin_mb * 1000000 ))
total=$(stat -c %s "$stage/site.tar.xz")
[ $(( 2 * part )) -lt "$total" ] || part=$(( (total + 1) / 2 ))  # all of it in two parts if it fits
split -b "$part" -d -a 2 "$stage/site.tar.xz" "$stage/site.part."
mv "$stage/site.part.00" .device/s1/ && mv "$stage/site.part.01" .device/s2/
if [ -f "$stage/site.part.02" ]; then mv "$stage/site.part.02" .device/s3/; fi
[ ! -f "$stage/site.part.03" ] || { echo "the archive needs more than three parts: shrink the tree" >&2; exit 2; }
sha256sum "$stage/site.tar.xz" | cut -d' ' -f1 > .device/s3/site.sha256
rm -rf "$stage"
echo "archive $total bytes; tree $tree bytes; parts of at most $part bytes:"
du -b .device/s1/* .device/s2/* .device/s3/*
