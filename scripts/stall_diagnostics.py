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
worlds stop in front of the largest step-ups. The timelines keep six floats per world and control
step on the host (~250 MB for 4096 worlds over 60 s), copied every step: a diagnostic, not fast.

The last tables are the failure hazard by rise and by gap: every stone a world stood on (its
stance index at some control step before its ending) is one visit, and a visit fails when the
world's first episode ended there. Visits and failures are counted per bin of the rise and of the
gap to the next stone, with a Wilson 95 % interval of the failure rate, and in the cross table of
the two; the last stone and the end platform are left out (their next foothold is at the same
height). That conditions on what the robots met, where the quantiles above
only describe the courses. ``--json PATH`` writes every visit (rise, gap, stone, failed) so that runs
with other seeds can be pooled without simulating again:

    python scripts/stall_diagnostics.py --pool seed7.json seed8.json ...

Riser contacts: every control step also records whether a robot geom other than the torso touches
the terrain with a contact normal more than 60 degrees from vertical (a toe or shin against a
stone's side or edge, not a sole on its top). The failure rows count such steps over the last 4 s,
the timelines per line, and a last table gives their mean per stone visit for step-ups at short
spacing against the rest and for failed visits against the rest.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import torch

RISE_BIN_EDGES = (-0.06, -0.03, 0.0, 0.03, 0.06, 0.10)
"""Inner edges of the rise bins of the hazard tables [m]; the outer bins are open."""
RISER_WINDOW_S = 4.0
"""The failure rows count riser-contact steps over this many seconds before the ending (the stall test's window) [s]."""
GAP_BIN_EDGES = (0.35, 0.40, 0.45)
"""Inner edges of the gap (stone centre spacing) bins [m]; the courses' spacing is U(0.3, 0.3 + 0.4 d)."""


def wilson_interval(failures: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial rate (95 % for ``z = 1.96``); (0, 1) for no trials."""
    if trials == 0:
        return 0.0, 1.0
    p = failures / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return max(0.0, centre - half), min(1.0, centre + half)


def stone_visits(stance_hist: torch.Tensor, last_k: torch.Tensor, success: torch.Tensor,
                 footholds: torch.Tensor, riser_hist: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """Every (world, stone) a world stood on before its first ending, with the course around it.

    ``stance_hist [N, steps]`` stance foothold index before each control step, ``last_k [N]`` the
    world's last step before its ending, ``success [N]`` bool, ``footholds [N, M, 3]`` the courses
    (world frame, m). Returns flat tensors over the visits: ``world``, ``stone``, ``rise`` (z of the
    next foothold minus this one's, m), ``gap`` (their x difference, m) and ``failed`` (the world's
    episode ended on this stone, not a success). Stones whose next foothold lies beyond the table
    (the last one) are left out. With ``riser_hist [N, steps]`` (bool, see :func:`riser_contact`)
    also ``riser_steps``: the control steps of the visit (up to the ending) with such a contact.
    """
    n, steps = stance_hist.shape
    m = footholds.shape[1]
    k = torch.arange(steps).unsqueeze(0)
    rows = torch.arange(n)
    final = stance_hist[rows, last_k].long()  # [N] stance index at the last step
    # steps after a world's ending repeat its last stance, so they add no visit
    seen = torch.where(k <= last_k.unsqueeze(1), stance_hist.long(), final.unsqueeze(1)).clamp(0, m - 1)
    visited = torch.zeros(n, m, dtype=torch.bool).scatter_(1, seen, True)
    failed = torch.zeros(n, m, dtype=torch.bool)
    failed[rows[~success], final[~success]] = True
    visited[:, m - 1] = False
    w, i = visited.nonzero(as_tuple=True)
    z, x = footholds[..., 2], footholds[..., 0]
    out = {"world": w, "stone": i, "rise": z[w, i + 1] - z[w, i], "gap": x[w, i + 1] - x[w, i],
           "failed": failed[w, i]}
    if riser_hist is not None:
        counted = (riser_hist & (k <= last_k.unsqueeze(1))).long()
        per_stone = torch.zeros(n, m, dtype=torch.long).scatter_add_(1, seen, counted)
        out["riser_steps"] = per_stone[w, i]
    return out


def riser_contact(env) -> torch.Tensor:
    """Which worlds have a robot-terrain contact (not the torso) whose normal is more horizontal than
    60 degrees from vertical (``|n_z| < 0.5``): a foot or shin pushing on a stone's side or edge
    rather than standing on its top. ``[num_envs]`` bool (``Robot.side_contact_flags``)."""
    flags = env.robot.side_contact_flags(0.5)  # [N, 4]: left sole, right sole, torso, other
    return flags[:, [0, 1, 3]].any(dim=-1)


def _bin_names(edges: tuple[float, ...], fmt: str) -> list[str]:
    """Labels of the bins that ``torch.bucketize(v, edges, right=True)`` numbers 0 .. len(edges)."""
    inner = [f"{lo:{fmt}}..{hi:{fmt}}" for lo, hi in zip(edges[:-1], edges[1:])]
    return [f"< {edges[0]:{fmt}}"] + inner + [f">= {edges[-1]:{fmt}}"]


def before_last_stone(visits: dict[str, torch.Tensor], num_stones: int) -> dict[str, torch.Tensor]:
    """The visits of footholds ``0 .. num_stones - 1``, whose next foothold is a stone; those on the
    last stone and the end platform (rise 0 by construction) would fill the bins around 0 with safe
    visits."""
    keep = visits["stone"] < num_stones
    return {key: val[keep] for key, val in visits.items()}


def print_hazard(visits: dict[str, torch.Tensor], num_stones: int, title: str) -> None:
    """Failure rate per stone visit by rise and by gap to the next stone (Wilson 95 % intervals), and
    failures / visits in their cross table, over :func:`before_last_stone`'s visits; the failures
    left out are counted in a line of their own.
    """
    kept = before_last_stone(visits, num_stones)
    failed = kept["failed"]
    print(f"{title}: failures on the last stone or the end platform (left out below): "
          f"{int(visits['failed'].sum()) - int(failed.sum())}")
    bins = {}
    for key, edges, fmt in (("rise", RISE_BIN_EDGES, "+.2f"), ("gap", GAP_BIN_EDGES, ".2f")):
        values = kept[key]
        bins[key] = torch.bucketize(values, torch.tensor(edges, dtype=values.dtype), right=True)
        names = _bin_names(edges, fmt)
        print(f"{title}: failure hazard per stone visit by {key} to the next stone [m]")
        print(f"{key:>13} {'visits':>7} {'failed':>6} {'per 1000':>8} {'95 % interval':>15}")
        for j, name in enumerate(names):
            sel = bins[key] == j
            trials, fails = int(sel.sum()), int(failed[sel].sum())
            lo, hi = wilson_interval(fails, trials)
            rate = f"{1000 * fails / trials:8.2f}" if trials else f"{'-':>8}"
            print(f"{name:>13} {trials:7d} {fails:6d} {rate}   {1000 * lo:5.2f}..{1000 * hi:6.2f}")
        print(f"{'all':>13} {int(failed.numel()):7d} {int(failed.sum()):6d}")
    gap_names = _bin_names(GAP_BIN_EDGES, ".2f")
    print(f"{title}: failed / visits, rise (rows) by gap (columns) [m]")
    print(f"{'':>13} " + " ".join(f"{g:>12}" for g in gap_names))
    for j, name in enumerate(_bin_names(RISE_BIN_EDGES, "+.2f")):
        cells = []
        for k in range(len(gap_names)):
            sel = (bins["rise"] == j) & (bins["gap"] == k)
            cells.append(f"{int(failed[sel].sum())}/{int(sel.sum())}")
        print(f"{name:>13} " + " ".join(f"{c:>12}" for c in cells))


def print_riser_contacts(visits: dict[str, torch.Tensor], num_stones: int, title: str) -> None:
    """Riser-contact steps per stone visit (see :func:`riser_contact`; :func:`before_last_stone`'s
    visits): step-ups at short spacing (rise >= 0.03 m, gap < 0.40 m) against the other visits, and
    visits that failed against the rest."""
    if "riser_steps" not in visits:
        return
    kept = before_last_stone(visits, num_stones)
    steps, failed = kept["riser_steps"].double(), kept["failed"]
    short_up = (kept["rise"] >= 0.03) & (kept["gap"] < 0.40)
    print(f"{title}: riser-contact control steps per stone visit (mean; share of visits with any)")
    for name, sel in (("step up >= 0.03 m, gap < 0.40 m", short_up), ("other visits", ~short_up),
                      ("visits that failed", failed), ("visits that did not", ~failed)):
        if bool(sel.any()):
            print(f"{name:>34}: {int(sel.sum()):6d} visits, {float(steps[sel].mean()):6.2f} steps, "
                  f"{float((steps[sel] > 0).double().mean()):5.3f} with any")


def pool(paths: list[str]) -> int:
    """Print the hazard tables of the visits of several ``--json`` files (e.g. one per seed)."""
    parts: dict[str, list[torch.Tensor]] = {"rise": [], "gap": [], "stone": [], "failed": []}
    seeds, num_stones, risers = [], set(), []
    for path in paths:
        data = json.loads(Path(path).read_text())
        for key, dtype in (("rise", torch.float64), ("gap", torch.float64), ("stone", torch.long),
                           ("failed", torch.bool)):
            parts[key].append(torch.tensor(data["visits"][key], dtype=dtype))
        num_stones.add(data["num_stones"])
        if "riser_steps" in data["visits"]:  # (files written before the riser count lack it)
            risers.append(torch.tensor(data["visits"]["riser_steps"], dtype=torch.long))
        changes = " ".join(data.get("overrides", []))
        seeds.append(f"{data['checkpoint']} {data['terrain']} d={data['difficulty']} seed {data['seed']} "
                     f"{changes + ' ' if changes else ''}({data['num_envs']} worlds, {data['num_failed']} failed)")
    print("\n".join(seeds))
    if len(num_stones) != 1:
        raise SystemExit(f"--pool: the files' courses have different stone counts {sorted(num_stones)}")
    pooled = {key: torch.cat(val) for key, val in parts.items()}
    if len(risers) == len(paths):
        pooled["riser_steps"] = torch.cat(risers)
    stones = num_stones.pop()
    print_hazard(pooled, stones, f"{len(paths)} runs pooled")
    print_riser_contacts(pooled, stones, f"{len(paths)} runs pooled")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint", nargs="?", help="a model_<it>.pt or a run folder (not with --pool)")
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
    p.add_argument("--override", nargs="*", default=[], metavar="KEY=VALUE",
                   help="changes to the checkpoint's config.yaml, e.g. env.terrain.spacing_range=0.1")
    p.add_argument("--json", default=None, help="write the run's stone visits here (for --pool)")
    p.add_argument("--pool", nargs="+", default=None, metavar="JSON",
                   help="no simulation: print the hazard table of these --json files together")
    args = p.parse_args(argv)
    if args.pool:
        if args.checkpoint:
            p.error("--pool reads --json files; leave the checkpoint out")
        return pool(args.pool)
    if not args.checkpoint:
        p.error("a checkpoint is needed (or --pool with --json files)")

    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
    from robot_rl.tools.evaluate import run_first_episodes
    from robot_rl.tools.loading import evaluation_env_cfg, load_policy, parse_terrain

    loaded = load_policy(args.checkpoint, args.device, overrides=args.override)
    cfg = evaluation_env_cfg(loaded.run_cfg.env, args.num_envs, parse_terrain(args.terrain), args.difficulty,
                             lin_vel_x=args.vx, max_time_s=args.max_time_s, randomization=True, seed=args.seed)
    env = ManagerBasedRLEnv(cfg, device=args.device)
    if env.reference is None:
        env.close()
        raise SystemExit(f"{args.checkpoint}: its task has no planner; nothing to read the stance stone from")
    num_stones = cfg.terrain.num_stones
    n = env.num_envs
    footholds = env.terrain.table.footholds_w.clone().cpu()  # [N, M, 3]: the courses stay until a reset
    history: list[torch.Tensor] = []  # per control step [N, 6]: x [m], v_x [m/s], stance index, T_s [s], phase,
    # riser contact (0/1)

    def before_step(env, finished):
        pl = env.reference.planner
        history.append(torch.stack([env.robot.root_pos_w[:, 0] - env.terrain.table.spawn_pos_w[:, 0],
                                    env.robot.root_lin_vel_w[:, 0], pl.stance_index.float(), pl.output.T_s,
                                    pl.output.phase, riser_contact(env).float()], dim=-1).cpu())

    try:
        out = run_first_episodes(env, loaded.policy, track_env=None, before_step=before_step)
    finally:
        env.close()

    # history[k] is the state before control step k + 1; a world that ended at step e (1-based, its
    # episode_s = e * dt) was last seen in history[e - 1]
    hist = torch.stack(history, dim=1)  # [N, steps, 6]
    last_k = (out["episode_s"] / env.step_dt).round().long() - 1  # [N]
    rows = torch.arange(n)
    last = hist[rows, last_k]  # [N, 6]
    # riser-contact steps in each world's last RISER_WINDOW_S before its ending
    window = round(RISER_WINDOW_S / env.step_dt)
    k_all = torch.arange(hist.shape[1]).unsqueeze(0)
    in_window = (k_all <= last_k.unsqueeze(1)) & (k_all > (last_k - window).unsqueeze(1))
    riser_recent = (hist[..., 5] * in_window).sum(dim=1).long()
    kept = {"x": last[:, 0], "stance_index": last[:, 2].long(), "T_s": last[:, 3], "t": last_k * env.step_dt}

    m = footholds.shape[1]
    z, x = footholds[..., 2], footholds[..., 0]
    i = kept["stance_index"].clamp(max=m - 3)
    rise1 = z[rows, i + 1] - z[rows, i]
    rise2 = z[rows, i + 2] - z[rows, i + 1]
    gap1 = x[rows, i + 1] - x[rows, i]
    outcome = out["outcome"]
    causes = sorted(set(outcome))
    changes = "".join(f", {o}" for o in args.override)
    print(f"{args.checkpoint}: {args.terrain} d={args.difficulty}{changes}, {n} worlds, seed {args.seed}: "
          + ", ".join(f"{c} {outcome.count(c)}" for c in causes))
    print(f"{'world':>5} {'ending':>20} {'t [s]':>6} {'x [m]':>6} {'stance':>6} {'rise1':>6} {'rise2':>6} "
          f"{'gap1':>6} {'T_s':>5} {'riser':>5}")
    for w in range(n):
        if out["success"][w]:
            continue
        print(f"{w:5d} {outcome[w]:>20} {kept['t'][w]:6.1f} {kept['x'][w]:6.2f} {int(kept['stance_index'][w]):6d} "
              f"{rise1[w]:+6.3f} {rise2[w]:+6.3f} {gap1[w]:6.3f} {kept['T_s'][w]:5.3f} {int(riser_recent[w]):5d}")
    if args.timeline_s > 0:
        every = max(1, round(args.timeline_every_s / env.step_dt))
        for w in range(n):
            if out["success"][w]:
                continue
            end = int(last_k[w])
            start = max(0, end - round(args.timeline_s / env.step_dt))
            print(f"world {w} ({outcome[w]}), every {args.timeline_every_s} s: t x v_x stance T_s phase riser")
            for k in range(start, end + 1, every):
                xw, vw, iw, tw, sw, _ = hist[w, k].tolist()
                risers = int(hist[w, max(0, k - every + 1):k + 1, 5].sum())  # steps since the previous line
                print(f"    {k * env.step_dt:5.1f} {xw:6.2f} {vw:+5.2f} {int(iw):3d} {tw:5.3f} {sw:4.2f} {risers:3d}")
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
    visits = stone_visits(hist[..., 2], last_k, ok, footholds, riser_hist=hist[..., 5] > 0)
    print_hazard(visits, num_stones, f"seed {args.seed}")
    print_riser_contacts(visits, num_stones, f"seed {args.seed}")
    if args.json:
        record = {"checkpoint": str(args.checkpoint), "terrain": args.terrain, "difficulty": args.difficulty,
                  "seed": args.seed, "overrides": list(args.override), "num_envs": n, "num_stones": num_stones, "num_failed": int((~ok).sum()),
                  # unrounded: --pool must put every visit into the bin this run did
                  "visits": {key: val.tolist() for key, val in visits.items()}}
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(args.json).with_suffix(".tmp")
        tmp.write_text(json.dumps(record))
        tmp.replace(args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
