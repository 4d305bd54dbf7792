#!/usr/bin/env bash
# GPU-machine calls of one session, each a whole experiment that ends before its deadline.
#
#   bash scripts/device_run.sh start <call-seconds>
#       teacher benchmark at 4096 envs with five learners on one env, the fastest also with
#       env.compile_resets and at 8192,
#       the graph-vs-eager check, then the PLANC pipeline (variant "proposed") with the
#       fastest learner: the teacher trains until the call's deadline and stops resumably.
#       SKIP_TRAIN=1 stops after the checks; a later SKIP_BENCH=1 call on the same warm machine
#       trains with the learner that call picked.
#   RUN_NAME=<name> TRAIN_ARGS="<robot-rl train arguments>" bash scripts/device_run.sh train <call-seconds>
#       one run outside the pipeline (the end-to-end baseline, Table I's first column) until the
#       deadline; its parts come back like a pipeline's and, carried in .device/run_<name> (or
#       RUN_DIR), resume it in the next train call. INIT_FROM=<other name>: a new run starts from
#       that run's last checkpoint (its parts carried in .device/run_<other name>, or INIT_DIR), e.g. the
#       baseline's stones stage from its flat stage. EVAL_S=<seconds>: keep that long at the end for
#       the Table I evaluation of the run's last checkpoint (EVAL_ENVS, EVAL_TERRAINS, ...); its
#       tables land in <run>/eval inside the returned parts.
#   EVAL_CHECKPOINTS="<label>=<model_N.pt> ..." EVAL_ENVS=4096 bash scripts/device_run.sh eval <call-seconds>
#       the Table I evaluation (EVAL_TERRAINS, EVAL_DIFFICULTIES, ...) of checkpoints carried in the
#       tree, each beside its run's config.yaml, and for a pipeline's stage with the pipeline.json
#       above its run, which the evaluation records as the column's provenance (e.g.
#       .device/eval_<name>/<pipeline>/{pipeline.json,finetune/<run>/{config.yaml,model_N.pt}}: a few
#       MB where a pipeline's parts would not fit beside the stack's); the tables come back as
#       eval_results.json and eval_table.md.
#   bash scripts/device_run.sh continue <call-seconds> <teacher_s> [<distill_s> [<finetune_s>]]
#       the carried pipeline (.device/run/pipeline.tar.part.*, as the last call returned them)
#       resumes. With teacher_s alone the teacher trains that long more and stays open. With
#       teacher_s and distill_s the teacher gets its budget and is closed (0: as it is), and the
#       distillation trains distill_s more and stays open. With all three, each stage gets its
#       budget and is then closed, and the Table I evaluation of the last closed stage runs if time
#       is left.
#
# Everything worth keeping lands in $OUT (8 files at most): bench_teacher.json, gpu_check.json,
# teacher_rollout.txt (continue: the teacher's last checkpoint rolled out, mean action and noisy, DIAG_ENVS
# worlds (256) for DIAG_S simulated seconds (12), killed after DIAG_TIMEOUT_S (120)),
# pipeline.tar.part.* (a gzip-compressed tar: pipeline.json, configs, logs, tensorboard events, the last checkpoint of each
# stage, the eval tables), and a log tail. Run on the device with the stack installed in /root/site.
# EXTRA_OVERRIDES="k=v ...": start, continue and train add them after the run's own flags, so they win (e.g. a
# learner the bench picked; a second seed: start with EXTRA_OVERRIDES="seed=1", which the pipeline records for
# its later stages; a stage stopped at a given iteration: finetune.agent.max_iterations=5982).
# ROBOT_RL_COMMIT=<hash> (required): the commit pipeline.json records per session (the device's tree has no
# reliable git state).
# <call-seconds> must end inside the device tool's limit (600 s, less what ran before the script, e.g.
# the install): a training still running PACK_RESERVE_S (30) before it is stopped, its last checkpoint
# packed, and the call exits 4 (a call the tool kills returns nothing).
# continue cuts stage budgets that would run past that point (less BUDGET_MARGIN_S, 35, for the
# pipeline's start, stage changes and exit: ~21 s measured in the forty-sixth session, whose 20 s
# margin let the guard kill a finished pipeline), so a stage stops itself, saved and recorded.
# REOPEN=<stage>: continue trains that closed stage on (its later stages start again from it).
# FORK_CHECKPOINT=<model_<k>.pt> with EXTRA_OVERRIDES="seed=<n>": continue branches a new pipeline
# from that teacher checkpoint of the carried one (robot-rl pipeline fork=...; a file in the tree, or
# the name of one in the carried teacher run) and trains its teacher teacher_s; the fork's parts come back.
# TEACHER_MIN_COMPLETION=<0..1> (default 0.8; empty: off): continue's budget closes an open teacher
# only once it completes that share of its courses (robot-rl pipeline teacher.min_completion).
# RUN_CHECK=1: continue first runs gpu_check (graph vs eager, both graphed learners vs rsl-rl's) and
# trains with agent.graphed_update=false unless it passes.
# SKIP_TRAIN=1: the checks and benchmarks only. SOLVER_SWEEP=1: also 3 / 6 solver iterations at 4096; 2: and the old 10 / 20.
# EVAL_TERRAINS="flat height": the Table I evaluation's course types (default: all four). EVAL_DIFFICULTIES="easy=0 mid=0.5 high=1": its rows (default: the paper's mid and high). EVAL_ENVS: worlds per case. EVAL_MAX_TIME_S: episode limit (60; the sixth session's finetuned student needs 33 s for a level-0 course). EVAL_OVERRIDES="key=value ...": changes to the evaluated run's config (e.g. env.terrain.stone_length_hard=0.13). EVAL_SEEDS="0 1 2": course seeds, their worlds pooled per cell (default: seed 0 alone; each seed costs the evaluation's time again). EVAL_PUSHES=1: keep the runs' pushes (robot-rl evaluate --pushes; a robustness check, not Table I's protocol).
# BENCH_DEFAULT_ONLY=1: two learners (the defaults, rsl-rl's update) instead of three. BENCH_GRAPHED_ACT=1: and agent.graphed_act=false (=only: the defaults, graphed act included, against agent.graphed_act=false). SKIP_COMPILE_RESETS=1: no env.compile_resets row.
# DISTILL_BENCH=1: also a distillation iteration at 4096 (GraphedDistillation vs rsl-rl's). SKIP_8192=1: no 8192-env row. SKIP_CHECK=1: no graph-vs-eager check (it also checks the masked-reset graph, first captured after session 3).
# Dry run on a CPU: ROBOT_RL_COMMIT=test SKIP_BENCH=1 NUM_ENVS=4 EVAL_ENVS=4 WORK_DIR=/tmp/dr OUT=/tmp/dr/out bash scripts/device_run.sh start 120
# For continue, copy the returned pipeline.tar.part.* files into .device/run/ and carry [".device/run"]
# (RUN_DIR=<folder> reads them from elsewhere: tests/test_device_run.py). On a warm machine RUN_DIR may
# also name a pipeline folder an earlier call left there: a fork's /root/forks_<variant>/<name>, or
# /root/pl_<variant>/<name>, where the last continue trained.
# (scripts/device_continue_each.sh resumes several such pipelines, e.g. two variants' second seeds, in one call)
# VARIANT=fixed_T|no_momentum: start (and continue) an ablation's pipeline in its own folder on the
# device; keep its parts apart too (e.g. .device/run_fixed_T, carried and read with RUN_DIR).
set -u
export PYTHONPATH=/root/site:$PWD PYTHONUNBUFFERED=1
python -c "import mujoco_warp, rsl_rl, gymnasium" 2>/dev/null || { echo "NO_STACK: make the bootstrap calls first and start the work call with bash scripts/device_install.sh (docs/device/README.md)"; exit 3; }
PHASE=${1:?start, continue, train or eval}; CALL_S=${2:?call seconds}
case "$PHASE" in start|continue|train|eval) ;; *) echo "the phase must be start, continue, train or eval, got '$PHASE'"; exit 2;; esac
# the device's copy of the tree has a git state of its own (stale, or dirty while docs/ are moved
# aside for the carry), so the record's commit comes from the caller: a call that forgot it (the
# forty-seventh session's fourth) records a wrong one in pipeline.json for good
[ -n "${ROBOT_RL_COMMIT:-}" ] || { echo "ROBOT_RL_COMMIT is not set: start the command with export ROBOT_RL_COMMIT=<the checkout's git rev-parse --short HEAD> so pipeline.json records the code that ran"; exit 2; }
T0=$(date +%s)
left() { echo $(( CALL_S - ($(date +%s) - T0) )); }
nvidia-smi --query-gpu=name,memory.used,memory.total --format=csv,noheader
W=${WORK_DIR:-/root}  # scratch folder (logs, pipeline) on the device
mkdir -p "$W"
rc=0  # the pipeline's exit status, returned after whatever it left is packed
VARIANT=${VARIANT:-proposed}  # start: the pipeline's planner variant (proposed, fixed_T, no_momentum)
case "$VARIANT" in proposed|fixed_T|no_momentum) ;; *) echo "VARIANT must be proposed, fixed_T or no_momentum, got '$VARIANT'"; exit 2;; esac
PL_ROOT=$W/pl; [ "$VARIANT" = proposed ] || PL_ROOT=$W/pl_$VARIANT  # one pipeline per folder: continue takes the one it finds
ENV_VARIANT_FILE=$W/env_variant.txt
NUM_ENVS=${NUM_ENVS:-4096}; EVAL_ENVS=${EVAL_ENVS:-1024}  # smaller for a dry run on a CPU
# warp's compiled kernels: a fresh machine spends ~76 s compiling them in its first env build. A
# cache returned by an earlier call (warp_cache.tgz, copied to .device/ and carried) is restored;
# a call that had none returns its own (H100 and H200 are both sm_90: one cache serves both)
WARP_CACHE_PARENT=${WARP_CACHE_PARENT:-$HOME/.cache}; WARP_CACHE_IN=${WARP_CACHE_IN:-.device/warp_cache.tgz}
export WARP_CACHE_PATH=$WARP_CACHE_PARENT/warp  # warp's own default on Linux; it adds its version below
warp_cache_restored=""
if [ -f "$WARP_CACHE_IN" ]; then
  mkdir -p "$WARP_CACHE_PARENT" && tar -xzf "$WARP_CACHE_IN" -C "$WARP_CACHE_PARENT" \
    && warp_cache_restored=1 && echo "warp kernel cache restored from $WARP_CACHE_IN"
