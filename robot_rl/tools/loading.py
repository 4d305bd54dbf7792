"""Checkpoints -> rsl-rl inference policies, and the environment settings the tools run them in.

A checkpoint is a ``model_<it>.pt`` file or a run folder (its latest checkpoint); the run folder's
``config.yaml`` (written by ``robot-rl train``) rebuilds the env and the runner the policy was
trained with. The policy returned is rsl-rl's own model (``runner.get_inference_policy``): called
on the env's observation ``TensorDict`` it picks its observation groups, normalises them and
returns the deterministic action.
"""

from __future__ import annotations

import copy
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Sequence

import torch

from robot_rl.config import ConfigError, apply_overrides
from robot_rl.envs.manager_based_env import EnvCfg, ManagerBasedRLEnv
from robot_rl.envs.vecenv import RslRlVecEnv
from robot_rl.sim import resolve_device
from robot_rl.terrains import TerrainType
from robot_rl.tools.results_file import PROTOCOL
from robot_rl.training.checkpoints import resolve_checkpoint
from robot_rl.training.train import TrainCfg, build_runner, load_run_cfg

log = logging.getLogger(__name__)

TERRAIN_NAMES: dict[str, TerrainType] = {
    "flat": TerrainType.FLAT_STONES,
    "height": TerrainType.HEIGHT_STONES,
    "up_stairs": TerrainType.UP_STAIRS,
    "down_stairs": TerrainType.DOWN_STAIRS,
    "flat_ground": TerrainType.FLAT_GROUND,
}
"""Command-line names of the terrain types."""

CPU_EVAL_ENVS = 8
"""Worlds per evaluation case on a CPU-only machine unless told otherwise."""
GPU_EVAL_ENVS = 4096
"""Worlds per evaluation case on a GPU (the paper's 4096)."""


@dataclass
class LoadedPolicy:
    """A checkpoint's inference policy and the run configuration it came from."""

    label: str
    """Name of the policy in tables and logs (e.g. 'baseline', 'proposed')."""
    checkpoint: Path
    """The ``model_<it>.pt`` file."""
    run_cfg: TrainCfg
    """The run's resolved config (``config.yaml``), with any overrides applied."""
    policy: torch.nn.Module
    """rsl-rl model (actor or student) in eval mode: ``policy(obs TensorDict) -> actions [N, A]``."""
    iteration: int
    """Learning iteration stored in the checkpoint."""
    runner: object
    """The rsl-rl runner the weights were loaded into (for export)."""

    @property
    def obs_groups(self) -> list[str]:
        """Observation groups the policy reads, in concatenation order."""
        return list(self.policy.obs_groups)


def parse_labelled(spec: str) -> tuple[str, Path]:
    """``'label=path'`` -> (label, path); a bare path is labelled by its run folder's name."""
    if "=" in spec:
        label, path = spec.split("=", 1)
        if not label:
            raise ConfigError(f"empty label in '{spec}' (write label=path)")
        return label, Path(path)
    p = Path(spec)
    run_dir = p if p.is_dir() else p.parent
    return run_dir.name or str(p), p


def existing_checkpoints(specs: Sequence[str]) -> list[tuple[str, str]]:
    """``[LABEL=]CHECKPOINT`` command-line items -> ``[(label, path)]`` (``parse_labelled``), checked
    to exist, so an analysis script stops on a typo before it builds any env.

    Raises ``ConfigError`` naming the item at fault."""
    out = []
    for spec in specs:
        label, path = parse_labelled(spec)
        if not path.exists():
            raise ConfigError(f"{label}: no checkpoint at {path}")
        out.append((label, str(path)))
    return out


def load_policy(checkpoint: str | Path, device: str | None = "auto", label: str | None = None,
                overrides: Sequence[str] = ()) -> LoadedPolicy:
    """Load a checkpoint's actor (PPO) or student (distillation) for inference on ``device``.

    Builds a one-world env of the run's task only to size the runner's models (observation
    dims); the returned policy works on any number of worlds.

    Args:
        checkpoint: ``model_<it>.pt`` or a run folder (latest checkpoint).
        device: 'auto', 'cpu' or 'cuda:<i>'.
        label: table name; default the run folder's name.
        overrides: ``key=value`` changes to the run's config (e.g. ``env.robot.arm_effort_limit=30``).
    """
    ckpt = resolve_checkpoint(checkpoint)
    run_dir = ckpt.parent
    if not (run_dir / "config.yaml").is_file():
        raise FileNotFoundError(f"no config.yaml next to {ckpt}: the run folder written by 'robot-rl train' "
                                "holds it (it rebuilds the env and the policy)")
    cfg = load_run_cfg(run_dir)
    if overrides:
        cfg = apply_overrides(cfg, list(overrides))
    dev = resolve_device(device)
    cfg.device = dev
    env_cfg = copy.deepcopy(cfg.env)
    env_cfg.num_envs = 1
    env = ManagerBasedRLEnv(env_cfg, device=dev)
    runner = build_runner(cfg, env, None)
    saved = torch.load(ckpt, map_location=dev, weights_only=False)
    which = "actor" if cfg.agent.runner == "ppo" else "student"
    runner.alg.load(saved, {which: True}, strict=True)
    policy = runner.get_inference_policy(dev)
    env.close()
    iteration = int(saved.get("iter", -1))
    log.info("loaded %s (%s, iteration %d, task %s, groups %s)", ckpt, which, iteration, cfg.task,
             list(policy.obs_groups))
    return LoadedPolicy(label=label or run_dir.name, checkpoint=ckpt, run_cfg=cfg, policy=policy,
                        iteration=iteration, runner=runner)


