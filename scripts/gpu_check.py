"""GPU-only checks: the CUDA-graph env step agrees with the eager one, and reports what a GPU run sizes.

    python scripts/gpu_check.py --task G1-Stones-Teacher --num-envs 256 --steps 20 --out gpu_check.json

Builds the task twice with the same seed (graphs on, graphs off), drives both with the same
deterministic actions, and reports the largest difference of observations, rewards and dones.
Physics on the GPU uses atomics, so tiny differences are expected and grow as robots fall; a
third, eager rollout measures that drift on its own, to compare the graph-vs-eager gap with.
Before step 10, eight worlds are pushed off the lane in every rollout: that step must terminate
and reset them (the masked-reset graph on the GPU), back on the lane at spawn height; they are left
out of the comparisons afterwards (their new courses come from differently advanced RNG streams).
Exits non-zero if the first step disagrees, no graph was captured or a forced reset failed.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys

import torch


def rollout(task: str, num_envs: int, steps: int, graphs: bool, seed: int, overrides: list[str] = (),
            reset_step: int = 10, forced: int = 8):
    """Sinusoidal actions for ``steps`` steps; before step ``reset_step`` the first ``forced`` worlds
    are moved off the lane, so that step terminates and resets them (through the masked-reset
    graph on the GPU). Returns per-step obs/reward/done, the graphs used and the forced reset's
    outcome (done, episode length 0, back on the lane at spawn height)."""
    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
    from robot_rl.envs.tasks import task_cfg_factory

    from robot_rl.config import apply_overrides

    cfg = apply_overrides(task_cfg_factory(task)(), list(overrides))
    cfg.num_envs = num_envs
    cfg.seed = seed
    cfg.capture_graphs = graphs
    cfg.events = {k: v for k, v in cfg.events.items() if v.mode != "interval"}  # no random pushes
    for group in cfg.observations.values():
        group.enable_noise = False
    torch.manual_seed(seed)
    env = ManagerBasedRLEnv(cfg)
    t = torch.arange(env.num_actions, device=env.device, dtype=torch.float32)
    obs_hist, rew_hist, done_hist = [], [], []
    forced_reset = {}
    for k in range(steps):
        if k == reset_step:
            env.sim.data.qpos[:forced, 1] = 1.0  # |y| > half a stone width: terminated this step
            env.sim.forward_kinematics()
        action = 0.3 * torch.sin(0.2 * k + t).expand(num_envs, -1)
        obs, rew, done, _ = env.step(action)
        if k == reset_step:
            height = env.robot.root_pos_w[:forced, 2] - env.terrain.table.spawn_pos_w[:forced, 2]
            forced_reset = {"done": bool(done[:forced].all()),
                            "episode_length_zero": bool((env.episode_length_buf[:forced] == 0).all()),
                            "max_abs_y": float(env.robot.root_pos_w[:forced, 1].abs().max()),
                            "pelvis_height_range": [float(height.min()), float(height.max())]}
            forced_reset["ok"] = (forced_reset["done"] and forced_reset["episode_length_zero"]
                                  and forced_reset["max_abs_y"] < 0.05 and 0.7 < float(height.min())
                                  and float(height.max()) < 0.85)
        obs_hist.append({g: v[forced:].clone() for g, v in obs.items()})  # reset worlds drew new courses
        rew_hist.append(rew[forced:].clone())
        done_hist.append(done[forced:].clone())
    graphs_used = sorted(k for k, g in env._graphs.items() if g is not None)
    env.close()
    return obs_hist, rew_hist, done_hist, graphs_used, forced_reset


def graphed_update_check(device: str) -> dict:
    """GraphedPPO vs rsl-rl's PPO, two updates on the same synthetic rollouts (4096 envs x 24 steps,
    the teacher's minibatching): on CUDA the 17 minibatches after the warm-up are graph replays."""
    from robot_rl.training.graphed_ppo_check import compare

    out = compare(device, updates=2, num_envs=4096 if device == "cuda" else 64, steps=24)
    out.pop("algorithms")
    # float sums reorder on the GPU: the weights may differ by rounding, far below one update's change
    out["ok"] = (out["max_weight_diff"] < 1e-3 * out["max_weight_change"]
                 and (out["graphed"]["captured"] or device != "cuda"))
    return out


