#!/usr/bin/env bash
# One GPU-machine call: graph checks, benchmark variants, then a teacher training run until the time runs out.
# Usage (on the device, stack installed in /root/site): bash scripts/device_run.sh <train-seconds> [train overrides...]
# To continue a run from an earlier call, carry its folder (config.yaml + model_<it>.pt) and set
# RESUME_DIR=<that folder>; SKIP_BENCH=1 skips the checks and benchmarks to give training the whole call.
set -u
export PYTHONPATH=/root/site:$PWD PYTHONUNBUFFERED=1
python -c "import mujoco_warp, rsl_rl, gymnasium" 2>/dev/null || { echo "NO_STACK: run the three bootstrap calls first"; exit 3; }
nvidia-smi --query-gpu=name --format=csv,noheader
TRAIN_S=${1:-300}; shift || true
if [ -z "${SKIP_BENCH:-}" ]; then
python scripts/gpu_check.py --num-envs 256 --steps 20 --out "$OUT/gpu_check.json" > /root/gpu_check.log 2>&1
python scripts/gpu_check.py --num-envs 256 --steps 20 --out "$OUT/gpu_check_masked.json" masked_resets=true >> /root/gpu_check.log 2>&1
grep -E '"(ok|first_step_obs_max_abs_diff|obs_max_abs_diff|eager_vs_eager_obs_max_abs_diff)"' "$OUT"/gpu_check*.json
for variant in "" "env.masked_resets=true" "env.masked_resets=true env.compile_reference=true"; do
  python scripts/benchmark.py --task G1-Stones-Teacher --num-envs 4096 --steps 30 --repeats 3 --ppo-iters 3 \
    --out /root/bench.json $variant > /root/bench.log 2>&1
  echo "variant: ${variant:-default}"; grep -A2 "^# " /root/bench.log | tail -n 2
  python - "$variant" <<'PY'
import json, os, sys
out = os.path.join(os.environ["OUT"], "bench_teacher.json")
rows = json.load(open(out))["results"] if os.path.exists(out) else []
new = json.load(open("/root/bench.json"))
for r in new["results"]:
    r["variant"] = sys.argv[1] or "default"
rows += new["results"]
json.dump({"meta": new["meta"], "results": rows}, open(out, "w"), indent=2)
PY
done
fi
mkdir -p /root/logs/resumed
extra=()
if [ -n "${RESUME_DIR:-}" ]; then
  cp -r "$RESUME_DIR" /root/logs/resumed/run && extra=("resume=/root/logs/resumed/run")
fi
timeout "$TRAIN_S" python -m robot_rl train task=G1-Stones-Teacher env.num_envs=4096 agent.max_iterations=20000 \
  agent.save_interval=50 log_root=/root/logs "${extra[@]}" "$@" > /root/train.log 2>&1
run=$(dirname "$(ls -t /root/logs/*/*/model_*.pt | head -n 1)")
cp "$run/config.yaml" "$OUT/teacher_config.yaml"
cp "$(ls -t "$run"/model_*.pt | head -n 1)" "$OUT/"
cp "$run"/events.out.tfevents.* "$OUT/"
grep -E "Learning iteration|Mean reward:|Mean episode length|Episode/distance_m|Episode_Reward/clf:" /root/train.log | tail -n 12 > "$OUT/train_tail.txt"
cat "$OUT/train_tail.txt"
