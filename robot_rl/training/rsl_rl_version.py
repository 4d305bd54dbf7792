"""The rsl-rl-lib release robot_rl's training code is written against, checked when it is imported.

robot_rl subclasses rsl-rl's ``PPO``, ``Distillation``, runners and ``Logger`` (CUDA-graphed
updates, episode bookkeeping on the device), so it depends on their internals, not only on the
public API. rsl-rl-lib 6 changed those internals: ``Logger.process_env_step`` takes
``(dones, extras, step_dict)`` instead of ``(rewards, dones, extras, intrinsic_rewards)``,
``PPO.update`` returns ``(losses, stats)``, several tensorboard tags were renamed
(``Training/mean_reward``, ``Model/mean_policy_std``) and a resumed run starts at the loaded
iteration + 1. Under 6.1.0 a training run fails at its first env step with an ``AttributeError``
inside the logger (tried on the CPU, 2026-12-17), and ``scripts/plot_training.py``'s default tags
(``Train/mean_reward``, ``Train/mean_episode_length``) would no longer be written. This check turns
that into an error at import that says what to install.
"""

from __future__ import annotations

from importlib import metadata

SUPPORTED_MAJOR = 5
"""The rsl-rl-lib major version robot_rl's subclasses follow (pyproject: ``rsl-rl-lib>=5.0,<6``)."""

REQUIREMENT = "rsl-rl-lib>=5.0,<6"
"""What to install, as pip spells it."""


def check_rsl_rl_version(version: str | None = None) -> str | None:
    """Raise ``ImportError`` unless rsl-rl-lib's major version is ``SUPPORTED_MAJOR``.

    Args:
        version: the version to check; ``None`` reads the installed distribution's metadata.

    Returns:
        The checked version, or ``None`` when rsl_rl carries no distribution metadata (a source
        checkout on ``PYTHONPATH``): then nothing is known to check, and importing rsl_rl itself
        still fails clearly if it is missing.
    """
    if version is None:
        try:
            version = metadata.version("rsl-rl-lib")
        except metadata.PackageNotFoundError:
            return None
    major = version.split(".", 1)[0]
    if not major.isdigit() or int(major) != SUPPORTED_MAJOR:
        raise ImportError(
            f"robot_rl's training code follows rsl-rl-lib {SUPPORTED_MAJOR}.x, but {version} is installed "
            f"(its PPO update, logger and log tags differ). Install a supported release: "
            f"pip install '{REQUIREMENT}'")
    return version
