"""Step times, step lengths and left/right asymmetry of policies on one evaluation course type.

    python scripts/gait_stats.py baseline=policies/g1_stones_baseline/model_2469.pt \
        proposed=policies/g1_stones_student_finetuned/model_5981.pt \
        --terrain flat --difficulty 1.0 --num-envs 16 --seconds 15 --json gait.json

Builds the evaluation env of ``robot-rl evaluate`` for each policy (no noise, no pushes, fixed
difficulty, 0.6 m/s), rolls its mean action and records the sole contacts and midsole x of every
world until its first termination; then ``robot_rl.tools.gait`` turns them into steps (a touchdown
after ``--min-air-s`` off the ground) and per-world left/right means. The paper says its end-to-end
baseline ends in an asymmetric period-2 gait; this measures whether robot_rl's does.
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def rollout_contacts(checkpoint: str, terrain: str, difficulty: float, num_envs: int, seconds: float,
                     device: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Sole contacts ``[T, N, 2]``, midsole x ``[T, N, 2]`` [m], alive ``[T, N]`` and the control dt [s]."""
    from robot_rl.tools.loading import diagnostic_env, load_policy, mean_action_steps

    loaded = load_policy(checkpoint, device)
    env = diagnostic_env(loaded, num_envs, terrain, difficulty, seconds + 1.0, device)
    steps = round(seconds / env.step_dt)
    contact = np.zeros((steps, num_envs, 2), dtype=bool)
    foot_x = np.zeros((steps, num_envs, 2))
    alive_log = np.zeros((steps, num_envs), dtype=bool)
    for k, alive in mean_action_steps(loaded, env, steps):
        contact[k] = env.robot.contact_flags()[:, :2].cpu().numpy()
        foot_x[k] = env.robot.foot_pos_w[:, :, 0].cpu().numpy()
        alive_log[k] = alive.numpy()
    return contact, foot_x, alive_log, env.step_dt


def main(argv=None) -> int:
    from robot_rl.tools.gait import add_rollout_arguments, parse_rollout_arguments, summarise, touchdowns, world_gaits
    from robot_rl.utils.files import atomic_write_text

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_rollout_arguments(p, terrain="flat", seconds=15.0,
                          policies_help="model_<it>.pt or run folders (unlabelled: the run folder names it)")
    p.add_argument("--min-steps", type=int, default=6, help="worlds with fewer steps are left out of the summary")
    p.add_argument("--json", default=None, help="write the summaries and per-world gaits here")
    a, specs = parse_rollout_arguments(p, argv)
    report = {"settings": {k: v for k, v in vars(a).items() if k not in ("policies", "json")}, "policies": {}}
    header = (f"{'policy':>12} {'worlds':>6} {'steps':>6} {'step s':>7} {'step m':>7} {'repeat/100':>10} "
              f"{'T asym':>7} {'L asym':>7} {'L asym p90':>10} {'asym worlds':>11} {'ended':>5} {'alive s':>7}")
    rows = []
    for label, path in specs:
        contact, foot_x, alive, dt = rollout_contacts(path, a.terrain, a.difficulty, a.num_envs, a.seconds, a.device)
        settle = np.arange(len(alive))[:, None] * dt >= a.settle_s
        events = touchdowns(contact, min_air_steps=max(1, round(a.min_air_s / dt)))
        gaits = world_gaits(events, foot_x, alive & settle, dt)
        s = summarise(gaits, min_steps=a.min_steps)
        ended = int((~alive[-1]).sum()) if len(alive) else 0  # worlds whose episode ended in the rollout
        alive_s = float(alive.sum(axis=0).mean() * dt)  # mean time to the first ending (or the rollout's end) [s]
        report["policies"][label] = {"checkpoint": path, "summary": s.as_dict(), "ended": ended, "alive_s": alive_s,
                                     "worlds": [dict(vars(g), length_asymmetry=g.length_asymmetry,
                                                     time_asymmetry=g.time_asymmetry) for g in gaits]}
        rows.append(f"{label:>12} {s.worlds:6d} {s.steps:6d} {s.step_time_s:7.3f} {s.step_length_m:7.3f} "
                    f"{s.repeats_per_100_steps:10.1f} {s.time_asymmetry_median:7.3f} {s.length_asymmetry_median:7.3f} "
                    f"{s.length_asymmetry_p90:10.3f} {s.asymmetric_worlds:11.2f} {ended:5d} {alive_s:7.2f}")
    print(f"{a.terrain} at d = {a.difficulty}, {a.num_envs} worlds, {a.seconds:g} s, mean action; asymmetry = "
          "|left - right| / mean per world (median, 90th percentile; 'asym worlds': length asymmetry > 0.2); "
          "'ended': worlds whose episode ended, a completed course included")
    print(header)
    print("\n".join(rows))
    if a.json:
        atomic_write_text(a.json, json.dumps(report, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
