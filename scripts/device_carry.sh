#!/usr/bin/env bash
# What each device call of the plan would carry, against the 64 MiB a call may carry in all.
#
#   bash scripts/device_carry.sh            # the bootstrap calls (s1, s2) and the work call
#   bash scripts/device_carry.sh PATH...    # one call that carries these ignored paths
#
# A call carries the working tree (tracked files and untracked ones git does not ignore, as they
# are on disk) plus the paths it names. A call over the limit is refused, and on a warm machine the
# time spent fixing it can cost the machine (it goes back after 30 s idle): run this before call 1.
# Exit status 1 when any call is over. The staged parts are sized for the tree at staging time; a
# tree that has grown since then is the usual cause (restage, or move a large folder aside for the
# two bootstrap calls only).
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
limit=$(( 64 * 1024 * 1024 ))
# Each file is counted with 1024 bytes more than its size: the transfer packs files like tar does
# (a 512-byte header, the content padded to 512). Without it the ninth session's work call counted
# 100 kB under the limit and was refused.
per_file=1024
# the tree's files as a call sends them: "<size> <path>" per file. stat, not du: a tracked file
# moved aside is not on disk and is not carried
tree_files() {
  { (git ls-files -z; git ls-files -z --others --exclude-standard) | sort -zu | xargs -0 stat -c '%s %n' 2>/dev/null || true; }
}
tree=$(tree_files | awk -v o=$per_file '{s += $1 + o} END {print s + 0}')
bytes() { find "$@" -type f -printf '%s\n' 2>/dev/null | awk -v o=$per_file '{s += $1 + o} END {print s + 0}'; }
over=0
report() {  # report <label> <paths...>
  local label=$1; shift
  local carried=0
  [ $# -gt 0 ] && carried=$(bytes "$@")
  local total=$(( tree + carried ))
  local verdict=ok
  [ "$total" -le "$limit" ] || { verdict="OVER by $(( total - limit )) bytes"; over=1; }
  printf '%-12s tree %10d + carried %10d = %10d of %d: %s\n' "$label" "$tree" "$carried" "$total" "$limit" "$verdict"
}
if [ $# -gt 0 ]; then
  report call "$@"
else
  report "call 1" .device/s1
  report "call 2" .device/s2
  work=(.device/s3)
  for p in .device/run .device/warp_cache.tgz; do [ -e "$p" ] && work+=("$p"); done
  report "work call" "${work[@]}"
fi
if [ "$over" = 1 ]; then
  # what to move aside for the bootstrap calls (e.g. `mv policies runs /work/aside/`, back before committing)
  echo "largest top-level folders of the tree (MB):"
  tree_files | awk -v o=$per_file '{split($2, p, "/"); top = (p[2] == "" ? "." : p[1]); s[top] += $1 + o} END {for (t in s) printf "%8.1f  %s\n", s[t] / 1e6, t}' \
    | sort -rn | head -n 4
fi
exit $over