fi
return_warp_cache() {  # at most 15 MB, as every returned file
  [ -n "$warp_cache_restored" ] || [ ! -d "$WARP_CACHE_PARENT/warp" ] && return 0
  tar -czf "$W/warp_cache.tgz" -C "$WARP_CACHE_PARENT" warp \
    && [ "$(stat -c %s "$W/warp_cache.tgz")" -le $((15 * 1024 * 1024)) ] && cp "$W/warp_cache.tgz" "$OUT/" \
    && echo "warp kernel cache returned ($(du -h "$W/warp_cache.tgz" | cut -f1))" || echo "warp kernel cache not returned"
}

graphed_confirmed() {  # did gpu_check pass both graphed learners against rsl-rl's (on this card)?
  python -c "import json,sys; c=json.load(open('$OUT/gpu_check.json')); sys.exit(0 if c['graphed_update']['ok'] and c['graphed_distillation']['ok'] else 1)" 2>/dev/null
}
graphed_act_confirmed() {  # and the graphed act (on by default with the graphed update)?
  python -c "import json,sys; c=json.load(open('$OUT/gpu_check.json')); sys.exit(0 if c.get('graphed_act', {}).get('ok') else 1)" 2>/dev/null
}

guarded() {  # guarded <command...>: the command, killed PACK_RESERVE_S (30) before the call's end
  # a training that overruns its budget (a slow first build, a stage the budget does not cover) is
  # stopped here rather than by the device tool, which returns nothing: its last checkpoint (saved
  # every save_interval iterations) is then packed and comes back, and the next call resumes it
  local s=$(( $(left) - ${PACK_RESERVE_S:-30} )) grc=0
  [ "$s" -gt 0 ] || s=1
  timeout -k 5 "$s" "$@" || grc=$?
  # a pipeline whose record is written but whose process was still ending (the forty-sixth
  # session's last call: ~7 s of exit after its last line) lost nothing; every guarded command
  # writes $W/train.log, and `robot-rl pipeline` ends it with that line once pipeline.json is saved
  if [ "$grc" = 124 ] && grep -q "pipeline record saved" $W/train.log 2>/dev/null; then
    echo "the pipeline had saved its record; its process, still ending, was stopped ${PACK_RESERVE_S:-30} s before the call's end (nothing lost)"
    grc=0
  elif [ "$grc" = 124 ]; then
    # exit 4, not timeout's 124, which the device tool reads as its own time-out (parts do come back)
    echo "training killed ${PACK_RESERVE_S:-30} s before the call's end (after $s s), past its budget; its last checkpoint is packed (exit 4)"
    grc=4
  fi
  return $grc
}

