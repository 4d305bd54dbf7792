"""Checkpoint files: atomic writes, discovery of the latest one, clear errors when missing."""

from __future__ import annotations

import os
import re
from pathlib import Path

import torch

from robot_rl.utils.files import atomic_write

_MODEL_RE = re.compile(r"model_(\d+)\.pt$")


def atomic_torch_save(obj, path: str | os.PathLike) -> Path:
    """``torch.save`` ``obj`` to ``path`` atomically (``utils.files.atomic_write``): a crash
    mid-write leaves the previous checkpoint intact, never a truncated one."""
    return atomic_write(path, lambda fh: torch.save(obj, fh))


#: what a checkpoint needs for inference and for initialising a later stage from its policy
INFERENCE_KEYS = ("actor_state_dict", "student_state_dict", "iter")


def inference_checkpoint(checkpoint: dict) -> dict:
    """The part of an rsl-rl checkpoint that acts: the actor's (PPO) or student's (distillation)
    weights with their input normaliser, and the iteration; no critic, teacher or optimiser state
    and no env state (a training checkpoint is ~7 times larger). ``infos`` is None.

    Raises ValueError for a dict that holds neither an actor nor a student.
    """
    slim = {k: checkpoint[k] for k in INFERENCE_KEYS if k in checkpoint}
    if "actor_state_dict" not in slim and "student_state_dict" not in slim:
        raise ValueError(f"not an rsl-rl checkpoint (no actor_state_dict or student_state_dict; keys: "
                         f"{sorted(checkpoint)})")
    slim["infos"] = None
    return slim


def save_ppo_start_state(actor_state: dict, critic_state: dict, out: str | os.PathLike) -> Path:
    """Write a PPO start state for ``init_checkpoint``: actor and critic weights, iteration 0, no
    optimiser or env state (``infos`` None); atomically."""
    return atomic_torch_save({"actor_state_dict": actor_state, "critic_state_dict": critic_state,
                              "iter": 0, "infos": None}, out)


def compose_ppo_checkpoint(actor_from: str | os.PathLike, critic_from: str | os.PathLike,
                           out: str | os.PathLike) -> Path:
    """A PPO start state (``init_checkpoint``) from two runs: the actor (weights, input normaliser,
    action std) of ``actor_from``'s ``actor_state_dict``, the critic of ``critic_from``'s
    ``critic_state_dict``, written to ``out`` by :func:`save_ppo_start_state`.

    Why: a shipped policy keeps its actor only (``inference_checkpoint``), so training it on with
    PPO needs a critic from elsewhere: a sibling run's (same observations, same or similar rewards)
    is a warm start, as the teacher's critic is for the pipeline's finetune. Shapes are not checked
    here; ``init_checkpoint`` loads strictly and names any mismatch.

    Raises FileNotFoundError for a missing file and ValueError when a source lacks the part it is
    asked for (a distilled student keeps ``student_state_dict`` and no action std: build its start
    state with ``pipeline.finetune_init_checkpoint``).
    """
    parts = {}
    for role, path in (("actor", actor_from), ("critic", critic_from)):
        path = resolve_checkpoint(path)
        state = torch.load(path, map_location="cpu", weights_only=False)
        key = f"{role}_state_dict"
        if not isinstance(state, dict) or key not in state:
            found = sorted(state) if isinstance(state, dict) else type(state).__name__
            raise ValueError(f"{path} has no {key} to take the {role} from (keys: {found})")
        parts[key] = state[key]
    return save_ppo_start_state(parts["actor_state_dict"], parts["critic_state_dict"], out)


def latest_checkpoint(run_dir: str | os.PathLike) -> Path | None:
    """The ``model_<it>.pt`` with the highest iteration in ``run_dir``, or None."""
    run_dir = Path(run_dir)
    best, best_it = None, -1
    for p in run_dir.glob("model_*.pt"):
        m = _MODEL_RE.search(p.name)
        if m and int(m.group(1)) > best_it:
            best, best_it = p, int(m.group(1))
    return best


def checkpoint_iteration(path: str | os.PathLike) -> int:
    """The iteration in a ``model_<it>.pt`` file name."""
    m = _MODEL_RE.search(Path(path).name)
    if m is None:
        raise ValueError(f"{path} is not named model_<iteration>.pt")
    return int(m.group(1))


def resolve_checkpoint(path: str | os.PathLike) -> Path:
    """A checkpoint file, or the latest one in a run folder; errors say what was looked for."""
    p = Path(path)
    if p.is_dir():
        found = latest_checkpoint(p)
        if found is None:
            raise FileNotFoundError(f"no model_<iteration>.pt checkpoint in run folder {p}")
        return found
    if not p.is_file():
        raise FileNotFoundError(f"checkpoint {p} does not exist (give a model_<it>.pt file or a run folder)")
    return p
