"""Terrain curriculum: per-world difficulty levels promoted by consecutive successes."""

from __future__ import annotations

import math
from typing import Sequence

import torch

from robot_rl.terrains.config import TerrainConfig


class TerrainCurriculum:
    """Per-world level state.

    ``cfg.promote_after`` consecutive successes promote a world one level (the streak then starts
    over), capped at ``cfg.max_level``; a failure resets the streak; levels never go down.
    """

    def __init__(self, cfg: TerrainConfig, num_envs: int, device: torch.device | str = "cpu"):
        self.cfg = cfg
        self.num_envs = num_envs
        self.device = torch.device(device)
        self.levels = torch.full((num_envs,), cfg.init_level, device=self.device, dtype=torch.long)
        self.streak = torch.zeros(num_envs, device=self.device, dtype=torch.long)

    def update(self, env_ids: torch.Tensor, success: torch.Tensor) -> torch.Tensor:
        """Record episode outcomes of ``env_ids`` [n] (``success`` [n] bool) and return their new levels."""
        success = success.to(device=self.device, dtype=torch.bool)
        streak = torch.where(success, self.streak[env_ids] + 1, 0)
        promote = streak >= self.cfg.promote_after
        levels = torch.where(promote, self.levels[env_ids] + 1, self.levels[env_ids]).clamp_max(self.cfg.max_level)
        self.streak[env_ids] = torch.where(promote, 0, streak)
        self.levels[env_ids] = levels
        return levels

    def update_masked(self, mask: torch.Tensor, success: torch.Tensor) -> torch.Tensor:
        """:meth:`update` for the worlds where ``mask`` [N] is True (fixed shapes, no host sync);
        returns the levels of all worlds [N]."""
        streak = torch.where(success, self.streak + 1, 0)
        promote = streak >= self.cfg.promote_after
        levels = torch.where(promote, self.levels + 1, self.levels).clamp_max(self.cfg.max_level)
        self.streak.copy_(torch.where(mask, torch.where(promote, 0, streak), self.streak))
        self.levels.copy_(torch.where(mask, levels, self.levels))
        return self.levels

    def state_dict(self) -> dict[str, torch.Tensor]:
        """Per-world ``levels`` and success ``streak`` [num_envs] (host copies): what a checkpoint
        keeps so that a resumed run does not start its curriculum over."""
        return {"levels": self.levels.cpu().clone(), "streak": self.streak.cpu().clone()}

    def load_state_dict(self, state: dict, generator: torch.Generator | None = None) -> None:
        """Continue from a saved state, in place (captured graphs hold these tensors).

        A state saved with another number of worlds keeps its level distribution: each world draws
        a saved world's level (``generator``, on the host), with no streak. Levels above this
        config's ``max_level`` are capped to it."""
        levels = torch.as_tensor(state["levels"], dtype=torch.long).cpu()
        streak = torch.as_tensor(state.get("streak", torch.zeros_like(levels)), dtype=torch.long).cpu()
        if levels.dim() != 1 or levels.numel() == 0 or streak.shape != levels.shape:
            raise ValueError(f"a terrain curriculum state needs levels and streak of one shape [num_envs], "
                             f"got {tuple(levels.shape)} and {tuple(streak.shape)}")
        if bool((levels < 0).any()):
            raise ValueError("a terrain curriculum state has negative levels: the checkpoint is damaged")
        if levels.numel() != self.num_envs:
            pick = torch.randint(0, levels.numel(), (self.num_envs,), generator=generator)
            levels, streak = levels[pick], torch.zeros(self.num_envs, dtype=torch.long)
        self.levels.copy_(levels.clamp_max(self.cfg.max_level).to(self.device))
        self.streak.copy_(streak.to(self.device))

    def level_histogram(self) -> torch.Tensor:
        """[num_levels] fraction of worlds at each level."""
        return level_fractions(self.levels, self.cfg.num_levels)

    def stats(self) -> dict[str, float]:
        """Scalars for logging: mean and max level, and the fraction of worlds at each level."""
        hist = self.level_histogram().tolist()
        out = {
            "terrain/level_mean": float(self.levels.float().mean()),
            "terrain/level_max": float(self.levels.max()),
        }
        out.update({f"terrain/level_frac_{i}": frac for i, frac in enumerate(hist)})
        return out


def level_fractions(levels: torch.Tensor, num_levels: int) -> torch.Tensor:
    """[num_levels] fraction of ``levels`` [N] at each level (one-hot mean: no host sync, unlike
    ``bincount``, so it may run every step or inside a captured graph)."""
    ids = torch.arange(num_levels, device=levels.device)
    return (levels[:, None] == ids).float().mean(dim=0)


def random_levels(
    cfg: TerrainConfig,
    n: int,
    generator: torch.Generator | None = None,
    device: torch.device | str = "cpu",
    cdf: torch.Tensor | None = None,
) -> torch.Tensor:
    """[n] levels drawn from ``[0, cfg.max_level]`` (training without a curriculum): uniformly, or
    from the distribution whose cumulative probabilities ``cdf`` [max_level + 1] holds
    (``level_cdf``, built once: this is called on every reset).

    The weighted draw inverts the cdf at one uniform sample per world (``rand`` + ``searchsorted``):
    no host sync, so it can run inside a captured CUDA graph."""
    if cdf is None:
        return torch.randint(0, cfg.max_level + 1, (n,), generator=generator, device=device)
    u = torch.rand(n, generator=generator, device=device)
    # right=True: a level of weight 0 (a flat step of the cdf) is never drawn; the clamp keeps a
    # float32 rounding of cdf[-1] below 1 from indexing past the last level
    return torch.searchsorted(cdf, u, right=True).clamp_(max=cfg.max_level)


def level_cdf(weights: Sequence[float], max_level: int, device: torch.device | str = "cpu") -> torch.Tensor:
    """[max_level + 1] float32 cumulative probabilities of levels ``0..max_level`` drawn with
    probability proportional to ``weights``; raises ``ValueError`` saying what is wrong when the
    weights cannot weight those levels."""
    w = [float(x) for x in weights]
    if len(w) != max_level + 1:
        raise ValueError(f"level weights need one entry per level 0..max_level = {max_level} "
                         f"({max_level + 1} entries), got {len(w)}: {w}")
    if any(not math.isfinite(x) or x < 0 for x in w) or sum(w) <= 0:
        raise ValueError(f"level weights must be finite, non-negative and not all zero, got {w}")
    cum = torch.cumsum(torch.tensor(w, dtype=torch.float64), 0)
    return (cum / cum[-1]).to(device=device, dtype=torch.float32)
