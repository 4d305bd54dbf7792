"""The rsl-rl-lib releases robot_rl's training code follows, and the few places where 5.x and 6.x differ.

robot_rl subclasses rsl-rl's ``PPO``, ``Distillation``, runners and ``Logger`` (CUDA-graphed
updates, episode bookkeeping on the device), so it depends on their internals, not only on the
public API. Two major versions are followed; what 6.x changed that robot_rl touches:

* ``Logger.process_env_step`` takes ``(dones, extras, step_dict)`` instead of ``(rewards, dones,
  extras, intrinsic_rewards)``: the algorithm's ``process_env_step`` returns the per-step values
  the logger sums per episode (its bookkeeping is then on the device already);
* ``PPO.update`` / ``Distillation.update`` return ``(losses, stats)``, and PPO's ``"entropy"`` loss
  is the entropy loss (minus the mean entropy) instead of the mean entropy;
* tensorboard tags were renamed (:data:`TAG_RENAMES`);
* ``runner.learn`` starts at ``current_learning_iteration + 1`` (``None``: at 0) instead of at
  ``current_learning_iteration`` (:func:`set_next_iteration`).

Any other major version is refused at import with an error that says what to install: under an
unknown release the subclasses would fail deep inside a training run instead.
"""

from __future__ import annotations

import inspect
from functools import lru_cache
from importlib import metadata

SUPPORTED_MAJORS = (5, 6)
"""The rsl-rl-lib major versions robot_rl's subclasses follow; pyproject allows both. CI runs the
rsl-rl-sensitive tests under both (``tests/test_rsl_rl_other_major.py``), and 6.x was checked on an
H100 (``scripts/device_rsl_rl6_check.sh``: the graphed learners against rsl-rl's own, training and
resuming at 5.x's speed)."""

REQUIREMENT = "rsl-rl-lib>=5.0,<7"
"""What works, as pip spells it (the error for another major version names it)."""

TAG_RENAMES = {
    "Train/mean_reward": "Training/mean_reward",
    "Train/mean_episode_length": "Training/mean_episode_length",
    "Train/mean_reward/time": "Training/mean_reward/time",
    "Train/mean_episode_length/time": "Training/mean_episode_length/time",
    "Policy/mean_std": "Model/mean_policy_std",
    "Loss/learning_rate": "Optimizer/learning_rate",
    "Perf/total_fps": "Performance/steps_per_second",
    "Perf/collection_time": "Performance/collection_time",
    "Perf/learning_time": "Performance/learning_time",
}
"""rsl-rl-lib 5.x tensorboard tag -> the 6.x tag of the same series."""


def check_rsl_rl_version(version: str | None = None) -> str | None:
    """Raise ``ImportError`` unless rsl-rl-lib's major version is one of ``SUPPORTED_MAJORS``.

    Args:
        version: the version to check; ``None`` reads the installed distribution's metadata.

    Returns:
        The checked version, or ``None`` when rsl_rl carries no distribution metadata (a source
        checkout on ``PYTHONPATH``): then nothing is known to check (:func:`rsl_rl_major` tells
        the two followed APIs apart by their signatures instead).
    """
    if version is None:
        try:
            version = metadata.version("rsl-rl-lib")
        except metadata.PackageNotFoundError:
            return None
    major = version.split(".", 1)[0]
    if not major.isdigit() or int(major) not in SUPPORTED_MAJORS:
        followed = " and ".join(f"{m}.x" for m in SUPPORTED_MAJORS)
        raise ImportError(
            f"robot_rl's training code follows rsl-rl-lib {followed}, but {version} is installed "
            f"(its PPO update, logger and log tags differ). Install a supported release: "
            f"pip install '{REQUIREMENT}'")
    return version


@lru_cache(maxsize=1)
def rsl_rl_major() -> int:
    """The installed rsl-rl-lib's major version (5 or 6), checked; read from the API where the
    distribution has no metadata (6.x's ``Logger.process_env_step`` takes a ``step_dict``)."""
    version = check_rsl_rl_version()
    if version is not None:
        return int(version.split(".", 1)[0])
    from rsl_rl.utils.logger import Logger

    return 6 if "step_dict" in inspect.signature(Logger.process_env_step).parameters else 5


def update_result(losses: dict[str, float], stats: dict[str, float]):
    """What an algorithm's ``update`` returns under the installed rsl-rl: ``losses`` (5.x) or
    ``(losses, stats)`` (6.x, whose logger writes each stat under its full tag)."""
    return (losses, stats) if rsl_rl_major() >= 6 else losses


def set_next_iteration(runner, iteration: int) -> None:
    """Make ``runner.learn`` start at ``iteration`` (and name the checkpoints after it) under either
    major version: 5.x starts at ``current_learning_iteration``, 6.x one after it (at 0 for None)."""
    if rsl_rl_major() >= 6:
        runner.current_learning_iteration = iteration - 1 if iteration > 0 else None
    else:
        runner.current_learning_iteration = iteration
