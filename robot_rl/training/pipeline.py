"""The three-stage PLANC pipeline: teacher PPO -> distillation (behaviour cloning) -> student PPO finetune.

Each stage is an ordinary training run (``robot_rl.training.train``) in its own folder under one
pipeline folder; ``pipeline.json`` records for every stage its run folder, the checkpoint it
started from and whether it finished. Running the same pipeline folder again (``resume=<folder>``)
skips finished stages and continues an unfinished one from its last checkpoint, so a killed stage
loses at most ``save_interval`` iterations.

Hand-over between stages, with no hand-edited paths:
    teacher   -> distill : the teacher's last checkpoint is the DistillationRunner's teacher
    distill   -> finetune: the distilled student's weights become the PPO actor; the teacher's
                           critic and action std seed the finetune (``finetune_init.pt``)
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import torch

from robot_rl.config import ConfigError
from robot_rl.sim import resolve_device
from robot_rl.training.checkpoints import checkpoint_iteration, latest_checkpoint, save_ppo_start_state
from robot_rl.training.curves import COURSE_COMPLETED_TAG, recent_mean
from robot_rl.training.fork import checked_fork_variant, fork_teacher
from robot_rl.training.stage_sessions import unrecorded_session
from robot_rl.training.train import TrainCfg, resolve_train_cfg, train
from robot_rl.utils.files import atomic_write_text

log = logging.getLogger(__name__)

STAGES = ("teacher", "distill", "finetune")

VARIANT_OVERRIDES: dict[str, list[str]] = {
    "proposed": [],
    "fixed_T": ["env.reference.fixed_step_time=0.4"],
    "no_momentum": ["env.reference.zero_momentum_shaping=true"],
}
"""Ablations of the paper's Table I as config overrides applied to every stage."""


@dataclass
class PipelineCfg:
    """Which tasks make up the stages, and the overrides common to all of them."""

    variant: Literal["proposed", "fixed_T", "no_momentum"] | None = None
    """Planner variant: the proposed method or one of the two ablations. None: "proposed" for a
    new pipeline, the recorded one for ``resume`` (a different one given there is refused: the
    stages of one pipeline share their planner)."""

    seed: int | None = None
    """Seed of every stage (the train config's ``seed``, which the env's follows; CLI ``seed=1``),
    recorded in the manifest so that a stage started by a later invocation gets it too. None: each
    stage's own default for a new pipeline, the recorded seed for ``resume`` (a different one given
    there is refused: a second seed is a new pipeline). A new pipeline with a seed is named
    ``<date>_<variant>_seed<n>``."""

    root: str = "logs/pipeline"
    """Folder under which a new pipeline folder is created."""

    resume: str | None = None
    """An existing pipeline folder to continue."""

    fork: str | None = None
    """A teacher checkpoint of another pipeline (``<pipeline>/teacher/<run>/model_<k>.pt``, or that
    run folder for its last) to branch a new pipeline from (``robot_rl.training.fork``): its teacher
    stage goes on from the checkpoint under this invocation's ``seed``, which must differ from the
    parent's; the variant is the parent's. The new folder is ``<date>_<variant>_seed<n>_fork`` and
    its ``pipeline.json`` records the parent (``forked_from``) and the parent's sessions up to the
    checkpoint (``inherited_from``)."""

    reopen: str | None = None
    """With ``resume``: a closed stage to train on (CLI ``reopen=distill``). The stage continues
    from its last checkpoint; every later stage started from an earlier result, so its entry is
    moved to the manifest's ``superseded`` list (its run folder stays on disk) and it starts again
    from the reopened stage's new result."""

    teacher_task: str = "G1-Stones-Teacher"
    """Task of stage 1 (teacher PPO)."""
    distill_task: str = "G1-Stones-Distill"
    """Task of stage 2 (distillation)."""
    finetune_task: str = "G1-Stones-Finetune"
    """Task of stage 3 (student finetune)."""

    common: list[str] = field(default_factory=list)
    """Overrides applied to every stage (e.g. ``env.num_envs=4096``, ``device=cuda:0``)."""

    stage_overrides: dict[str, list[str]] = field(default_factory=dict)
    """Per-stage overrides, keyed by 'teacher', 'distill', 'finetune'."""

    stage_budget_s: dict[str, float] = field(default_factory=dict)
    """Wall-clock budget [s] per stage for this invocation (CLI ``teacher.budget_s=600``), its env
    build and first kernel compile included (``TrainCfg.max_time_s``): when it is spent the stage is
    closed at the iteration it reached and the next stage starts from there. A budget <= 0 closes a
    stage that already has a checkpoint as it is (one without runs one iteration). A stage stopped
    by a plain ``max_time_s`` override instead stays open, and the pipeline stops there."""

    stage_min_completion: dict[str, float] = field(default_factory=dict)
    """Course completion a stage must have reached before a budget may close it (CLI
    ``teacher.min_completion=0.8``): the mean share of episode endings that finished their course
    (``Episode_Termination/course_completed``) over the stage's last ``completion_window`` logged
    iterations, each iteration weighted by the episodes that ended in it (``curves.window_mean``:
    right after a resume most iterations see one early failure each). Below it the budget only stops
    the stage: it stays open, the pipeline stops there and the next invocation trains it on. Why: a
    teacher closed too early is cloned as it is (the twelfth session closed an ablation's teacher by
    budget at 1805 iterations and 0.32 completion; its mean action stalled, and so did the student
    distilled from it, while the proposed teacher went from 0.27 to 0.88 between iterations 2300 and
    2350). Stages not named close on their budget unconditionally; ``max_iterations`` always closes
    a stage."""

    completion_window: int = 50
    """Iterations over which ``stage_min_completion`` averages (CLI ``completion_window=50``)."""


