"""Branch a new pipeline from a teacher checkpoint of another (``robot-rl pipeline fork=<ckpt> seed=<n>``).

Why: the fixed-T teachers of the thirty-sixth to forty-first sessions all reached the same plateau
(~0.2-0.35 of their courses completed, iterations ~1000-2300) and then either learned their courses
in a few hundred iterations or came apart (`docs/training.md`). A branch from a checkpoint on that
plateau under a new seed asks what happens after it for the price of the iterations after it, not
of a whole new teacher; a plateau checkpoint is shared by several branches.

The new pipeline is an ordinary one: its teacher stage is a run folder of its own that starts as a
copy of the parent's up to the checkpoint (the run's ``config.yaml``, the checkpoint itself and the
parent's scalars up to its iteration, so that the new run's curves show the whole teacher), and the
stage then resumes from the checkpoint (weights, optimiser state, terrain levels, iteration k + 1)
under the new seed. ``pipeline.json`` says where it came from: ``forked_from`` (the parent's folder
name, seed, checkpoint and iterations), and the parent's session records up to the checkpoint, each
marked ``inherited_from`` (a session cut at the checkpoint keeps its share of the wall time, marked
``wall_s_share``), so a table's provenance still adds up to the teacher's training.
"""

from __future__ import annotations

import json
import logging
import shutil
import time
from pathlib import Path

from robot_rl.config import ConfigError, load_yaml
from robot_rl.training.checkpoints import checkpoint_iteration, resolve_checkpoint
from robot_rl.training.curves import load_scalars

log = logging.getLogger(__name__)

INHERITED_EVENTS = "events.out.tfevents.0.inherited"
"""File of the parent's scalars in the forked run folder; the ``0`` in the writer-time field sorts it
before the fork's own sessions (``curves._session_order``, TensorBoard's name order)."""


def parent_of(checkpoint: str | Path) -> tuple[Path, Path, dict]:
    """The teacher checkpoint, its pipeline folder and that pipeline's manifest; errors say what to give."""
    ckpt = resolve_checkpoint(checkpoint).resolve()
    folder = ckpt.parent.parent.parent
    if ckpt.parent.parent.name != "teacher" or not (folder / "pipeline.json").is_file():
        raise ConfigError(f"fork={checkpoint}: not a teacher checkpoint of a pipeline "
                          "(<pipeline folder>/teacher/<run>/model_<k>.pt beside <pipeline folder>/pipeline.json)")
    if not (ckpt.parent / "config.yaml").is_file():
        raise ConfigError(f"fork={checkpoint}: its run folder {ckpt.parent} has no config.yaml to continue from")
    return ckpt, folder, json.loads((folder / "pipeline.json").read_text())


def checked_fork_variant(checkpoint: str | Path, seed: int | None, variant: str | None) -> str:
    """The planner variant of the fork of ``checkpoint``: the parent's. Refuses a fork without a seed
    or with the parent's (that would be the parent's run again: ``resume`` it), and another variant
    (the stages of one pipeline share their planner; a teacher trained for one is not the other's)."""
    ckpt, folder, parent = parent_of(checkpoint)
    if seed is None:
        raise ConfigError(f"fork={checkpoint} needs seed=<n>: a branch goes on from the checkpoint under a new seed")
    parent_seed = load_yaml(ckpt.parent / "config.yaml").get("seed")
    if seed == parent_seed:
        raise ConfigError(f"fork={checkpoint} with seed={seed}, the parent's own: give another seed, or "
                          f"resume={folder} to train the parent on")
    parent_variant = parent.get("variant") or "proposed"
    if variant is not None and variant != parent_variant:
        raise ConfigError(f"variant={variant} for a fork of a {parent_variant!r} teacher ({folder}): drop variant=")
    return parent_variant