def evaluation_env_cfg(
    cfg: EnvCfg,
    num_envs: int,
    terrain: TerrainType | None = None,
    difficulty: float | None = None,
    lin_vel_x: float | None = PROTOCOL["lin_vel_x"],
    max_time_s: float | None = PROTOCOL["max_time_s"],
    randomization: bool = PROTOCOL["randomization"],
    seed: int | None = None,
    pushes: bool = PROTOCOL["pushes"],
) -> EnvCfg:
    """A copy of a run's env config set up for evaluation (the paper's Table I protocol).

    * observation noise off in every group, no interval events (pushes), no curriculum terms (what
      they ramp during training, e.g. the finetune's noise, is fixed here);
    * every world on ``terrain`` (None keeps the run's type mix) at exactly ``difficulty``
      (fixed level mode; None keeps the run's level mode);
    * a constant forward command ``lin_vel_x`` [m/s] with no standing worlds (None keeps the run's);
    * a time limit of ``max_time_s`` (None keeps the run's) -- a world still walking then is
      reported as 'time_limit', not as a success;
    * ``randomization=False`` also drops the startup events (friction, masses);
    * ``pushes=True`` keeps the run's interval events (its pushes, at the magnitude and interval it
      trained with): a robustness check beside Table I, not its protocol.
    """
    cfg = copy.deepcopy(cfg)
    cfg.num_envs = num_envs
    if seed is not None:
        cfg.seed = seed
    for group in cfg.observations.values():
        group.enable_noise = False
    cfg.curriculum = {}
    cfg.events = {name: ev for name, ev in cfg.events.items()
                  if (pushes or ev.mode != "interval") and (randomization or ev.mode != "startup")}
    if terrain is not None:
        terrain = TerrainType(terrain)
        cfg.terrain.flat_ground = terrain == TerrainType.FLAT_GROUND
        proportions = [0.0] * len(TerrainType)
        proportions[terrain] = 1.0
        cfg.terrain.type_proportions = tuple(proportions)
    if difficulty is not None:
        if not 0.0 <= difficulty <= 1.0:
            raise ConfigError(f"difficulty must be in [0, 1], got {difficulty}")
        cfg.levels.mode = "fixed"
        cfg.levels.fixed_difficulty = float(difficulty)
        cfg.levels.fixed_level = min(int(difficulty * cfg.terrain.num_levels), cfg.terrain.max_level)
    if lin_vel_x is not None:
        cfg.commands.lin_vel_x = (lin_vel_x, lin_vel_x)
        cfg.commands.lin_vel_y = (0.0, 0.0)
        cfg.commands.ang_vel_z = (0.0, 0.0)
        cfg.commands.standing_fraction = 0.0
        cfg.commands.resample_s = 0.0
    if max_time_s is not None:
        cfg.episode_length_s = max_time_s
    return cfg


def diagnostic_env(loaded: LoadedPolicy, num_envs: int, terrain: str, difficulty: float, max_time_s: float,
                   device: str, pushes: bool = False) -> ManagerBasedRLEnv:
    """The evaluation env (``evaluation_env_cfg``) of a loaded policy on one course type for the
    step-by-step analysis scripts (``scripts/step_trace.py``, ``gait_stats.py``, ``reward_by_step.py``,
    ``touchdown_momentum.py``), with the planner left uncompiled: their runs are short, mostly on the
    CPU, where compiling it costs more than it saves. ``pushes`` keeps the run's pushes."""
    cfg = evaluation_env_cfg(loaded.run_cfg.env, num_envs, parse_terrain(terrain), difficulty, max_time_s=max_time_s,
                             pushes=pushes)
    cfg.compile_reference = False
    return ManagerBasedRLEnv(cfg, device=device)


@torch.inference_mode()
def mean_action_steps(loaded: LoadedPolicy, env: ManagerBasedRLEnv, steps: int) -> Iterator[tuple[int, torch.Tensor]]:
    """Roll a loaded policy's mean action in ``env`` for up to ``steps`` control steps, for the
    analysis scripts that read the state after every step (``scripts/gait_stats.py``,
    ``touchdown_momentum.py``): yields the step's index and ``alive`` [N] bool on the CPU, the worlds
    whose first episode has not ended (a world that ended in this step shows its reset state; the
    same tensor each time, updated in place). Stops once every world has ended and closes ``env``."""
    vec = RslRlVecEnv(env)
    alive = torch.ones(env.num_envs, dtype=torch.bool)
    obs = vec.get_observations()
    try:
        for k in range(steps):
            obs, _, dones, _ = vec.step(loaded.policy(obs))
            alive &= ~dones.bool().cpu()
            yield k, alive
            if not alive.any():
                break
    finally:
        env.close()


def default_num_envs(device: str) -> int:
    """The paper's 4096 worlds on a GPU, a handful on the CPU."""
    return GPU_EVAL_ENVS if str(device).startswith("cuda") else CPU_EVAL_ENVS


def parse_terrain(name: str) -> TerrainType:
    """A terrain type from its command-line name (see ``TERRAIN_NAMES``)."""
    if name not in TERRAIN_NAMES:
        raise ConfigError(f"unknown terrain '{name}'; choose from {sorted(TERRAIN_NAMES)}")
    return TERRAIN_NAMES[name]
