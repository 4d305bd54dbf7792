"""``robot-rl evaluate``: success rates at fixed terrain difficulty, as the paper's Table I.

    robot-rl evaluate baseline=logs/G1-Stones-Baseline/<run> proposed=logs/G1-Stones-Teacher/<run>/model_16000.pt \
        --num-envs 4096 --out logs/eval/table1

Protocol (numbers page, "Evaluation (Table I)"): for each case (terrain type x difficulty) and each
checkpoint, ``num_envs`` worlds all get a course of that type drawn at exactly that ``d``; each
world runs until its FIRST termination and is masked afterwards (its later episodes are not
counted). A world succeeds when that first ending is the ``course_completed`` time-out (both
midsoles past the success line). No pushes, no observation noise, a constant forward command.
A world still walking at the time limit counts as a failure ('time_limit'). ``--pushes`` keeps the
runs' pushes for a robustness check beside the table; ``robot-rl table1`` takes only evaluations
made on the protocol (``table1.protocol_departures``).

Several ``--seed`` values draw that many sets of courses: each cell then pools the worlds of every
seed (``num_envs`` x seeds), and the per-seed rates are kept beside the pooled one. Every cell
carries its 95 % Wilson score interval: at 4096 worlds a cell near 0.99 is known to about +-0.003,
so a difference of a few worlds between two checkpoints is not a finding.

Outputs in ``--out``: ``table.md`` / ``table.csv`` (rows: Flat (mid), Flat (high), Height-varying
(mid), Height-varying (high), Stairs up/down (mid/high); columns: the labels; the markdown with each
rate's interval and, for several seeds, a per-seed table), ``results.json`` (pooled rates and
intervals, per-seed case results with termination counts, episode times, distances, and the
settings), and ``tracking_<label>_<case>.png`` plots of CoM x and swing-foot x, desired vs actual,
for one world of the first seed, when the task has a planner.
"""

from __future__ import annotations

import argparse
import csv
import gc
import io
import json
import logging
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import torch

from robot_rl.config import ConfigError
from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.envs.vecenv import RslRlVecEnv
from robot_rl.sim import resolve_device
from robot_rl.tools.loading import (
    LoadedPolicy,
    default_num_envs,
    evaluation_env_cfg,
    load_policy,
    parse_labelled,
    parse_terrain,
)
from robot_rl.tools.reference_view import COM_X, SWING_X, reference_signals
from robot_rl.tools.results_file import PROTOCOL
from robot_rl.training.pipeline import manifest_behind_checkpoint, manifest_of, provenance
from robot_rl.utils.files import atomic_write_text

log = logging.getLogger(__name__)

SUCCESS_TERM = "course_completed"
"""The time-out termination term whose firing counts as a success."""

ROW_NAMES = {"flat": "Flat", "height": "Height-varying", "up_stairs": "Stairs up",
             "down_stairs": "Stairs down", "flat_ground": "Flat ground"}
DEFAULT_TERRAINS = ("flat", "height", "up_stairs", "down_stairs")
DEFAULT_DIFFICULTIES = (("mid", 0.5), ("high", 1.0))


@dataclass
class EvalCase:
    """One row of the table: a terrain type at one exact difficulty."""

    terrain: str
    """Terrain name (``loading.TERRAIN_NAMES``)."""
    level: str
    """Name of the difficulty ('mid', 'high')."""
    difficulty: float
    """The exact d in [0, 1]."""

    @property
    def row(self) -> str:
        return f"{ROW_NAMES.get(self.terrain, self.terrain)} ({self.level})"

    @property
    def slug(self) -> str:
        return f"{self.terrain}_{self.level}"


def default_cases(terrains: Sequence[str] = DEFAULT_TERRAINS,
                  difficulties: Sequence[tuple[str, float]] = DEFAULT_DIFFICULTIES) -> list[EvalCase]:
    """Rows in the paper's order: each terrain at each difficulty."""
    for t in terrains:
        parse_terrain(t)
    return [EvalCase(t, name, d) for t in terrains for name, d in difficulties]


