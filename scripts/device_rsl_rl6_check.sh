#!/usr/bin/env bash
# Runs ON the GPU machine (after scripts/device_install.sh): robot_rl under rsl-rl-lib 6.x against
# 5.x on the same card. The device site holds 5.x; the 6.x wheel (pure Python, carried in
# .device/rsl6/) is unpacked into its own folder put first on PYTHONPATH, so importlib.metadata and
# the imports both see 6.x there and 5.x without it.
#   1. scripts/gpu_check.py under 6.x: the graphed PPO, act and distillation against rsl-rl's own
#      on CUDA (with captured graphs) -> $OUT/gpu_check_rsl6.json
#   2. the same short teacher training under 5.x and 6.x (TRAIN_ITERS at NUM_ENVS), then a resume
#      of the 6.x run: env steps/s of each, and the resumed run's checkpoint names -> $OUT/rsl6_train.txt
# Usage: bash scripts/device_rsl_rl6_check.sh <seconds>
# Dry run on a CPU: NUM_ENVS=4 TRAIN_ITERS=2 WORK_DIR=/tmp/r6 OUT=/tmp/r6/out SITE=<a 5.x site or ""> \
#   bash scripts/device_rsl_rl6_check.sh 300
set -u
CALL_S=${1:?call seconds}; T0=$(date +%s)
left() { echo $(( CALL_S - ($(date +%s) - T0) )); }
W=${WORK_DIR:-/root/r6}; SITE=${SITE-/root/site}; NUM_ENVS=${NUM_ENVS:-4096}; TRAIN_ITERS=${TRAIN_ITERS:-40}
mkdir -p "$W" "$OUT"
wheel=$(ls .device/rsl6/rsl_rl_lib-6.*-py3-none-any.whl 2>/dev/null | head -n 1)
[ -n "$wheel" ] || { echo "no .device/rsl6/rsl_rl_lib-6.*.whl: carry .device/rsl6"; exit 2; }
python3 -c "import sys, zipfile; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])" "$wheel" "$W/rsl6"
five="$SITE:$PWD"; six="$W/rsl6:$SITE:$PWD"
export PYTHONUNBUFFERED=1
for path in "$five" "$six"; do
  PYTHONPATH=$path python3 -c "import importlib.metadata as m, rsl_rl; print('rsl-rl-lib', m.version('rsl-rl-lib'), rsl_rl.__file__)"
done | tee "$OUT/rsl6_train.txt"
# warp's kernel cache, as device_run.sh restores it (one compile less)
export WARP_CACHE_PATH=$HOME/.cache/warp
# without one, gpu_check.py compiles them first (~76 s on an H100): give it half the call, not a third
check_share=2
[ -f .device/warp_cache.tgz ] && mkdir -p "$HOME/.cache" && tar -xzf .device/warp_cache.tgz -C "$HOME/.cache" && check_share=3

PYTHONPATH=$six timeout $(( $(left) / check_share )) python3 scripts/gpu_check.py --num-envs 256 --steps 20 \
  --out "$OUT/gpu_check_rsl6.json" > "$W/gpu_check.log" 2>&1; echo "gpu_check under 6.x: exit $?" | tee -a "$OUT/rsl6_train.txt"
grep -E '"(ok|max_weight_diff|captured|capture_error)"' "$OUT/gpu_check_rsl6.json" 2>/dev/null || tail -n 20 "$W/gpu_check.log"

train() {  # train <label> <PYTHONPATH> <robot-rl train arguments...>
  local label=$1 path=$2; shift 2
  [ "$(left)" -gt 60 ] || { echo "$label: no time left" | tee -a "$OUT/rsl6_train.txt"; return; }
  PYTHONPATH=$path timeout $(( $(left) - 20 )) python3 -m robot_rl train "$@" > "$W/$label.log" 2>&1
  echo "$label: exit $? | $(grep -E 'trained [0-9]+ iterations' "$W/$label.log" | tail -n 1 | sed 's/.*INFO //')" \
    | tee -a "$OUT/rsl6_train.txt"
  grep -E "Traceback|Error" "$W/$label.log" | tail -n 3
}
common=(task=G1-Stones-Teacher env.num_envs=$NUM_ENVS agent.max_iterations=$TRAIN_ITERS agent.save_interval=20)
train rsl5 "$five" "${common[@]}" log_root=$W/logs5
train rsl6 "$six" "${common[@]}" log_root=$W/logs6
run6=$(ls -d "$W"/logs6/*/*/ 2>/dev/null | head -n 1)
if [ -n "$run6" ]; then
  train rsl6_resume "$six" resume=${run6%/} agent.max_iterations=$(( TRAIN_ITERS + 10 ))
  echo "6.x run's checkpoints: $(cd "$run6" && ls model_*.pt | sort -V | tr '\n' ' ')" | tee -a "$OUT/rsl6_train.txt"
  python3 - "$run6" <<'EOF' | tee -a "$OUT/rsl6_train.txt"
import sys
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from pathlib import Path
steps = {}
for f in sorted(Path(sys.argv[1]).glob("events.out.tfevents.*")):
    acc = EventAccumulator(str(f), size_guidance={"scalars": 0}); acc.Reload()
    for tag in ("Training/mean_reward", "Model/mean_policy_std", "Loss/entropy", "Optimizer/learning_rate"):
        if tag in acc.Tags()["scalars"]:
            s = acc.Scalars(tag); steps.setdefault(tag, []).append((s[0].step, s[-1].step, round(s[-1].value, 4)))
print("6.x run's tags (first step, last step, last value) per session:", steps)
EOF
fi
cp "$W"/*.log "$OUT/" 2>/dev/null
echo "left: $(left) s"
