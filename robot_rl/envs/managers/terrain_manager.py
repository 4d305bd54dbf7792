"""Per-world courses: generation on reset, the curriculum, writes into the simulation, height scans."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch

from robot_rl.terrains import (
    CourseTable,
    HeightScanner,
    StoneWriter,
    TerrainConfig,
    TerrainCurriculum,
    terrain_height_sorted,
)
from robot_rl.terrains.curriculum import level_cdf, level_fractions, random_levels


_TABLE_FIELDS = ("box_center_w", "box_half_size", "footholds_w", "spawn_pos_w", "goal_x", "terrain_type",
                 "level", "difficulty")
"""Per-world tensors of a ``CourseTable`` (all [N, ...])."""


@dataclass
class LevelCfg:
    """How each world's difficulty level is chosen when its course is regenerated."""

    mode: Literal["curriculum", "random", "fixed"] = "curriculum"
    """'curriculum': promote after consecutive successes (never demote); 'random': drawn over
    [0, max_level], uniformly unless ``random_weights`` says otherwise (distillation); 'fixed': every
    world at ``fixed_level`` (evaluation)."""

    random_weights: list[float] | None = None
    """'random' mode only: relative weight of each level 0..max_level (one non-negative entry per
    level, e.g. ``[1, 1, 1, 1, 1, 1, 1, 1, 1, 9]`` puts half the courses at level 9); None draws
    uniformly. 'fixed' mode ignores them (the evaluation of a run trained with them); with
    'curriculum' they are an error."""

    fixed_level: int = 0
    """Level used in 'fixed' mode."""

    fixed_difficulty: float | None = None
    """'fixed' mode only: draw every course at exactly this ``d`` in [0, 1] (evaluation, e.g. 0.5 or
    1.0) instead of ``(fixed_level + U(0, 1)) / num_levels``; None keeps the level's random d."""


class TerrainManager:
    """Owns the ``CourseTable`` of every world and keeps the simulation's stone boxes in sync."""

    def __init__(self, cfg: TerrainConfig, level_cfg: LevelCfg, env):
        self.cfg = cfg
        self.level_cfg = level_cfg
        self.env = env
        n, dev = env.num_envs, env.device
        self.table = CourseTable(cfg, n, dev)
        self.curriculum = TerrainCurriculum(cfg, n, dev)
        self.writer = StoneWriter(env.sim.mj_model, env.sim.wp_model, env.sim.wp_data, cfg)
        self.scanner = HeightScanner(cfg.height_scan, dev)
        # masked resets draw every world here, then merge (at one fixed size: compilable)
        self._scratch = CourseTable(cfg, n, dev, compile_build=env.cfg.compile_resets and dev.type == "cuda")
        self.generator = torch.Generator(device=dev)
        self.generator.manual_seed(env.seed + 17)
        # [max_level + 1] cumulative level probabilities of a weighted 'random' draw. 'fixed' ignores the
        # weights: the evaluation tools set it on a run's config, whatever that trained with
        self._level_cdf = None
        weights = level_cfg.random_weights
        if weights is not None and level_cfg.mode == "curriculum":
            raise ValueError("env.levels.random_weights weights the 'random' mode's draw, but env.levels.mode is "
                             "'curriculum': set env.levels.mode=random or drop the weights")
        if weights is not None and level_cfg.mode == "random":
            try:
                self._level_cdf = level_cdf(weights, cfg.max_level, dev)
            except ValueError as e:
                raise ValueError(f"env.levels.random_weights: {e}") from None

    def levels_for(self, env_ids: torch.Tensor, success: torch.Tensor | None) -> torch.Tensor:
        """Levels [k] of the next courses of ``env_ids`` (curriculum: after recording ``success``)."""
        if self.level_cfg.mode == "curriculum":
            if success is None:
                return self.curriculum.levels[env_ids]
            return self.curriculum.update(env_ids, success)
        return self._drawn_levels(env_ids.numel(), self.generator)

    def _drawn_levels(self, n: int, generator: torch.Generator | None) -> torch.Tensor:
        """Levels [n] in the 'random' and 'fixed' modes."""
        if self.level_cfg.mode == "random":
            return random_levels(self.cfg, n, generator, self.env.device, cdf=self._level_cdf)
        return torch.full((n,), self.level_cfg.fixed_level, device=self.env.device, dtype=torch.long)

    def reset(self, env_ids: torch.Tensor, success: torch.Tensor | None = None) -> None:
        """New courses for ``env_ids`` [k]; ``success`` [k] bool of the episodes that just ended."""
        levels = self.levels_for(env_ids, success)
        self.table.generate(env_ids, levels, generator=self.generator, difficulty=self._fixed_difficulty())
        self.writer.write(self.table, env_ids)

    def _fixed_difficulty(self) -> float | None:
        return self.level_cfg.fixed_difficulty if self.level_cfg.mode == "fixed" else None

    def reset_masked(self, mask: torch.Tensor, success: torch.Tensor) -> None:
        """New courses for the worlds where ``mask`` [N] is True; fixed shapes and no host sync.

        Courses are drawn for every world into a scratch table and merged where masked, then all
        worlds' boxes are written (unchanged worlds rewrite their own values). Draws use torch's
        default generator, the one a CUDA graph replays safely.
        """
        if self.level_cfg.mode == "curriculum":
            levels = self.curriculum.update_masked(mask, success)
        else:
            levels = self._drawn_levels(self.env.num_envs, None)
        self._scratch.generate(None, levels, difficulty=self._fixed_difficulty())
        for name in _TABLE_FIELDS:
            new, cur = getattr(self._scratch, name), getattr(self.table, name)
            cur.copy_(torch.where(mask.view(-1, *([1] * (cur.dim() - 1))), new, cur))
        self.writer.write(self.table)

    def height_scan(self, pos_w: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
        """Height scan observation ``[num_envs, 121]`` (sensor z - hit z - 0.5, clipped)."""
        return self.scanner(pos_w, yaw, self.table)

    def log(self) -> dict[str, torch.Tensor]:
        """Mean and max level of the current courses and the fraction of worlds at each level
        (sync-free, see ``level_fractions``)."""
        levels = self.levels_now()
        frac = level_fractions(levels, self.cfg.num_levels)
        out = {"Terrain/level_mean": levels.float().mean(), "Terrain/level_max": levels.max().float()}
        out.update({f"Terrain/level_frac_{i}": frac[i] for i in range(self.cfg.num_levels)})
        return out

    def levels_now(self) -> torch.Tensor:
        """Level each world's current course was drawn at ``[num_envs]``."""
        return self.table.level

    def terrain_height_at(self, points_w: torch.Tensor) -> torch.Tensor:
        """Terrain height [m] under arbitrary points ``[num_envs, P, 2 or 3]`` -> ``[num_envs, P]``."""
        return terrain_height_sorted(points_w, self.table, floor_z=self.cfg.height_scan.floor_z)