@dataclass
class CaseResult:
    """Outcome of one checkpoint on one case."""

    label: str
    """Checkpoint label (table column)."""
    row: str
    """Terrain case (table row)."""
    num_envs: int
    """Worlds evaluated."""
    successes: int
    """Worlds whose first ending was the completed course."""
    success_rate: float
    """successes / num_envs."""
    outcomes: dict[str, int]
    """First-episode endings by cause (termination term names, 'time_limit', 'unhealthy')."""
    mean_episode_s: float
    """Mean duration of the first episodes [s]."""
    mean_distance_m: float
    """Mean forward distance of the first episodes [m]."""
    steps: int
    """Control steps simulated."""
    wall_s: float
    """Wall-clock time of the case [s]."""
    seed: int = 0
    """Env seed that drew the courses."""
    trace: dict[str, list[float]] = field(default_factory=dict, repr=False)
    """Time series of the tracked world (empty without a planner)."""


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial success rate (95 % for ``z = 1.96``).

    Chosen over the normal approximation p +- z sqrt(p (1 - p) / n) because most cells here sit at or
    near 1, where that one collapses to zero width (at n of n successes) or leaves [0, 1]."""
    if n <= 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n > 0, got {successes} of {n}")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    center = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom
    return max(0.0, center - half), min(1.0, center + half)


@dataclass
class PooledResult:
    """One table cell: a checkpoint on one case, the worlds of every seed together."""

    label: str
    """Checkpoint label (table column)."""
    row: str
    """Terrain case (table row)."""
    num_envs: int
    """Worlds evaluated over all seeds."""
    successes: int
    """Worlds whose first ending was the completed course, over all seeds."""
    success_rate: float
    """successes / num_envs."""
    ci95: tuple[float, float]
    """95 % Wilson score interval of the success rate."""
    outcomes: dict[str, int]
    """First-episode endings by cause, summed over the seeds."""
    seeds: list[int]
    """The seeds pooled, in order."""
    seed_rates: list[float]
    """Success rate of each seed, in the order of ``seeds``."""


def pool_results(results: Sequence[CaseResult]) -> list[PooledResult]:
    """Group case results by (label, row), in first-seen order, and pool each group's worlds."""
    groups: dict[tuple[str, str], list[CaseResult]] = {}
    for r in results:
        groups.setdefault((r.label, r.row), []).append(r)
    pooled = []
    for (label, row), rs in groups.items():
        n, k = sum(r.num_envs for r in rs), sum(r.successes for r in rs)
        outcomes: dict[str, int] = {}
        for r in rs:
            for cause, count in r.outcomes.items():
                outcomes[cause] = outcomes.get(cause, 0) + count
        pooled.append(PooledResult(label=label, row=row, num_envs=n, successes=k, success_rate=k / n,
                                   ci95=wilson_interval(k, n), outcomes=dict(sorted(outcomes.items())),
                                   seeds=[r.seed for r in rs], seed_rates=[r.success_rate for r in rs]))
    return pooled


