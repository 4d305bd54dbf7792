"""Step by step, what the planner asks and what the robot does, on one evaluation course type.

    python scripts/step_trace.py policies/g1_stones_student_finetuned/model_5981.pt \
        --terrain down_stairs --difficulty 1.0 --num-envs 16 --worlds 8 0 --seconds 5

Builds the evaluation env of ``robot-rl evaluate`` (no noise, no pushes, fixed difficulty, a 0.6 m/s
command) and rolls the policy's mean action. Prints, per world, its course (first riser or height
step, first gap) and how its first episode ended (cause, time, stance index, CoM x); then, for the
worlds in ``--worlds``, one line at every step switch and every ``--every`` control steps: stance
index, step time ``T_s``, ``l_des`` / ``h_des`` (next foothold relative to the stance foot [m]),
``u_des`` [m/s], and the desired against the actual CoM x / z and swing-foot x / z (relative to the
stance midsole [m]). The ninth session used it to see that the shipped student freezes, both feet
planted, at the top of deep stairs (docs/training.md).
"""

from __future__ import annotations

import argparse

import torch


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint", help="model_<it>.pt or a run folder")
    p.add_argument("--terrain", default="down_stairs", help="flat, height, up_stairs, down_stairs, ...")
    p.add_argument("--difficulty", type=float, default=1.0)
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--worlds", type=int, nargs="*", default=[0], help="worlds whose steps are printed")
    p.add_argument("--seconds", type=float, default=5.0, help="how long the step lines run")
    p.add_argument("--max-time-s", type=float, default=30.0, help="episode limit of the evaluation env")
    p.add_argument("--every", type=int, default=10, help="also print every this many control steps (0: switches only)")
    p.add_argument("--device", default="cpu")
    a = p.parse_args(argv)

    from robot_rl.envs.vecenv import RslRlVecEnv
    from robot_rl.references.outputs import OUTPUT_NAMES
    from robot_rl.tools.loading import diagnostic_env, load_policy

    bad = [w for w in a.worlds if not 0 <= w < a.num_envs]
    if bad:
        p.error(f"--worlds {bad} outside 0..{a.num_envs - 1}")
    loaded = load_policy(a.checkpoint, a.device)
    env = diagnostic_env(loaded, a.num_envs, a.terrain, a.difficulty, a.max_time_s, a.device)
    if env.reference is None:
        p.error(f"{loaded.run_cfg.task} has no planner: nothing to trace")
    vec, ref = RslRlVecEnv(env), env.reference
    cols = {k: OUTPUT_NAMES.index(k) for k in ("com_x", "com_z", "swing_x", "swing_z")}
    feet = env.terrain.table.footholds_w  # [N, M, 3] world
    first_drop = (feet[:, 0, 2] - feet[:, 1, 2]).tolist()
    first_gap = (feet[:, 1, 0] - feet[:, 0, 0]).tolist()

    alive = torch.ones(a.num_envs, dtype=torch.bool)
    endings: dict[int, str] = {}
    obs = vec.get_observations()
    trace_steps = round(a.seconds / env.step_dt)
    with torch.inference_mode():
        for k in range(1, env.max_episode_length + 2):
            # the state before the step: a world that ends in it is reset inside it (clone: on the
            # CPU .cpu() is the live buffer itself)
            com_x = env.robot.com_pos_w[:, 0].clone().cpu()
            idx_before = ref.planner.output.stance_index.clone().cpu()
            obs, _, dones, _ = vec.step(loaded.policy(obs))
            out = ref.planner.output
            if k <= trace_steps:
                for w in a.worlds:
                    if bool(out.foot_switch[w]) or (a.every and k % a.every == 0):
                        d, y = out.y_des[w], ref.y_act[w]
                        pairs = "  ".join(f"{name} {float(d[c]):+.2f}/{float(y[c]):+.2f}" for name, c in cols.items())
                        print(f"world {w:3d} t {k * env.step_dt:5.2f} s {'switch' if bool(out.foot_switch[w]) else '      '} "
                              f"index {int(out.stance_index[w]):2d}  T_s {float(out.T_s[w]):.2f}  "
                              f"l_des {float(out.l_des[w]):+.2f}  h_des {float(out.h_des[w]):+.2f}  "
                              f"u_des {float(out.u_des[w]):+.2f}  (desired/actual) {pairs}")
            ended = dones.bool().cpu() & alive
            for w in torch.nonzero(ended).flatten().tolist():
                causes = [n for n, v in env.termination_manager.values.items() if bool(v[w])]
                endings[w] = (f"{'+'.join(causes) or 'time limit'} at {k * env.step_dt:.2f} s, stance index "
                              f"{int(idx_before[w])}, CoM x {float(com_x[w]):.2f} m")
            alive &= ~ended
            if not alive.any() and k > trace_steps:
                break
    env.close()
    print(f"\n{a.terrain} at d = {a.difficulty}: first drop = footholds[0].z - footholds[1].z (a riser on "
          "stairs), first gap = their x distance")
    for w in range(a.num_envs):
        print(f"world {w:3d}  first drop {first_drop[w]:+.3f} m  first gap {first_gap[w]:.3f} m  "
              f"{endings.get(w, 'still running')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