pack() {  # the pipeline folder with only the last checkpoint of each run, in 15 MB parts under $OUT
  local folder=${1%/}  # (a file that comes back is at most 16 MiB; the parts are rejoined with cat)
  # gzip: the tensorboard events shrink ~3x, the whole ~40 % (the ninth session's 56 MB of parts
  # would be 34 MB), and what a call carries in is capped at 64 MiB
  (cd "$(dirname "$folder")" && name=$(basename "$folder") \
   && { find "$name" -type f ! -name 'model_*.pt'; for run in "$name"/*/*/; do ls -t "$run"model_*.pt 2>/dev/null | head -n 1; done; } > $W/pack.list \
   && tar -cf - -T $W/pack.list | gzip -6 | split -b 15M - "$OUT/pipeline.tar.part.")
  ls -la "$OUT"/pipeline.tar.part.*
}

unpack_parts() {  # unpack_parts <parts folder> <destination>: rejoin returned parts and untar them
  # fails, saying why, on missing or broken parts: a caller that went on would train a new run
  local first z=""  # parts packed before the ninth session are a plain tar, later ones gzip
  first=$(ls "$1"/pipeline.tar.part.* 2>/dev/null | head -n 1)
  if [ -z "$first" ] && [ -f "$1/pipeline.json" ]; then
    # a pipeline folder an earlier call left on this warm machine (e.g. /root/forks_fixed_T/<fork>):
    # its parts went back with that call, the folder itself is still here
    cp -r "${1%/}" "$2/" && return 0
  fi
  [ -n "$first" ] || { echo "no pipeline.tar.part.* in $1 (carry the folder a call returned them in, or name a pipeline folder on this machine)"; return 1; }
  [ "$(head -c 2 "$first" | od -An -tx1 | tr -d ' \n')" = 1f8b ] && z=-z
  cat "$1"/pipeline.tar.part.* | tar -x $z -f - -C "$2" \
    || { echo "could not unpack the carried parts in $1 (carry the folder a call returned them in)"; return 1; }
}

