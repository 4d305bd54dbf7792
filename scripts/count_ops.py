"""Torch operations (>= GPU kernels) per env-step section, on any device: where launches would go.

    python scripts/count_ops.py --task G1-Stones-Teacher --num-envs 4 --top 15

Prints each section's total, its busiest source lines and any op that would keep it out of a CUDA
graph (a host copy or sync). On the GPU each operation costs a few
microseconds even inside a CUDA graph, so this ranks launch overhead without a GPU; use
scripts/profile_step.py on the GPU for time.
"""

from __future__ import annotations

import argparse
import sys

import torch


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--task", default="G1-Stones-Teacher")
    p.add_argument("--num-envs", type=int, default=4)
    p.add_argument("--top", type=int, default=15, help="source lines shown per section")
    p.add_argument("--device", default="cpu")
    args = p.parse_args(argv)
    import warp as wp

    wp.config.quiet = True
    from robot_rl.envs.tasks import make_gym_env
    from robot_rl.utils.op_count import capture_breakers, count_ops, step_sections

    env = make_gym_env(args.task, args.num_envs, args.device, capture_graphs=False, masked_resets=True)
    env.reset()
    for _ in range(3):
        env.step(torch.rand(args.num_envs, env.num_actions, device=env.device) * 2 - 1)
    for name, fn in step_sections(env).items():
        ops = count_ops(fn, by_source_line=True)
        print(f"== {name}: {sum(ops.values())} ops")
        for where, n in ops.most_common(args.top):
            print(f"   {n:5d}  {where}")
        for where, n in capture_breakers(fn).items():  # would keep this section out of a CUDA graph
            print(f"   !! {n} host copy/sync at {where}")
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
