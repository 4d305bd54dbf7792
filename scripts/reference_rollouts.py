"""What untrained policies score: the yardstick for the first iterations of a training curve.

    python scripts/reference_rollouts.py --task G1-Stones-Teacher --num-envs 16 --steps 200 --stds 0 0.3 1

For each action noise level (0 = the default pose held by PD, 1 = a fresh PPO policy's std), runs
Gaussian actions and reports the episode length of the finished episodes, what ended them, and the
reward per step and per second. A training run whose "Mean episode length" and "Mean reward" sit at
the std-1 row has not started to learn yet.
"""

from __future__ import annotations

import argparse
import collections
import statistics
import sys

import torch


def rollout(env, std: float, steps: int, seed: int) -> dict:
    gen = torch.Generator(device=env.device).manual_seed(seed)
    env.reset()
    n = env.num_envs
    length = torch.zeros(n, device=env.device)
    ret = torch.zeros(n, device=env.device)
    lengths, returns, reward_sum = [], [], 0.0
    ended_by = collections.Counter()
    for _ in range(steps):
        action = std * torch.randn(n, env.num_actions, generator=gen, device=env.device)
        _, reward, done, _ = env.step(action)
        length += 1
        ret += reward
        reward_sum += float(reward.sum())
        for name, hit in env.termination_manager.values.items():
            ended_by[name] += int(hit.sum())
        finished = done.bool()
        lengths += (length[finished] * env.step_dt).tolist()
        returns += ret[finished].tolist()
        length.masked_fill_(finished, 0.0)
        ret.masked_fill_(finished, 0.0)
    return {
        "std": std,
        "episodes": len(lengths),
        "median_episode_s": statistics.median(lengths) if lengths else float("nan"),
        "mean_return": statistics.fmean(returns) if returns else float("nan"),
        "reward_per_step": reward_sum / (steps * n),
        "ended_by": {k: v for k, v in ended_by.items() if v},
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--task", default="G1-Stones-Teacher")
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--steps", type=int, default=200, help="control steps per noise level")
    p.add_argument("--stds", type=float, nargs="+", default=[0.0, 0.3, 1.0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    import warp as wp

    wp.config.quiet = True
    from robot_rl.envs.tasks import make_gym_env

    env = make_gym_env(args.task, args.num_envs, args.device)
    print(f"{args.task}, {args.num_envs} worlds, {args.steps} steps of {env.step_dt:.3f} s per noise level")
    print("| action std | episodes | median episode [s] | mean return | reward per step | ended by |")
    print("| --- | --- | --- | --- | --- | --- |")
    for std in args.stds:
        r = rollout(env, std, args.steps, args.seed)
        print(f"| {r['std']:g} | {r['episodes']} | {r['median_episode_s']:.2f} | {r['mean_return']:.3f} | "
              f"{r['reward_per_step']:.4f} | {r['ended_by']} |")
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