table1_eval() {  # table1_eval "<label>=<checkpoint or run> ..." <destination>: the Table I evaluation
  # (EVAL_ENVS worlds per case, EVAL_TERRAINS, EVAL_DIFFICULTIES, EVAL_MAX_TIME_S, EVAL_SEEDS) until 40 s before
  # the deadline, its tables copied to <destination>, which travels inside the returned parts
  # (several checkpoints, split on spaces, share the cases' courses). An earlier call's tables on a
  # warm machine go first, in $W/eval and in <destination> (a resumed run carries its previous
  # call's there; they stay in the old parts), so a failed evaluation leaves none to be taken for
  # this call's: the fiftieth session's eval call with a bad override returned the previous one's
  rm -rf $W/eval "$2"
  timeout $(( $(left) - 40 )) python -m robot_rl evaluate $1 --num-envs $EVAL_ENVS \
    --max-time-s ${EVAL_MAX_TIME_S:-60} --terrains ${EVAL_TERRAINS:-flat height up_stairs down_stairs} \
    ${EVAL_DIFFICULTIES:+--difficulties $EVAL_DIFFICULTIES} ${EVAL_OVERRIDES:+--override $EVAL_OVERRIDES} \
    ${EVAL_SEEDS:+--seed $EVAL_SEEDS} ${EVAL_PUSHES:+--pushes} \
    --out $W/eval > $W/eval.log 2>&1 || tail -n 5 $W/eval.log
  [ -d $W/eval ] && cp -r $W/eval "$2"
}

unpack_run() {  # unpack_run <parts folder> <run name>: the returned parts of a train call into $W/runs; prints its run folder
  # (or, on stderr, why not; call it as `run=$(unpack_run ...) || exit 2`)
  unpack_parts "$1" "$W/runs" >&2 || return 1
  local run; run=$(ls -d "$W/runs/$2"/*/*/ 2>/dev/null | head -n 1)
  [ -n "$run" ] || { echo "the parts in $1 hold no run '$2'" >&2; return 1; }
  echo "$run"
}