def run_first_episodes(env: ManagerBasedRLEnv, policy: torch.nn.Module, track_env: int | None = 0,
                       max_steps: int | None = None,
                       before_step: Callable[[ManagerBasedRLEnv, torch.Tensor], None] | None = None) -> dict:
    """Step all worlds with ``policy`` until each has ended its first episode.

    ``before_step(env, finished)``, if given, is called before every control step with the [N] bool
    of worlds whose first episode has already ended: a world's state seen there in the call before
    its ending step is its last one (at the ending step the env has already reset it), so a caller
    that keeps ``where(finished, kept, current)`` ends with each world's state just before its ending.

    Returns per-world ``success`` [N] bool, ``outcome`` [N] (list of cause names), ``episode_s`` [N],
    ``distance_m`` [N] (pelvis x progress at the last step before the ending), the number of
    control steps and the tracked world's reference trace (if the env has a planner).
    """
    tm = env.termination_manager
    if SUCCESS_TERM not in tm.values:
        raise ConfigError(f"task has no '{SUCCESS_TERM}' termination term (terms: {sorted(tm.values)}); "
                          "evaluation counts that time-out as a success")
    vec = RslRlVecEnv(env)
    n, dev = env.num_envs, env.device
    # failures first, so a step that both fails and completes reads as the failure (as the env does)
    order = [t.name for t, is_to in tm.terms if not is_to] + [t.name for t, is_to in tm.terms if is_to]
    causes = order + ["time_limit", "unhealthy"]
    max_steps = max_steps or env.max_episode_length + 1

    finished = torch.zeros(n, dtype=torch.bool, device=dev)
    success = torch.zeros_like(finished)
    cause = torch.full((n,), -1, dtype=torch.long, device=dev)
    end_step = torch.zeros(n, dtype=torch.long, device=dev)
    spawn_x = env.terrain.table.spawn_pos_w[:, 0].clone()
    last_x = env.robot.root_pos_w[:, 0].clone()
    track = track_env is not None and reference_signals(env) is not None
    keys = ["com_x_des", "com_x_act", "swing_x_des", "swing_x_act"]
    if track:
        keys += [k for k in ("T_s", "V") if k in reference_signals(env)]
    rows: list[torch.Tensor] = []  # one [len(keys)] device tensor per step: no host sync in the loop

    def record() -> None:
        sig = reference_signals(env)
        values = {"com_x_des": sig["y_des"][track_env, COM_X], "com_x_act": sig["y_act"][track_env, COM_X],
                  "swing_x_des": sig["y_des"][track_env, SWING_X], "swing_x_act": sig["y_act"][track_env, SWING_X]}
        values.update({k: sig[k][track_env] for k in ("T_s", "V") if k in sig})
        rows.append(torch.stack([values[k].float() for k in keys]))

    if track:
        record()
    obs = vec.get_observations()
    steps = 0
    with torch.inference_mode():
        for k in range(1, max_steps + 1):
            if before_step is not None:
                before_step(env, finished)
            actions = policy(obs)
            obs, _, dones, extras = vec.step(actions)
            steps = k
            done = dones.bool()
            new = done & ~finished
            hit = torch.stack([tm.values[name] for name in order], dim=-1)  # [N, T]
            first = torch.where(hit.any(-1), hit.float().argmax(-1), -1)
            timed_out = k >= env.max_episode_length
            first = torch.where((first < 0) & timed_out, len(order), first)
            first = torch.where(first < 0, len(order) + 1, first)
            ok = tm.values[SUCCESS_TERM] & extras["time_outs"].bool()
            cause = torch.where(new, first, cause)
            success |= new & ok
            end_step = torch.where(new, k, end_step)
            finished |= done
            last_x = torch.where(finished, last_x, env.robot.root_pos_w[:, 0])
            if track:
                record()
            if k % 25 == 0 and bool(finished.all()):
                break
    unfinished = ~finished
    cause = torch.where(unfinished, len(order), cause)
    end_step = torch.where(unfinished, steps, end_step)
    trace: dict[str, list[float]] = {}
    if track:
        # the tracked world's first episode: steps 0 .. end - 1 (at its ending step the env already reset it)
        last = int(end_step[track_env]) if bool(finished[track_env]) else steps + 1
        values = torch.stack(rows[:last]).cpu()
        trace["t"] = [i * env.step_dt for i in range(values.shape[0])]
        trace.update({key: values[:, j].tolist() for j, key in enumerate(keys)})
    return {
        "success": success.cpu(),
        "outcome": [causes[i] for i in cause.cpu().tolist()],
        "episode_s": (end_step.float() * env.step_dt).cpu(),
        "distance_m": (last_x - spawn_x).cpu(),
        "steps": steps,
        "trace": trace,
    }


def evaluate_case(loaded: LoadedPolicy, case: EvalCase, num_envs: int, device: str, *,
                  lin_vel_x: float = PROTOCOL["lin_vel_x"], max_time_s: float = PROTOCOL["max_time_s"],
                  randomization: bool = PROTOCOL["randomization"], seed: int = 0,
                  pushes: bool = PROTOCOL["pushes"]) -> CaseResult:
    """Run one checkpoint on one case (a fresh env of the checkpoint's task)."""
    t0 = time.time()
    cfg = evaluation_env_cfg(loaded.run_cfg.env, num_envs, parse_terrain(case.terrain), case.difficulty,
                             lin_vel_x=lin_vel_x, max_time_s=max_time_s, randomization=randomization, seed=seed,
                             pushes=pushes)
    env = ManagerBasedRLEnv(cfg, device=device)
    try:
        out = run_first_episodes(env, loaded.policy)
    finally:
        env.close()
    succ = out["success"]
    outcomes: dict[str, int] = {}
    for c in out["outcome"]:
        outcomes[c] = outcomes.get(c, 0) + 1
    result = CaseResult(
        label=loaded.label, row=case.row, num_envs=num_envs, successes=int(succ.sum()),
        success_rate=float(succ.float().mean()), outcomes=dict(sorted(outcomes.items())),
        mean_episode_s=float(out["episode_s"].mean()), mean_distance_m=float(out["distance_m"].mean()),
        steps=out["steps"], wall_s=time.time() - t0, seed=seed, trace=out["trace"])
    log.info("%s | %s, seed %d: success %.3f (%d/%d), endings %s, %.1f s", loaded.label, case.row, seed,
             result.success_rate, result.successes, num_envs, result.outcomes, result.wall_s)
    del env
    gc.collect()
    if str(device).startswith("cuda"):
        torch.cuda.empty_cache()
    return result


