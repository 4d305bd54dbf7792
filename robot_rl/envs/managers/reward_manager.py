"""Weighted reward terms; per-term episode sums for logging (read with ``episode_rates``)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from robot_rl.envs.managers.terms import Term, TermCfg, fill_rows


@dataclass
class RewardTermCfg(TermCfg):
    """One reward term: ``weight * func(env, **params) * step_dt``."""

    weight: float = 0.0
    """Weight (negative for penalties). Zero-weight terms are skipped entirely."""


class RewardManager:
    """Sums ``weight * term * step_dt`` over terms; rewards are per control step."""

    def __init__(self, cfg: dict[str, RewardTermCfg], env):
        self.env = env
        self.terms = [(Term("reward", name, tc, env), tc.weight) for name, tc in cfg.items() if tc.weight != 0.0]
        n = env.num_envs
        self.reward = torch.zeros(n, device=env.device)
        self.episode_sums = {t.name: torch.zeros(n, device=env.device) for t, _ in self.terms}

    def compute(self, dt: float) -> torch.Tensor:
        self.reward.zero_()
        for term, weight in self.terms:
            value = term() * (weight * dt)
            self.episode_sums[term.name] += value
            self.reward += value
        return self.reward

    def episode_rates(self, episode_length_s: torch.Tensor) -> dict[str, torch.Tensor]:
        """Per-term episode sums per second of every world, ``[N]`` each (for masked logging)."""
        dur = episode_length_s.clamp_min(1e-6)
        return {f"Episode_Reward/{name}": sums / dur for name, sums in self.episode_sums.items()}

    def reset(self, env_ids: torch.Tensor) -> None:
        """Zero the episode sums of ``env_ids`` (long ids or a [N] bool mask, sync-free) and reset class terms."""
        for sums in self.episode_sums.values():
            fill_rows(sums, env_ids, 0.0)
        for term, _ in self.terms:
            term.reset(env_ids)