class Manifest:
    """``pipeline.json``: per-stage run folder, start checkpoint and status; written atomically."""

    PATH_KEYS = ("run_dir", "final_checkpoint", "start_checkpoint", "from_student", "from_teacher")
    """Entry fields that hold absolute paths inside the pipeline folder."""

    def __init__(self, folder: Path):
        self.path = folder / "pipeline.json"
        self.data = json.loads(self.path.read_text()) if self.path.exists() else {"stages": {}}
        self._reroot(folder)

    def _reroot(self, folder: Path) -> None:
        """Point the recorded paths into ``folder`` when the pipeline was moved since they were written.

        Stage paths are recorded absolute. A pipeline trained in /root/pl on the GPU machine and
        resumed from another folder (a copy unpacked elsewhere, another machine) would otherwise find
        no checkpoint under the old paths and train its open stage again from scratch. A path
        outside ``folder`` that holds the pipeline folder's name is re-rooted under ``folder`` when
        its counterpart there exists, whether or not the old path still exists: a copy resumed on a
        machine that still holds the original (the fifteenth session's warm GPU machine, a second
        work folder) would otherwise train on in the original, and the copy would record
        checkpoints that are not in it.
        """
        folder = folder.resolve()
        moved_from = None
        for entry in [*self.data["stages"].values(), *self.data.get("superseded", [])]:
            for key in self.PATH_KEYS:
                value = entry.get(key)
                if not value or Path(value).resolve().is_relative_to(folder):
                    continue
                parts = Path(value).parts
                if folder.name not in parts:
                    continue
                at = len(parts) - 1 - parts[::-1].index(folder.name)  # the last component so named
                candidate = folder.joinpath(*parts[at + 1:])
                if candidate.exists():
                    entry[key] = str(candidate)
                    moved_from = Path(*parts[:at + 1])
        if moved_from is not None:
            log.info("pipeline moved from %s to %s: its recorded paths now point here", moved_from, folder)

    def stage(self, name: str) -> dict:
        return self.data["stages"].setdefault(name, {"status": "pending"})

    def save(self) -> None:
        atomic_write_text(self.path, json.dumps(self.data, indent=2))


def finetune_init_checkpoint(distill_ckpt: Path, teacher_ckpt: Path, out: Path) -> Path:
    """PPO start state: actor = distilled student (with the teacher's std), critic = the teacher's."""
    student = torch.load(distill_ckpt, map_location="cpu", weights_only=False)["student_state_dict"]
    teacher = torch.load(teacher_ckpt, map_location="cpu", weights_only=False)
    actor = dict(student)
    for key, value in teacher["actor_state_dict"].items():
        if key.startswith("distribution."):
            actor[key] = value.clone()
    return save_ppo_start_state(actor, teacher["critic_state_dict"], out)


