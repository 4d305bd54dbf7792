#!/usr/bin/env bash
# One GPU-machine call: checks, benchmark, then a teacher training run until the time runs out.
# Usage (on the device, stack installed in /root/site): bash scripts/device_run.sh <train-seconds>
set -u
export PYTHONPATH=/root/site:$PWD PYTHONUNBUFFERED=1
python -c "import mujoco_warp, rsl_rl" 2>/dev/null || { echo "NO_STACK: run the three bootstrap calls first"; exit 3; }
nvidia-smi --query-gpu=name --format=csv,noheader
TRAIN_S=${1:-300}
python scripts/gpu_check.py --num-envs 256 --steps 20 --out "$OUT/gpu_check.json" > /root/gpu_check.log 2>&1
tail -n 12 /root/gpu_check.log
python scripts/benchmark.py --task G1-Stones-Teacher --num-envs 4096 8192 --steps 30 --repeats 3 --ppo-iters 3 \
  --out "$OUT/bench_teacher.json" > /root/bench.log 2>&1
grep -A4 "^# " /root/bench.log | tail -n 5; grep -E "Error|error" /root/bench.log | tail -n 5
timeout "$TRAIN_S" python -m robot_rl train task=G1-Stones-Teacher env.num_envs=4096 agent.max_iterations=20000 \
  agent.save_interval=50 log_root=/root/logs > /root/train.log 2>&1
run=$(ls -d /root/logs/*/* | tail -n 1)
cp "$run/config.yaml" "$OUT/teacher_config.yaml"
cp "$(ls -t "$run"/model_*.pt | head -n 1)" "$OUT/"
cp "$run"/events.out.tfevents.* "$OUT/"
grep -E "Learning iteration|Mean reward:|Mean episode length|Episode/distance_m|Episode_Reward/clf:|Computation" /root/train.log | tail -n 14 > "$OUT/train_tail.txt"
cat "$OUT/train_tail.txt"