# -- tables and plots ------------------------------------------------------------------------------
def table_rows(pooled: list[PooledResult], rows: list[str], labels: list[str],
               cell: Callable[[PooledResult], str] = lambda c: f"{c.success_rate:.3f}") -> list[list[str]]:
    """One list per row: the row name, then ``cell`` of each label's result ('-' where none)."""
    by = {(c.row, c.label): c for c in pooled}
    return [[row] + [cell(by[(row, lab)]) if (row, lab) in by else "-" for lab in labels] for row in rows]


def _markdown(header: list[str], body: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(["---"] + ["---:"] * (len(header) - 1)) + " |"]
    return lines + ["| " + " | ".join(r) + " |" for r in body]


def write_tables(results: list[CaseResult], pooled: list[PooledResult], rows: list[str], labels: list[str],
                 out_dir: Path, settings: dict, extra_md: Sequence[str] = ()) -> dict[str, Path]:
    """``table.md``, ``table.csv`` and ``results.json`` in ``out_dir``; returns their paths.

    ``pooled`` is ``pool_results(results)``. The tables show the pooled rates (all seeds' worlds of
    a cell together); the markdown adds each cell's 95 % interval and, for several seeds, a table of
    the per-seed rates, then the lines of ``extra_md`` (e.g. ``robot-rl pool --spread``)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    body = table_rows(pooled, rows, labels)
    header = ["Terrain"] + labels
    md = _markdown(header, table_rows(pooled, rows, labels, lambda c: f"{c.success_rate:.3f} "
                                      f"[{c.ci95[0]:.3f}, {c.ci95[1]:.3f}]"))
    n = sorted({c.num_envs for c in pooled})
    seeds = list(dict.fromkeys(r.seed for r in results))  # evaluation order, as in each cell's seed_rates
    pooled_from = f" ({len(seeds)} seeds of courses pooled: {', '.join(map(str, seeds))})" if len(seeds) > 1 else ""
    md.append("")
    pushes = "the run's pushes (its interval events)" if settings.get("pushes") else "no pushes"
    md.append(f"Success rate over {'/'.join(map(str, n))} envs per cell{pooled_from}, each run until its first "
              f"termination; {pushes}, no observation noise, fixed difficulty. In brackets: the 95 % Wilson "
              f"score interval.")
    if settings.get("overrides"):  # what the numbers were measured under (e.g. harder pushes, other stones)
        md.append("Overrides of the runs' configs: " + ", ".join(f"`{o}`" for o in settings["overrides"]) + ".")
    if len(seeds) > 1:
        md += ["", "Per seed (in the order " + ", ".join(map(str, seeds)) + "):", ""]
        md += _markdown(header, table_rows(pooled, rows, labels,
                                           lambda c: " / ".join(f"{r:.3f}" for r in c.seed_rates)))
    md += list(extra_md)
    paths = {"md": out_dir / "table.md", "csv": out_dir / "table.csv", "json": out_dir / "results.json"}
    # each file whole or not at all: a run stopped mid-write (a device call's deadline) keeps the last tables
    atomic_write_text(paths["md"], "\n".join(md) + "\n")
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(header)
    w.writerows(body)
    atomic_write_text(paths["csv"], buf.getvalue())
    payload = {
        "rows": rows,
        "columns": labels,
        "success_rate": {lab: {c.row: c.success_rate for c in pooled if c.label == lab} for lab in labels},
        "ci95": {lab: {c.row: list(c.ci95) for c in pooled if c.label == lab} for lab in labels},
        "pooled": [asdict(c) for c in pooled],
        "details": [{k: v for k, v in asdict(r).items() if k != "trace"} for r in results],
        "settings": settings,
    }
    atomic_write_text(paths["json"], json.dumps(payload, indent=2) + "\n")
    return paths


def plot_tracking(trace: dict[str, list[float]], title: str, path: Path) -> Path | None:
    """CoM x and swing-foot x (stance frame), desired vs actual, over time; None if no trace."""
    if not trace or len(trace.get("t", ())) < 2:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    t = trace["t"]
    for ax, key, name in ((axes[0], "com_x", "CoM x"), (axes[1], "swing_x", "swing foot x")):
        ax.plot(t, trace[f"{key}_des"], "--", color="tab:orange", label="desired")
        ax.plot(t, trace[f"{key}_act"], "-", color="tab:blue", label="actual")
        ax.set_ylabel(f"{name} [m]\n(rel. stance midsole)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    axes[1].set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def evaluate(checkpoints: Sequence[tuple[str, str | Path]], cases: Sequence[EvalCase], out_dir: str | Path,
             num_envs: int | None = None, device: str = "auto", lin_vel_x: float = PROTOCOL["lin_vel_x"],
             max_time_s: float = PROTOCOL["max_time_s"], randomization: bool = PROTOCOL["randomization"],
             seed: int | Sequence[int] = 0, plots: bool = True, overrides: Sequence[str] = (),
             pushes: bool = PROTOCOL["pushes"]) -> dict:
    """Evaluate labelled checkpoints on every case; writes the tables and plots, returns their paths
    and the results (``{"paths": ..., "results": [CaseResult], "pooled": [PooledResult], "plots": [...]}``).

    ``seed``: one env seed, or several: each case then runs once per seed (other courses, the same
    for every checkpoint) and the table pools their worlds. ``pushes`` keeps the runs' interval
    events (``evaluation_env_cfg``); ``robot-rl table1`` refuses such an evaluation.

    The tables are rewritten after every case run, marked ``settings.complete = false`` with the
    runs done so far until the last one, so an evaluation stopped by a deadline (a device call's
    ``timeout``) keeps what it measured; a cell not yet run reads '-' and is absent from
    ``success_rate``."""
    seeds = [seed] if isinstance(seed, int) else [int(s) for s in seed]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ConfigError(f"give one or more distinct seeds, got {list(seeds)}")
    dev = resolve_device(device)
    num_envs = num_envs or default_num_envs(dev)
    out_dir = Path(out_dir)
    labels = [label for label, _ in checkpoints]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"labels must be unique, got {labels}")
    results, plots_written, provenance_of = [], [], {}
    rows = [c.row for c in cases]
    settings = {"num_envs": num_envs, "device": dev, "lin_vel_x": lin_vel_x, "max_time_s": max_time_s,
                "randomization": randomization, "pushes": pushes, "seed": seeds[0], "seeds": seeds,
                "overrides": list(overrides),
                "cases": [asdict(c) for c in cases], "checkpoints": {lab: str(p) for lab, p in checkpoints},
                "plots": plots_written, "evaluated_on": provenance(dev),
                "provenance": provenance_of}  # what trained each column: stages, sessions, cards, commits
    runs_total = len(checkpoints) * len(cases) * len(seeds)
    for label, path in checkpoints:
        loaded = load_policy(path, dev, label=label, overrides=overrides)
        manifest = manifest_of(loaded.checkpoint)
        provenance_of[label] = {"checkpoint": str(loaded.checkpoint), "iteration": loaded.iteration,
                                "pipeline_stages": manifest["stages"] if manifest else None}
        behind = manifest_behind_checkpoint(manifest, loaded.checkpoint, loaded.iteration)
        if behind:
            log.warning("%s: %s", label, behind)
            provenance_of[label]["record_behind"] = behind
        for case in cases:
            for s in seeds:
                res = evaluate_case(loaded, case, num_envs, dev, lin_vel_x=lin_vel_x, max_time_s=max_time_s,
                                    randomization=randomization, seed=s, pushes=pushes)
                results.append(res)
                if plots and s == seeds[0]:
                    p = plot_tracking(res.trace, f"{label}: {case.row}, world 0",
                                      out_dir / f"tracking_{label}_{case.slug}.png")
                    if p is not None:
                        plots_written.append(str(p))
                if len(results) < runs_total:
                    partial = dict(settings, complete=False, runs_done=len(results), runs_total=runs_total)
                    write_tables(results, pool_results(results), rows, labels, out_dir, partial,
                                 extra_md=["", f"Partial: {len(results)} of {runs_total} case runs done "
                                           "('-': not run yet; the evaluation was running or was stopped)."])
        del loaded
    settings.update(complete=True, runs_done=len(results), runs_total=runs_total)
    pooled = pool_results(results)
    paths = write_tables(results, pooled, rows, labels, out_dir, settings)
    return {"paths": paths, "results": results, "pooled": pooled, "plots": plots_written}


# -- command line ----------------------------------------------------------------------------------
def _parse_difficulties(items: Sequence[str]) -> list[tuple[str, float]]:
    out = []
    for item in items:
        name, _, value = item.partition("=")
        if not value:
            raise ConfigError(f"difficulty '{item}' must be name=d, e.g. mid=0.5")
        out.append((name, float(value)))
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="robot-rl evaluate", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", nargs="+", help="[label=]checkpoint: a model_<it>.pt or a run folder")
    p.add_argument("--labels", nargs="+", default=None, help="labels of the checkpoints given without one, in order")
    p.add_argument("--num-envs", type=int, default=None, help="worlds per case (default 4096 on GPU, 8 on CPU)")
    p.add_argument("--device", default="auto", help="auto, cpu or cuda:<i>")
    p.add_argument("--terrains", nargs="+", default=list(DEFAULT_TERRAINS),
                   help=f"terrain rows (default {' '.join(DEFAULT_TERRAINS)})")
    p.add_argument("--difficulties", nargs="+", default=[f"{n}={d}" for n, d in DEFAULT_DIFFICULTIES],
                   help="name=d pairs (default mid=0.5 high=1.0)")
    # Table I's protocol is these defaults (results_file.PROTOCOL, which table1 checks evaluations against)
    p.add_argument("--vx", type=float, default=PROTOCOL["lin_vel_x"], help="forward command [m/s]")
    p.add_argument("--max-time-s", type=float, default=PROTOCOL["max_time_s"],
                   help="time limit of an episode [s] (a failure)")
    p.add_argument("--no-randomization", action="store_true", help="drop the startup randomisation events too")
    p.add_argument("--pushes", action="store_true",
                   help="keep the runs' pushes (interval events, as trained; their interval and size can be "
                        "changed by --override env.events.push...): a robustness check, not Table I's protocol")
    p.add_argument("--seed", type=int, nargs="+", default=[0],
                   help="env seed(s): the same courses for every checkpoint; several seeds pool their worlds")
    p.add_argument("--out", default=None, help="output folder (default logs/eval/<date-time>)")
    p.add_argument("--no-plots", action="store_true", help="skip the tracking plots")
    p.add_argument("--override", nargs="*", default=[], metavar="KEY=VALUE",
                   help="changes to each run's config.yaml, e.g. env.sim.solver_iterations=20")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    specs = [parse_labelled(c) for c in args.checkpoints]
    if args.labels:
        bare = [i for i, c in enumerate(args.checkpoints) if "=" not in c]
        if len(args.labels) != len(bare):
            raise ConfigError(f"{len(args.labels)} labels for {len(bare)} unlabelled checkpoints")
        for i, label in zip(bare, args.labels):
            specs[i] = (label, specs[i][1])
    cases = default_cases(args.terrains, _parse_difficulties(args.difficulties))
    out = args.out or f"logs/eval/{time.strftime('%Y-%m-%d_%H-%M-%S')}"
    res = evaluate(specs, cases, out, num_envs=args.num_envs, device=args.device, lin_vel_x=args.vx,
                   max_time_s=args.max_time_s, randomization=not args.no_randomization, seed=args.seed,
                   plots=not args.no_plots, overrides=args.override, pushes=args.pushes)
    print(res["paths"]["md"].read_text(), end="")
    log.info("wrote %s", ", ".join(str(p) for p in res["paths"].values()))
    return 0