def _stage_cfg(cfg: PipelineCfg, stage: str, folder: Path, extra: list[str]) -> TrainCfg:
    task = {"teacher": cfg.teacher_task, "distill": cfg.distill_task, "finetune": cfg.finetune_task}[stage]
    overrides = [f"task={task}", f"log_root={folder}", f"agent.experiment_name={stage}",
                 *VARIANT_OVERRIDES[cfg.variant], *([f"seed={cfg.seed}"] if cfg.seed is not None else []),
                 *cfg.common, *cfg.stage_overrides.get(stage, []), *extra]
    return resolve_train_cfg([], overrides)


def _record_final(entry: dict, run_dir: str | os.PathLike) -> int:
    """Write a stage's run folder, last checkpoint and iterations reached into its manifest entry."""
    final = latest_checkpoint(run_dir)
    reached = checkpoint_iteration(final) + 1
    entry.update(run_dir=str(run_dir), final_checkpoint=str(final), iterations=reached)
    return reached


def _record_unrecorded(entry: dict, stage: str, recorded: int, found: int) -> None:
    """Account for iterations that the stage's run folder holds beyond its manifest (a call killed
    at its time limit; a ``train resume=`` outside the pipeline) with a session of their own, so
    that the sessions' ranges still add up to the stage's iterations."""
    log.warning("stage %s: its run folder holds iterations %d-%d, which no recorded session trained "
                "(an invocation ended without recording them); recorded as an unrecorded session",
                stage, recorded, found - 1)
    entry.setdefault("sessions", []).append(unrecorded_session(recorded, found))


def provenance(device: str) -> dict:
    """Where and from what code a stage ran: the card (or 'cpu') and the commit.

    The commit is the ``ROBOT_RL_COMMIT`` environment variable where it is set (the GPU machine
    gets a copy of the tree whose git state, if any, is not the checkout's: it reported a commit of
    the session before), else ``git rev-parse`` of the checkout robot_rl is imported from, with
    ``+dirty`` for uncommitted changes, else None.
    """
    dev = torch.device(resolve_device(device))
    card = torch.cuda.get_device_name(dev) if dev.type == "cuda" else "cpu"
    repo = Path(__file__).resolve().parents[2]
    commit = os.environ.get("ROBOT_RL_COMMIT")
    if commit:
        return {"device": card, "commit": commit}
    try:
        rev = subprocess.run(["git", "-C", str(repo), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=10)
        if rev.returncode == 0:
            dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
                                   capture_output=True, text=True, timeout=10).stdout.strip()
            commit = rev.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return {"device": card, "commit": commit}


def manifest_of(path: str | os.PathLike) -> dict | None:
    """The ``pipeline.json`` of the pipeline a checkpoint or run folder belongs to (None if none)."""
    for parent in list(Path(path).resolve().parents)[:4]:
        manifest = parent / "pipeline.json"
        if manifest.is_file():
            return json.loads(manifest.read_text())
    return None


def manifest_behind_checkpoint(manifest: dict | None, checkpoint: str | os.PathLike, iteration: int | None) -> str | None:
    """Why the pipeline record beside ``checkpoint`` does not describe it, or None when it does.

    The evaluation's provenance is the ``pipeline.json`` found above the checkpoint. A checkpoint
    written by a later session that recorded itself elsewhere (the fifteenth session: a copy of the
    pipeline trained on in the original's folder) is newer than that record, which would then
    understate its training; the table says so instead of printing the stale iteration count.
    """
    if not manifest or iteration is None:
        return None
    ckpt = Path(checkpoint)
    stage, run = ckpt.parent.parent.name, ckpt.parent.name
    entry = manifest.get("stages", {}).get(stage)
    if not entry or Path(entry.get("run_dir") or "").name != run:
        return None
    recorded = entry.get("iterations")
    if isinstance(recorded, int) and iteration + 1 > recorded:
        return (f"the pipeline record beside it ends the {stage} stage at {recorded} iterations, before this "
                f"checkpoint (iteration {iteration}): its training is not all recorded")
    return None