def inherited_sessions(sessions: list[dict], reached: int, parent_name: str) -> list[dict]:
    """The parent's session records up to ``reached`` iterations, marked as inherited (from the
    parent, or from where the parent inherited them).

    A session that trained past the checkpoint is cut at it; its wall time is scaled by the share of
    its iterations that the fork keeps (``wall_s_share``), the best estimate a record of totals allows.
    """
    out = []
    for s in sessions:
        first, last = s["iterations"]
        if first >= reached:
            continue
        # a parent that was itself a fork keeps naming where its own inherited iterations ran
        kept = dict(s, iterations=[first, min(last, reached)], inherited_from=s.get("inherited_from", parent_name))
        if last > reached:
            share = (reached - first) / (last - first)
            kept["wall_s_share"] = round(share, 4)
            if "wall_s" in s:
                kept["wall_s"] = round(float(s["wall_s"]) * share, 1)
        out.append(kept)
    return out


def write_inherited_scalars(src_run: Path, dst_run: Path, last_iteration: int) -> int:
    """Copy the parent run's scalars of iterations <= ``last_iteration`` into ``dst_run``; returns how many.

    Rewritten rather than copied: the parent's events may run past the checkpoint (a fork from an
    earlier checkpoint than its last), and the fork's curves must not show the parent's later
    iterations as its own. Where sessions overlap, the value the run went on from is kept
    (``curves.load_scalars``); the scalars' wall times are not kept.
    """
    from torch.utils.tensorboard import SummaryWriter

    try:
        series = load_scalars(src_run)
    except FileNotFoundError:
        log.warning("fork: %s has no tensorboard events; the fork's curves start at its own iterations", src_run)
        return 0
    tmp = dst_run / ".inherited_events"
    writer = SummaryWriter(log_dir=str(tmp))
    count = 0
    for tag, points in series.items():
        for step, value in points:
            if step <= last_iteration:
                writer.add_scalar(tag, value, step)
                count += 1
    writer.close()
    written = sorted(tmp.glob("events.out.tfevents.*"))
    if len(written) != 1:
        raise RuntimeError(f"fork: expected one events file in {tmp}, found {len(written)}")
    written[0].replace(dst_run / INHERITED_EVENTS)
    shutil.rmtree(tmp)
    return count


def fork_teacher(checkpoint: str | Path, folder: Path, manifest_data: dict, seed: int) -> Path:
    """Start the teacher stage of the new pipeline ``folder`` as a copy of the parent's up to ``checkpoint``.

    Fills ``manifest_data`` (the new pipeline's ``pipeline.json`` content, saved by the caller) with
    the teacher entry and ``forked_from``; returns the new teacher run folder, which the pipeline
    then resumes.
    """
    ckpt, parent_folder, parent = parent_of(checkpoint)
    iteration = checkpoint_iteration(ckpt)
    reached = iteration + 1
    src_run = ckpt.parent
    dst_run = folder / "teacher" / src_run.name
    dst_run.mkdir(parents=True)
    shutil.copy2(src_run / "config.yaml", dst_run / "config.yaml")
    shutil.copy2(ckpt, dst_run / ckpt.name)
    if (src_run / "train.log").is_file():
        shutil.copy2(src_run / "train.log", dst_run / "train_parent.log")
    scalars = write_inherited_scalars(src_run, dst_run, iteration)
    parent_entry = parent.get("stages", {}).get("teacher", {})
    sessions = inherited_sessions(parent_entry.get("sessions") or [], reached, parent_folder.name)
    covered = max((s["iterations"][1] for s in sessions), default=0)
    if covered < reached:  # the parent's record ends before its checkpoint: say so, do not invent a card
        sessions.append({"iterations": [covered, reached], "inherited_from": parent_folder.name,
                         "unrecorded": "in the parent's run folder but not in its pipeline.json"})
    parent_seed = load_yaml(src_run / "config.yaml").get("seed")  # the run's, also where the manifest has none
    manifest_data["forked_from"] = {
        "pipeline": parent_folder.name, "seed": parent_seed, "checkpoint": f"teacher/{src_run.name}/{ckpt.name}",
        "iterations": reached, "at": time.strftime("%Y-%m-%d %H:%M:%S")}
    manifest_data["stages"]["teacher"] = {
        "status": "stopped", "run_dir": str(dst_run), "final_checkpoint": str(dst_run / ckpt.name),
        "iterations": reached, "sessions": sessions, "forked_at": reached}
    log.info("forked %s at iteration %d (seed %s) into %s with seed %d; %d scalars inherited",
             parent_folder.name, iteration, parent_seed, folder.name, seed, scalars)
    return dst_run
