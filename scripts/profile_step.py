"""Where a GPU env step's time goes: the CUDA kernels of each fixed-shape section, eager.

    python scripts/profile_step.py --task G1-Stones-Teacher --num-envs 4096 --out profile.txt

Runs the task with graphs off, warms up, then profiles ``post_physics``, ``observations`` and a whole
``step`` with torch.profiler (CUDA activity) and writes the top kernels of each by GPU time.
"""

from __future__ import annotations

import argparse
import sys

import torch
from torch.profiler import ProfilerActivity, profile


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--task", default="G1-Stones-Teacher")
    p.add_argument("--num-envs", type=int, default=4096)
    p.add_argument("--iters", type=int, default=5)
    p.add_argument("--out", default="profile.txt")
    p.add_argument("--indexed-resets", action="store_true",
                   help="profile the indexed reset path (default: the env's own, masked on the GPU)")
    args = p.parse_args(argv)
    import warp as wp

    wp.config.quiet = True
    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
    from robot_rl.envs.tasks import task_cfg_factory

    cfg = task_cfg_factory(args.task)()
    cfg.num_envs = args.num_envs
    cfg.capture_graphs = False
    if args.indexed_resets:
        cfg.masked_resets = False
    env = ManagerBasedRLEnv(cfg)
    act = torch.zeros(args.num_envs, env.num_actions, device=env.device)
    for _ in range(5):
        env.step(act.uniform_(-1, 1))
    sections = {"post_physics": env._post_physics, "observations": env._observe,
                "step": lambda: env.step(act.uniform_(-1, 1))}
    lines = []
    for name, fn in sections.items():
        torch.cuda.synchronize()
        with profile(activities=[ProfilerActivity.CUDA, ProfilerActivity.CPU]) as prof:
            for _ in range(args.iters):
                fn()
            torch.cuda.synchronize()
        table = prof.key_averages().table(sort_by="self_cuda_time_total", row_limit=25, max_name_column_width=70)
        lines += [f"===== {name} x{args.iters} at {args.num_envs} envs", table]
    text = "\n".join(lines)
    with open(args.out, "w") as f:
        f.write(text)
    print(text[-11000:])
    return 0


if __name__ == "__main__":
    sys.exit(main())