def reopen_stage(manifest: Manifest, stage: str) -> None:
    """Mark ``stage`` open again and set aside the stages after it (see ``PipelineCfg.reopen``)."""
    if stage not in STAGES:
        raise ConfigError(f"reopen={stage}: not a stage; stages: {', '.join(STAGES)}")
    entry = manifest.stage(stage)
    if not entry.get("run_dir") or latest_checkpoint(entry["run_dir"]) is None:
        raise ConfigError(f"reopen={stage}: the stage has no checkpoint to continue from; "
                         "run the pipeline without reopen= to start it")
    if entry["status"] == "done":
        entry["status"] = "stopped"
        entry["reopened"] = entry.get("reopened", []) + [{"at": time.strftime("%Y-%m-%d %H:%M:%S"),
                                                          "iterations": entry.get("iterations"),
                                                          "closed_by": entry.pop("closed_by", None)}]
    for later in STAGES[STAGES.index(stage) + 1:]:
        old = manifest.data["stages"].pop(later, None)
        if old is not None and old.get("status") != "pending":
            manifest.data.setdefault("superseded", []).append({"stage": later, **old})
    log.info("stage %s reopened at %s iterations; later stages start again", stage, entry.get("iterations"))


def completion_gate(cfg: PipelineCfg, stage: str, entry: dict) -> str | None:
    """Record the stage's recent course completion in its manifest entry; say why its budget may not
    close it (``stage_min_completion``), or None when it may."""
    share = recent_mean(entry["run_dir"], COURSE_COMPLETED_TAG, cfg.completion_window)
    entry["course_completed"] = None if share is None else round(share, 4)
    if share is not None:  # in the log tail a device call returns: the stage's state at a glance
        log.info("stage %s: %.3f of the episodes of its last %d iterations completed their course",
                 stage, share, cfg.completion_window)
    need = cfg.stage_min_completion.get(stage)
    if need is None:
        return None
    if share is None:
        return f"its run logged no {COURSE_COMPLETED_TAG}, so {stage}.min_completion={need} cannot be checked"
    if share < need:
        return (f"its course completion over the last {cfg.completion_window} iterations is {share:.3f}, "
                f"below {stage}.min_completion={need}")
    return None


def _keep_open(manifest: Manifest, stage: str, entry: dict, why: str, folder: Path) -> Path:
    entry["status"] = "stopped"
    manifest.save()
    log.warning("stage %s stays open: %s. resume=%s trains it on (with a new budget); lower or drop "
                "%s.min_completion to close it as it is", stage, why, folder, stage)
    return folder