if [ "$PHASE" = eval ]; then
  # checkpoints carried in the tree, evaluated as Table I's cells; nothing trains, nothing is packed
  [ -n "${EVAL_CHECKPOINTS:-}" ] || { echo "eval: name the checkpoints, EVAL_CHECKPOINTS=\"<label>=<model_N.pt> ...\""; exit 2; }
  for item in $EVAL_CHECKPOINTS; do
    ckpt=${item#*=}
    [ -f "$ckpt" ] || { echo "eval: no checkpoint $ckpt (carry its folder)"; exit 2; }
    [ -f "$(dirname "$ckpt")/config.yaml" ] || { echo "eval: no config.yaml beside $ckpt (copy its run's)"; exit 2; }
  done
  table1_eval "$EVAL_CHECKPOINTS" $W/eval_tables  # (prints its log's tail if the evaluation fails)
  return_warp_cache
  [ -f $W/eval_tables/results.json ] || { echo "eval: no tables came out (the log's tail is above)"; exit 5; }
  cp $W/eval_tables/results.json "$OUT/eval_results.json" && cp $W/eval_tables/table.md "$OUT/eval_table.md"
  cat "$OUT/eval_table.md"
  exit 0
elif [ "$PHASE" = train ]; then
  # one training run outside the pipeline (the end-to-end baseline): RUN_NAME names it, TRAIN_ARGS
  # are `robot-rl train`'s arguments for a new run; carried parts (RUN_DIR, default
  # .device/run_<RUN_NAME>) resume it instead. It trains until the call's deadline.
  name=${RUN_NAME:?RUN_NAME=<a name for this run, e.g. baseline_flat>}
  folder=$W/runs/$name; mkdir -p "$folder"
  carried=${RUN_DIR:-.device/run_$name}
  if ls "$carried"/pipeline.tar.part.* > /dev/null 2>&1; then
    run=$(unpack_run "$carried" "$name") || exit 2
    args="resume=${run%/}"
  else
    args=${TRAIN_ARGS:?TRAIN_ARGS=<robot-rl train arguments of the new run, e.g. configs/baseline_flat.yaml>}
    if [ -n "${INIT_FROM:-}" ]; then  # a new run from another one's last checkpoint (carried in .device/run_<INIT_FROM>)
      init=$(unpack_run "${INIT_DIR:-.device/run_$INIT_FROM}" "$INIT_FROM") || exit 2
      args="$args init_checkpoint=${init%/}"
    fi
  fi
  eval_s=${EVAL_S:-0}  # seconds kept for the Table I evaluation of the run's last checkpoint (0: none)
  call_left=$(left)
  train_s=$(( call_left - 60 - eval_s ))
  [ "$train_s" -ge 0 ] || train_s=0  # a call too short for the 60 s kept for packing: one iteration
  # the arithmetic in the log: the fiftieth session's call asked for `train 215` with EVAL_S=150
  # and got 4 s of training, one iteration
  echo "$name: $train_s s of training ($call_left s left in the call - 60 s kept for packing - EVAL_S $eval_s s; $args)"
  [ "$train_s" -ge 60 ] || echo "warning: only $train_s s of training (an iteration at 4096 worlds takes ~0.25 s on an H100," \
    "the first a few seconds); give the call more seconds or a smaller EVAL_S"
  guarded python -m robot_rl train $args log_root=$folder env.num_envs=$NUM_ENVS max_time_s=$train_s \
    agent.save_interval=50 ${EXTRA_OVERRIDES:-} > $W/train.log 2>&1 || rc=$?
  run_folder=$(ls -d "$folder"/*/*/ | head -n 1)
  if [ "$eval_s" -gt 0 ] && [ "$rc" = 0 ] && [ -n "$run_folder" ] && [ "$(left)" -gt 90 ]; then
    table1_eval "$name=${run_folder%/}" "${run_folder}eval"
  fi
elif [ "$PHASE" = start ]; then
  if [ -z "${SKIP_BENCH:-}" ]; then
  # one env with the CUDA defaults (masked resets + compiled planner) and five learners on it, to
  # get at the PPO update (0.17 s against the device probe's 70 ms): as configured, TF32 matmuls,
  # TF32 + rsl-rl's torch.compile of the models, the CUDA-graphed update (GraphedPPO) without and
  # with TF32. The first build also compiles warp's kernels.
  best=""
  learners=("" "agent.graphed_update=false" "agent.graphed_update=false agent.tf32_matmul=false")
  [ -n "${BENCH_DEFAULT_ONLY:-}" ] && learners=("" "agent.graphed_update=false")  # the defaults and rsl-rl's update
  [ -n "${BENCH_GRAPHED_ACT:-}" ] && learners+=("agent.graphed_act=false")  # the rollout's inference eager
  [ "${BENCH_GRAPHED_ACT:-}" = only ] && learners=("" "agent.graphed_act=false")  # just the defaults against it
  timeout $(( $(left) < 330 ? $(left) - 10 : 330 )) python scripts/benchmark.py --task G1-Stones-Teacher --num-envs 4096 \
    --steps 30 --repeats 3 --ppo-iters 3 --out $W/bench.json \
    --update-variants "${learners[@]}" \
      > $W/bench.log 2>&1 \
    && read -r best_rate best <<< "$(python scripts/device_bench_merge.py default $W/bench.json "$OUT/bench_teacher.json")" \
    && echo "fastest learner: '${best:-as configured}' ($best_rate env steps/s)" \
    || { echo "4096 benchmark FAILED"; tail -n 15 $W/bench.log; best=""; }
  echo "$best" > "$ENV_VARIANT_FILE"
  # the reset graph's course arithmetic compiled (env.compile_resets, off until measured), fastest learner
  [ -z "${SKIP_COMPILE_RESETS:-}" ] && [ "$(left)" -gt 150 ] && timeout 120 python scripts/benchmark.py --task G1-Stones-Teacher --num-envs 4096 --steps 30 --repeats 3 \
    --ppo-iters 3 --out $W/bench.json $best env.compile_resets=true > $W/bench.log 2>&1 \
    && python scripts/device_bench_merge.py "env.compile_resets=true ${best}" $W/bench.json "$OUT/bench_teacher.json" > /dev/null \
    || { echo "compile_resets row FAILED or skipped"; tail -n 15 $W/bench.log; }
  [ -z "${SKIP_8192:-}" ] && [ "$(left)" -gt 150 ] && timeout $(( $(left) < 160 ? $(left) - 10 : 160 )) python scripts/benchmark.py --task G1-Stones-Teacher --num-envs 8192 --steps 30 --repeats 3 \
    --ppo-iters 3 --out $W/bench.json $best > $W/bench.log 2>&1 \
    && python scripts/device_bench_merge.py "${best:-default}" $W/bench.json "$OUT/bench_teacher.json" > /dev/null \
    || { echo "8192 row FAILED or skipped"; tail -n 15 $W/bench.log; }
  if [ -n "${SOLVER_SWEEP:-}" ]; then  # fewer (the old default: more) Newton / line-search iterations: speed vs penetration
    sweep=("env.sim.solver_iterations=3 env.sim.ls_iterations=6" "env.sim.solver_iterations=10 env.sim.ls_iterations=20")
    [ "$SOLVER_SWEEP" = 1 ] && sweep=("${sweep[0]}")  # SOLVER_SWEEP=2: both settings
    for solver in "${sweep[@]}"; do
      [ "$(left)" -lt 120 ] && break
      timeout 100 python scripts/benchmark.py --task G1-Stones-Teacher --num-envs 4096 --steps 30 --repeats 3 \
        --ppo-iters 2 --out $W/bench.json $best $solver > $W/bench.log 2>&1 \
        && python scripts/device_bench_merge.py "${best:-default} $solver" $W/bench.json "$OUT/bench_teacher.json" > /dev/null \
        || { echo "solver variant $solver FAILED"; tail -n 5 $W/bench.log; }
    done
  fi
  if [ -n "${DISTILL_BENCH:-}" ] && [ "$(left)" -gt 110 ]; then  # the student stage: graphed vs rsl-rl's update
    timeout $(( $(left) - 55 < 130 ? $(left) - 55 : 130 )) python scripts/benchmark.py --task G1-Stones-Distill --num-envs 4096 --steps 30 --repeats 2 \
      --ppo-iters 1 --out $W/bench.json --update-variants "" "agent.graphed_update=false" > $W/bench.log 2>&1 \
      && python scripts/device_bench_merge.py "distill" $W/bench.json "$OUT/bench_teacher.json" > /dev/null \
      || { echo "distillation rows FAILED or cut"; tail -n 5 $W/bench.log; }
  fi
  python scripts/device_bench_merge.py --table "$OUT/bench_teacher.json"
  [ -z "${SKIP_CHECK:-}" ] && [ "$(left)" -gt 60 ] && timeout $(( $(left) < 100 ? $(left) - 10 : 100 )) python scripts/gpu_check.py --num-envs 256 --steps 20 --out "$OUT/gpu_check.json" > $W/gpu_check.log 2>&1
  # the graphed learners are on by default on CUDA: off unless gpu_check confirmed both
  if [[ "$best" != *graphed_update=false* ]] && ! graphed_confirmed; then
    best="$(echo "$best" | sed 's/agent.graphed_update=true//') agent.graphed_update=false"; echo "$best" > "$ENV_VARIANT_FILE"
    echo "graphed learners not confirmed by gpu_check: training without them ('$best')"
  elif [[ "$best" != *graphed_act=false* ]] && ! graphed_act_confirmed; then
    best="$best agent.graphed_act=false"; echo "$best" > "$ENV_VARIANT_FILE"
    echo "graphed act not confirmed by gpu_check: training with the eager act ('$best')"
  fi
  if [ -z "${SKIP_CHECK:-}" ]; then
    grep -E '"(ok|first_step_obs_max_abs_diff|obs_max_abs_diff|eager_vs_eager_obs_max_abs_diff|max_weight_diff|max_weight_change|captured)"' "$OUT/gpu_check.json" \
      || tail -n 20 $W/gpu_check.log
  fi
  else best=$(cat "$ENV_VARIANT_FILE" 2>/dev/null || true); fi  # an earlier bench call's pick, on a warm machine
  [ -n "${SKIP_TRAIN:-}" ] && { cp $W/gpu_check.log "$OUT/" 2>/dev/null; return_warp_cache; exit 0; }
  # the teacher's max_time_s counts its env build and warp's first compile (~76 s without a carried
  # cache) too; 75 s are left for the pipeline's bookkeeping and the packing
  train_s=$(( $(left) - 75 ))
  echo "teacher: $train_s s"
  guarded python -m robot_rl pipeline root=$PL_ROOT variant=$VARIANT env.num_envs=$NUM_ENVS \
    teacher.agent.max_iterations=100000 teacher.agent.save_interval=50 $best ${EXTRA_OVERRIDES:-} \
    teacher.max_time_s=$train_s > $W/train.log 2>&1 || rc=$?
  folder=$(ls -d $PL_ROOT/*/ | head -n 1)
else
  TEACHER_S=${3:?}; DISTILL_S=${4:-}; FINETUNE_S=${5:-}
  # broken or missing parts end the call here: a continue without its pipeline would start a new one
  carried=${RUN_DIR:-.device/run}
  # PL_ROOT holds this pipeline alone: on a warm machine an earlier call's pipeline (e.g. a fork's
  # parent) would otherwise be the folder found below
  rm -rf $W/unpacked && mkdir -p $W/unpacked && unpack_parts "$carried" $W/unpacked || exit 2
  rm -rf $PL_ROOT && mv $W/unpacked $PL_ROOT
  folder=$(ls -d $PL_ROOT/*/ 2>/dev/null | head -n 1)
  [ -n "$folder" ] || { echo "the parts in $carried hold no pipeline folder"; exit 2; }
  best=$(python - "$folder" <<'PY'
import sys, yaml, pathlib
run = yaml.safe_load(next(pathlib.Path(sys.argv[1]).glob("teacher/*/config.yaml")).read_text())
env, agent = run["env"], run["agent"]
flags = [f"env.{k}={str(env[k]).lower()}" for k in ("masked_resets", "compile_reference") if env.get(k) is not None]
if agent.get("torch_compile_mode"):
    flags.append(f"agent.torch_compile_mode={agent['torch_compile_mode']}")
for key in ("tf32_matmul", "graphed_update"):
    if agent.get(key):
        flags.append(f"agent.{key}=true")
print(" ".join(flags))
PY
)
  best="$best ${EXTRA_OVERRIDES:-}"  # e.g. the learner an earlier bench picked: "$(cat /root/env_variant.txt)"
  # a budget closes the teacher only once it finishes most of its courses (docs/training.md, the
  # fixed-T teacher closed at 1805 iterations): TEACHER_MIN_COMPLETION= (empty) closes it regardless
  gate=${TEACHER_MIN_COMPLETION-0.8}
  [ -n "$gate" ] && best="$best teacher.min_completion=$gate"
  if [ -n "${RUN_CHECK:-}" ]; then  # a fresh machine: confirm the graphed learners before training with them
    timeout 150 python scripts/gpu_check.py --num-envs 64 --steps 12 --out "$OUT/gpu_check.json" > $W/gpu_check.log 2>&1
    if ! graphed_confirmed; then
      best="$best agent.graphed_update=false"; echo "graphed learners not confirmed by gpu_check: training without them"
    elif ! graphed_act_confirmed; then
      best="$best agent.graphed_act=false"; echo "graphed act not confirmed by gpu_check: training with the eager act"
    fi
    grep -E '"(ok|max_weight_diff|max_weight_change|captured)"' "$OUT/gpu_check.json" || tail -n 20 $W/gpu_check.log
  fi
  echo "env variant of the run: '${best:-default}'"
  # the stages' budgets count from the pipeline's start, some seconds into this script, and the guard
  # stops a training PACK_RESERVE_S before the call's end, losing what it trained since its last
  # checkpoint and the session's record (the forty-third session's `continue 150 110`): budgets
  # that would outrun the guard are cut to fit, the last given one first
  room=$(( $(left) - ${PACK_RESERVE_S:-30} - ${BUDGET_MARGIN_S:-35} ))
  excess=$(( TEACHER_S + ${DISTILL_S:-0} + ${FINETUNE_S:-0} - room ))
  if [ "$excess" -gt 0 ]; then
    echo "stage budgets $TEACHER_S ${DISTILL_S:--} ${FINETUNE_S:--} s outrun the call's $room s left for training: cut by $excess s"
    for stage in FINETUNE_S DISTILL_S TEACHER_S; do
      [ -n "${!stage}" ] && [ "$excess" -gt 0 ] || continue
      cut=$(( ${!stage} < excess ? ${!stage} : excess ))
      printf -v "$stage" '%s' $(( ${!stage} - cut )); excess=$(( excess - cut ))
    done
  fi
  if [ -z "$DISTILL_S" ]; then budgets="teacher.max_time_s=$TEACHER_S"
  elif [ -z "$FINETUNE_S" ]; then budgets="teacher.budget_s=$TEACHER_S distill.max_time_s=$DISTILL_S"
  else budgets="teacher.budget_s=$TEACHER_S distill.budget_s=$DISTILL_S finetune.budget_s=$FINETUNE_S"; fi
  target="resume=$folder ${REOPEN:+reopen=$REOPEN}"
  if [ -n "${FORK_CHECKPOINT:-}" ]; then
    # a branch of the carried pipeline's teacher under a new seed (robot-rl pipeline fork=...): the
    # checkpoint (a file in the tree, e.g. runs/<parent>/model_<k>.pt, or one inside the parts) goes
    # into the parent's teacher run folder, and the fork is a new pipeline folder of its own
    [[ "${EXTRA_OVERRIDES:-}" == *seed=* ]] || { echo "FORK_CHECKPOINT needs EXTRA_OVERRIDES=\"seed=<n>\" (not the parent's seed)"; exit 2; }
    parent_run=$(ls -d "$folder"teacher/*/ 2>/dev/null | head -n 1)
    [ -n "$parent_run" ] || { echo "the carried pipeline $folder has no teacher run to fork"; exit 2; }
    fork_ckpt="$parent_run$(basename "$FORK_CHECKPOINT")"
    if [ ! -f "$fork_ckpt" ]; then
      [ -f "$FORK_CHECKPOINT" ] || { echo "FORK_CHECKPOINT=$FORK_CHECKPOINT: no such file (nor in $parent_run)"; exit 2; }
      cp "$FORK_CHECKPOINT" "$fork_ckpt"
    fi
    rm -rf $W/forks_$VARIANT  # an earlier call's fork on a warm machine: it came back with that call
    target="fork=$fork_ckpt root=$W/forks_$VARIANT"
  fi
  # the iteration limits are only there for the budgets to close the stages: they go first so that
  # EXTRA_OVERRIDES (in $best) can set a stage's own, e.g. finetune.agent.max_iterations=5982
  guarded python -m robot_rl pipeline $target env.num_envs=$NUM_ENVS \
    teacher.agent.max_iterations=100000 teacher.agent.save_interval=50 \
    distill.agent.max_iterations=100000 distill.agent.save_interval=10 \
    finetune.agent.max_iterations=100000 finetune.agent.save_interval=20 $best $budgets > $W/train.log 2>&1 || rc=$?
  if [ -n "${FORK_CHECKPOINT:-}" ]; then  # what follows (rollout, packing) is the fork's
    folder=$(ls -d $W/forks_$VARIANT/*/ 2>/dev/null | head -n 1)
    [ -n "$folder" ] || { echo "the fork made no pipeline folder: see train.log"; tail -n 20 $W/train.log; exit 2; }
    echo "the fork's pipeline on this machine: $folder (RUN_DIR=$folder continues it while the machine is warm)"
  fi
  # does the teacher's MEAN action walk? (distillation clones it; the fourth session's teacher
  # walked only with its sampling noise): DIAG_ENVS worlds, DIAG_S s, deterministic, then with its own std
  teacher_ckpt=$(ls -t "$folder"/teacher/*/model_*.pt 2>/dev/null | head -n 1)
  teacher_open=$(python -c "import json; print(json.load(open('$folder/pipeline.json'))['stages']['teacher']['status'] != 'done')")
  diag_timeout=${DIAG_TIMEOUT_S:-120}
  if [ -n "$teacher_ckpt" ] && [ "$teacher_open" = True ] && [ "$(left)" -gt $((2 * diag_timeout + 30)) ]; then
    for noise in 0 policy; do
      echo "== $(basename "$teacher_ckpt"), action noise $noise" >> "$OUT/teacher_rollout.txt"
      # its own log: a rollout killed by the timeout (or failing) says so instead of printing nothing
      diag_rc=0
      timeout $diag_timeout python scripts/rollout_diagnostics.py "$teacher_ckpt" --num-envs ${DIAG_ENVS:-256} \
        --seconds ${DIAG_S:-12} --noise $noise > $W/rollout.log 2>&1 || diag_rc=$?
      grep -E "^t=|terminations" $W/rollout.log >> "$OUT/teacher_rollout.txt" || true
      if [ "$diag_rc" != 0 ]; then
        { echo "rollout exited $diag_rc (124: killed after DIAG_TIMEOUT_S=$diag_timeout s); its last lines:"
          tail -n 3 $W/rollout.log; } >> "$OUT/teacher_rollout.txt"
      fi
    done
    cat "$OUT/teacher_rollout.txt"
  elif [ -n "$teacher_ckpt" ] && [ "$teacher_open" = True ]; then
    # said, not silent: the fourteenth session's short call came back without the rollout and without a word
    echo "teacher rollout skipped: $(left) s of the call left, it needs $((2 * diag_timeout + 30)) (2 x DIAG_TIMEOUT_S + 30)"
  fi
  last=$(python -c "import json,sys; m=json.load(open('$folder/pipeline.json'))['stages']; \
print(next((m[s]['final_checkpoint'] for s in ('finetune','distill') if m.get(s,{}).get('status')=='done'), ''))")
  if [ -n "$last" ] && [ "$(left)" -gt 90 ]; then
    table1_eval "$VARIANT=$last" "$folder/eval"  # inside the pipeline parts (8 files at most come back)
  fi
fi
pack "$folder"
grep -E "Learning iteration|Mean reward:|Mean episode length|Episode/distance_m|Episode_Reward/clf:|Loss/behavior|behavior|=== stage|time budget|stopped|Iteration time|Total timesteps" \
  $W/train.log | tail -n 40 > "$OUT/train_tail.txt"
tail -n 5 $W/train.log >> "$OUT/train_tail.txt"
cat "$OUT/train_tail.txt"
return_warp_cache
[ "$rc" = 0 ] || echo "pipeline FAILED (exit $rc): see train_tail.txt"
exit $rc
