"""Reward terms per second over the planner's steps, split into short and long steps.

    python scripts/reward_by_step.py policies/g1_stones_student_finetuned/model_5981.pt \
        --terrain flat --difficulty 1.0 --num-envs 8 --seconds 12 [env.reference.stance_index_rule=advance]

Rolls the policy's mean action in the evaluation env (no noise, no pushes, fixed difficulty,
0.6 m/s) and sums each reward term (weighted, as the reward manager pays it) over every planner
step, from one foot switch to the next, before the world's first termination and after
``--settle-s``. A step counts as short when the feet end it less than ``--short-m`` apart along x
(the step that brings the second foot onto the same stone in a step-to gait). Prints the mean of
each term per second over the short and the long steps (docs/training.md, "Gait").
"""

from __future__ import annotations

import argparse

import numpy as np
import torch


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint", help="model_<it>.pt or a run folder of a task with the planner")
    p.add_argument("--terrain", default="flat")
    p.add_argument("--difficulty", type=float, default=1.0)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--seconds", type=float, default=12.0)
    p.add_argument("--settle-s", type=float, default=1.0, help="steps ending before this are not counted [s]")
    p.add_argument("--short-m", type=float, default=0.2, help="feet closer than this along x end a short step [m]")
    p.add_argument("--device", default="cpu")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                   help="changes to the run's config, e.g. env.reference.stance_index_rule=advance")
    a = p.parse_intermixed_args(argv)

    from robot_rl.envs.vecenv import RslRlVecEnv
    from robot_rl.tools.loading import diagnostic_env, load_policy

    loaded = load_policy(a.checkpoint, a.device, overrides=a.overrides)
    env = diagnostic_env(loaded, a.num_envs, a.terrain, a.difficulty, a.seconds + 1.0, a.device)
    if env.reference is None:
        p.error(f"{loaded.run_cfg.task} has no planner: no steps to split by")
    vec, rm = RslRlVecEnv(env), env.reward_manager
    names = [t.name for t, _ in rm.terms]
    n = a.num_envs
    alive = torch.ones(n, dtype=torch.bool, device=env.device)
    step_sum = torch.zeros(n, len(names), device=env.device)  # this planner step's terms so far
    step_len = torch.zeros(n, device=env.device)  # its control steps so far
    per_s, feet_gap = [], []  # per control step with finished steps: terms per second [k, len(names)], feet x gap [k] m
    prev = torch.stack([rm.episode_sums[k] for k in names], -1).clone()
    obs = vec.get_observations()
    try:
        with torch.inference_mode():
            for k in range(round(a.seconds / env.step_dt)):
                obs, _, dones, _ = vec.step(loaded.policy(obs))
                ended = dones.bool()
                sums = torch.stack([rm.episode_sums[name] for name in names], -1)
                paid = sums - prev  # this control step's weighted terms x dt
                prev = sums.clone()
                # a foot switch closes the step that came before it (the planner output of this step)
                closed = env.reference.planner.output.foot_switch & alive & ~ended & (step_len > 0)
                if k * env.step_dt >= a.settle_s and bool(closed.any()):
                    feet_x = env.robot.foot_pos_w[:, :, 0]
                    gap = (feet_x[:, 0] - feet_x[:, 1]).abs()
                    dur = step_len * env.step_dt
                    per_s.append((step_sum[closed] / dur[closed, None]).cpu().numpy())
                    feet_gap.append(gap[closed].cpu().numpy())
                restart = env.reference.planner.output.foot_switch | ended
                step_sum = torch.where(restart[:, None], 0.0, step_sum) + torch.where(ended[:, None], 0.0, paid)
                step_len = torch.where(restart, 0.0, step_len) + 1.0
                alive &= ~ended
    finally:
        env.close()
    if not per_s:
        print("no planner steps were completed: nothing to report")
        return 1
    terms, gap = np.concatenate(per_s), np.concatenate(feet_gap)
    short = gap < a.short_m
    print(f"{a.terrain} at d = {a.difficulty}: {len(gap)} steps, {int(short.sum())} short "
          f"(feet < {a.short_m} m apart after it); terms per second, as paid")
    print(f"{'term':>22} {'short steps':>12} {'long steps':>12}")
    for j, name in enumerate(names + ["total"]):
        col = terms.sum(axis=1) if name == "total" else terms[:, j]
        s_mean = col[short].mean() if short.any() else float("nan")
        l_mean = col[~short].mean() if (~short).any() else float("nan")
        print(f"{name:>22} {s_mean:12.3f} {l_mean:12.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