def run_pipeline(cfg: PipelineCfg) -> Path:
    """Run (or continue) all three stages; returns the pipeline folder."""
    if cfg.reopen is not None and not cfg.resume:
        raise ConfigError("reopen=<stage> continues a stage of an existing pipeline: give resume=<folder> too")
    if cfg.fork is not None:
        if cfg.resume:
            raise ConfigError("fork=<checkpoint> starts a new pipeline and resume=<folder> continues one: give one")
        cfg = replace(cfg, variant=checked_fork_variant(cfg.fork, cfg.seed, cfg.variant))
    if cfg.resume:
        folder = Path(cfg.resume)
        if not (folder / "pipeline.json").is_file():
            raise FileNotFoundError(f"{folder} is not a pipeline folder (no pipeline.json)")
    else:
        cfg = replace(cfg, variant=cfg.variant or "proposed")
        seed_tag = f"_seed{cfg.seed}" if cfg.seed is not None else ""
        fork_tag = "_fork" if cfg.fork is not None else ""
        folder = Path(cfg.root) / f"{time.strftime('%Y-%m-%d_%H-%M-%S')}_{cfg.variant}{seed_tag}{fork_tag}"
        folder.mkdir(parents=True, exist_ok=False)
    manifest = Manifest(folder)
    if cfg.fork is not None:
        fork_teacher(cfg.fork, folder, manifest.data, cfg.seed)
    if cfg.resume:
        recorded = manifest.data.get("variant")
        if None not in (cfg.variant, recorded) and cfg.variant != recorded:
            raise ConfigError(f"variant={cfg.variant} for a pipeline recorded as {recorded!r} ({folder}); "
                              "drop variant= to continue it, or start a new pipeline for that variant")
        cfg = replace(cfg, variant=cfg.variant or recorded or "proposed")
        recorded_seed = manifest.data.get("seed")
        if cfg.seed is not None and cfg.seed != recorded_seed:
            was = f"seed={recorded_seed}" if recorded_seed is not None else "no seed (each stage's default)"
            raise ConfigError(f"seed={cfg.seed} for a pipeline recorded with {was} ({folder}); drop seed= "
                              "to continue it, or start a new pipeline for that seed")
        cfg = replace(cfg, seed=recorded_seed)
    manifest.data["variant"] = cfg.variant
    if cfg.seed is not None:
        manifest.data["seed"] = cfg.seed
    if cfg.reopen is not None:
        reopen_stage(manifest, cfg.reopen)
    manifest.save()

    for stage in STAGES:
        entry = manifest.stage(stage)
        if entry["status"] == "done":
            log.info("stage %s already done (%s)", stage, entry["run_dir"])
            continue
        extra: list[str] = []
        own_checkpoint = latest_checkpoint(entry["run_dir"]) if entry.get("run_dir") else None
        recorded = entry.get("final_checkpoint")
        if recorded and own_checkpoint is None and not Path(recorded).exists():
            # starting the stage again would throw its training away without a word
            raise ConfigError(f"stage {stage} of {folder} recorded the checkpoint {recorded}, which is not there "
                              f"(nor under the pipeline folder): restore that run folder, or start a new pipeline")
        if own_checkpoint is not None:
            extra.append(f"resume={entry['run_dir']}")
        elif stage == "distill":
            teacher = latest_checkpoint(manifest.stage("teacher")["run_dir"])
            extra.append(f"init_checkpoint={teacher}")
            entry["start_checkpoint"] = str(teacher)
        elif stage == "finetune":
            teacher = latest_checkpoint(manifest.stage("teacher")["run_dir"])
            student = latest_checkpoint(manifest.stage("distill")["run_dir"])
            init = finetune_init_checkpoint(student, teacher, folder / "finetune_init.pt")
            extra.append(f"init_checkpoint={init}")
            entry["start_checkpoint"] = str(init)
            entry["from_student"] = str(student)
            entry["from_teacher"] = str(teacher)
        budget = cfg.stage_budget_s.get(stage)
        if budget is not None and budget <= 0 and own_checkpoint is not None:
            # a spent budget closes a stage that has a checkpoint without building its env again; a
            # killed call's iterations past the record still get their (unrecorded) session
            recorded_iterations = entry.get("iterations", 0)
            if _record_final(entry, entry["run_dir"]) > recorded_iterations:
                _record_unrecorded(entry, stage, recorded_iterations, entry["iterations"])
            why = completion_gate(cfg, stage, entry)
            if why is not None:
                return _keep_open(manifest, stage, entry, why, folder)
            entry.update(status="done", closed_by=f"budget_s={budget}")
            manifest.save()
            log.info("stage %s closed at %d iterations (budget spent)", stage, entry["iterations"])
            continue
        if budget is not None:
            extra.append(f"max_time_s={max(budget, 0.0)}")
        stage_cfg = _stage_cfg(cfg, stage, folder, extra)
        entry["status"] = "running"
        manifest.save()
        log.info("=== stage %s: task %s, %d iterations ===", stage, stage_cfg.task, stage_cfg.agent.max_iterations)
        from_iteration, started, t0 = entry.get("iterations", 0), time.strftime("%Y-%m-%d %H:%M:%S"), time.monotonic()
        if own_checkpoint is not None:  # the session's range starts where its checkpoint resumes
            resumes_at = checkpoint_iteration(own_checkpoint) + 1
            if resumes_at > from_iteration:
                _record_unrecorded(entry, stage, from_iteration, resumes_at)
            from_iteration = resumes_at
        where = provenance(stage_cfg.device)  # the code that runs: taken before it runs, not after
        run_dir = train(stage_cfg, on_run_dir=lambda d, e=entry: (e.__setitem__("run_dir", str(d)), manifest.save()))
        reached = _record_final(entry, run_dir)
        # one record per invocation that trained this stage: a table's provenance (card, commit,
        # date, iterations, wall time) is the sum of these
        entry.setdefault("sessions", []).append({
            "started": started, "wall_s": round(time.monotonic() - t0, 1), "iterations": [from_iteration, reached],
            "num_envs": stage_cfg.env.num_envs, **where})
        why = completion_gate(cfg, stage, entry)
        if reached >= stage_cfg.agent.max_iterations:
            entry["status"], entry["closed_by"] = "done", "max_iterations"
        elif budget is not None and why is not None:
            return _keep_open(manifest, stage, entry, why, folder)
        elif budget is not None:
            entry["status"], entry["closed_by"] = "done", f"budget_s={budget}"
        else:
            entry["status"] = "stopped"
            manifest.save()
            log.info("stage %s stopped at %d of %d iterations; resume=%s continues the pipeline",
                     stage, reached, stage_cfg.agent.max_iterations, folder)
            return folder
        manifest.save()
    log.info("pipeline finished: %s", folder)
    return folder