def graphed_distillation_check(device: str) -> dict:
    """GraphedDistillation vs rsl-rl's Distillation, two updates on the same synthetic rollouts
    (4096 envs x 120 steps, 10 epochs, gradient length 2: 600 gradient steps per update, all but
    the warm-up replays of one graph on CUDA)."""
    from robot_rl.training.graphed_distillation_check import compare

    out = compare(device, updates=2, num_envs=4096 if device == "cuda" else 32, steps=120 if device == "cuda" else 8)
    out.pop("algorithms")
    out["ok"] = (out["max_weight_diff"] < 1e-3 * out["max_weight_change"]
                 and (out["graphed"]["captured"] or device != "cuda"))
    return out


def graphed_act_check(device: str) -> dict:
    """GraphedPPO's graphed ``act`` (``agent.graphed_act``, on with the graphed update) against
    rsl-rl's ``act``: 8 calls at 4096 envs, the last 5 graph replays on CUDA (values and
    distribution parameters must agree; the stored log-prob must be that of the graph's own sample;
    each replay must draw anew)."""
    from robot_rl.training.graphed_ppo_check import compare_act

    return compare_act(device, calls=8, num_envs=4096 if device == "cuda" else 16)


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--task", default="G1-Stones-Teacher")
    p.add_argument("--num-envs", type=int, default=256)
    p.add_argument("--steps", type=int, default=20, help="> 10: the forced reset happens before step 10")
    p.add_argument("--tol", type=float, default=1e-2)
    p.add_argument("--out", default="gpu_check.json")
    p.add_argument("overrides", nargs="*", help="env config overrides for all rollouts, e.g. masked_resets=true")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO)
    import warp as wp

    wp.config.quiet = True
    a = rollout(args.task, args.num_envs, args.steps, True, 7, args.overrides)
    b = rollout(args.task, args.num_envs, args.steps, False, 7, args.overrides)
    # eager twice: how far GPU physics alone (atomics, no bitwise determinism) drifts in as many steps
    c = rollout(args.task, args.num_envs, args.steps, False, 7, args.overrides)
    eager_drift = max(float((x[g] - y[g]).abs().max()) for x, y in zip(b[0], c[0]) for g in x)
    obs_diff = max(float((x[g] - y[g]).abs().max()) for x, y in zip(a[0], b[0]) for g in x)
    rew_diff = max(float((x - y).abs().max()) for x, y in zip(a[1], b[1]))
    done_diff = max(int((x != y).sum()) for x, y in zip(a[2], b[2]))
    first_obs_diff = max(float((a[0][0][g] - b[0][0][g]).abs().max()) for g in a[0][0])
    update = graphed_update_check("cuda" if torch.cuda.is_available() else "cpu")
    distillation = graphed_distillation_check("cuda" if torch.cuda.is_available() else "cpu")
    try:  # reported on its own, not part of "ok": device_run.sh turns only the graphed act off when it fails
        act = graphed_act_check("cuda" if torch.cuda.is_available() else "cpu")
    except Exception as err:  # noqa: BLE001 - the other checks' results still get written
        act = {"ok": False, "error": f"{type(err).__name__}: {err}"}
    result = {"task": args.task, "overrides": args.overrides, "num_envs": args.num_envs, "steps": args.steps, "graphs": a[3],
              "first_step_obs_max_abs_diff": first_obs_diff, "obs_max_abs_diff": obs_diff,
              "reward_max_abs_diff": rew_diff, "done_mismatches": done_diff,
              "eager_vs_eager_obs_max_abs_diff": eager_drift,
              "forced_reset_graph": a[4], "forced_reset_eager": b[4],
              "graphed_update": update, "graphed_distillation": distillation, "graphed_act": act,
              "ok": bool(a[3]) and first_obs_diff < args.tol and rew_diff < 1.0
              and bool(a[4].get("ok")) and bool(b[4].get("ok")) and update["ok"] and distillation["ok"]}
    with open(args.out, "w") as f:
        json.dump(result, f, indent=2)
    print(json.dumps(result, indent=2))
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
