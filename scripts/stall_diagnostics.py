"""Where do a checkpoint's evaluation failures happen? The course around each failed world's last stance stone.

    python scripts/stall_diagnostics.py policies/g1_stones_student_finetuned --terrain height --difficulty 0.5 \
        --num-envs 384 --seed 7

Runs the evaluation protocol of ``robot-rl evaluate`` (same env, courses and first-episode rule, so
the same ``--seed`` gives the same endings) and, for every world, keeps the planner state of its
last control step before its first ending: the stance foothold index, the rise from the stance
stone to the next one and to the one after it (table ``footholds_w`` z differences) [m], the
forward gap to the next stone [m] and the step time ``T_s`` [s]. Prints one row per failed world
with its ending cause and, with ``--timeline-s``, its last seconds (pelvis x progress, v_x, stance
index, ``T_s``, phase); then, for comparison, how rise and gap are distributed over every pair of
neighbouring stones of the successful worlds' courses, so one can see whether e.g. ``stalled``
worlds stop in front of the largest step-ups. The timelines keep five floats per world and control
step on the host (~250 MB for 4096 worlds over 60 s), copied every step: a diagnostic, not fast.
"""

from __future__ import annotations

import argparse
import sys

import torch


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint")
    p.add_argument("--terrain", default="height", help="terrain name (robot-rl evaluate --terrains)")
    p.add_argument("--difficulty", type=float, default=0.5)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", default="cpu")
    p.add_argument("--vx", type=float, default=0.6, help="forward command [m/s]")
    p.add_argument("--max-time-s", type=float, default=60.0)
    p.add_argument("--timeline-s", type=float, default=6.0,
                   help="print each failed world's last seconds (0: no timelines)")
    p.add_argument("--timeline-every-s", type=float, default=0.2, help="timeline sampling [s]")
    args = p.parse_args(argv)

    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
    from robot_rl.tools.evaluate import run_first_episodes
    from robot_rl.tools.loading import evaluation_env_cfg, load_policy, parse_terrain

    loaded = load_policy(args.checkpoint, args.device)
    cfg = evaluation_env_cfg(loaded.run_cfg.env, args.num_envs, parse_terrain(args.terrain), args.difficulty,
                             lin_vel_x=args.vx, max_time_s=args.max_time_s, randomization=True, seed=args.seed)
    env = ManagerBasedRLEnv(cfg, device=args.device)
    if env.reference is None:
        env.close()
        raise SystemExit(f"{args.checkpoint}: its task has no planner; nothing to read the stance stone from")
    num_stones = cfg.terrain.num_stones
    n = env.num_envs
    footholds = env.terrain.table.footholds_w.clone().cpu()  # [N, M, 3]: the courses stay until a reset
    history: list[torch.Tensor] = []  # per control step [N, 5]: x [m], v_x [m/s], stance index, T_s [s], phase

    def before_step(env, finished):
        pl = env.reference.planner
        history.append(torch.stack([env.robot.root_pos_w[:, 0] - env.terrain.table.spawn_pos_w[:, 0],
                                    env.robot.root_lin_vel_w[:, 0], pl.stance_index.float(), pl.output.T_s,
                                    pl.output.phase], dim=-1).cpu())

    try:
        out = run_first_episodes(env, loaded.policy, track_env=None, before_step=before_step)
    finally:
        env.close()

    # history[k] is the state before control step k + 1; a world that ended at step e (1-based, its
    # episode_s = e * dt) was last seen in history[e - 1]
    hist = torch.stack(history, dim=1)  # [N, steps, 5]
    last_k = (out["episode_s"] / env.step_dt).round().long() - 1  # [N]
    rows = torch.arange(n)
    last = hist[rows, last_k]  # [N, 5]
    kept = {"x": last[:, 0], "stance_index": last[:, 2].long(), "T_s": last[:, 3], "t": last_k * env.step_dt}

    m = footholds.shape[1]
    z, x = footholds[..., 2], footholds[..., 0]
    i = kept["stance_index"].clamp(max=m - 3)
    rise1 = z[rows, i + 1] - z[rows, i]
    rise2 = z[rows, i + 2] - z[rows, i + 1]
    gap1 = x[rows, i + 1] - x[rows, i]
    outcome = out["outcome"]
    causes = sorted(set(outcome))
    print(f"{args.checkpoint}: {args.terrain} d={args.difficulty}, {n} worlds, seed {args.seed}: "
          + ", ".join(f"{c} {outcome.count(c)}" for c in causes))
    print(f"{'world':>5} {'ending':>20} {'t [s]':>6} {'x [m]':>6} {'stance':>6} {'rise1':>6} {'rise2':>6} "
          f"{'gap1':>6} {'T_s':>5}")
    for w in range(n):
        if out["success"][w]:
            continue
        print(f"{w:5d} {outcome[w]:>20} {kept['t'][w]:6.1f} {kept['x'][w]:6.2f} {int(kept['stance_index'][w]):6d} "
              f"{rise1[w]:+6.3f} {rise2[w]:+6.3f} {gap1[w]:6.3f} {kept['T_s'][w]:5.3f}")
    if args.timeline_s > 0:
        every = max(1, round(args.timeline_every_s / env.step_dt))
        for w in range(n):
            if out["success"][w]:
                continue
            end = int(last_k[w])
            start = max(0, end - round(args.timeline_s / env.step_dt))
            print(f"world {w} ({outcome[w]}), every {args.timeline_every_s} s: t x v_x stance T_s phase")
            for k in range(start, end + 1, every):
                xw, vw, iw, tw, sw = hist[w, k].tolist()
                print(f"    {k * env.step_dt:5.1f} {xw:6.2f} {vw:+5.2f} {int(iw):3d} {tw:5.3f} {sw:4.2f}")
    ok = out["success"]
    if ok.any():
        # neighbouring stones of the successful worlds' courses: footholds 1 .. num_stones (0 is the
        # spawn spot, the ones after the last stone lie on the end platform)
        dz = (z[ok, 2:num_stones + 1] - z[ok, 1:num_stones]).flatten()
        dx = (x[ok, 2:num_stones + 1] - x[ok, 1:num_stones]).flatten()
        q = torch.tensor([0.05, 0.5, 0.95, 1.0])
        print("successful courses, neighbouring stones: rise quantiles (5/50/95/100 %) "
              + " ".join(f"{v:+.3f}" for v in torch.quantile(dz, q).tolist())
              + ", |rise| " + " ".join(f"{v:.3f}" for v in torch.quantile(dz.abs(), q).tolist())
              + ", gap " + " ".join(f"{v:.3f}" for v in torch.quantile(dx, q).tolist()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
