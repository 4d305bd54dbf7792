"""Termination terms: each returns ``[num_envs]`` bool; time-outs are reported apart (bootstrapped)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from robot_rl.envs.managers.terms import Term, TermCfg


@dataclass
class TerminationTermCfg(TermCfg):
    """One termination condition."""

    time_out: bool = False
    """True for conditions after which the value is bootstrapped (time limit, course completed)."""


class TerminationManager:
    def __init__(self, cfg: dict[str, TerminationTermCfg], env):
        self.env = env
        self.terms = [(Term("termination", name, tc, env), tc.time_out) for name, tc in cfg.items()]
        n = env.num_envs
        self.terminated = torch.zeros(n, dtype=torch.bool, device=env.device)
        self.time_outs = torch.zeros_like(self.terminated)
        self.values = {t.name: torch.zeros_like(self.terminated) for t, _ in self.terms}

    def compute(self) -> torch.Tensor:
        self.terminated.zero_()
        self.time_outs.zero_()
        for term, is_time_out in self.terms:
            hit = term().bool()
            self.values[term.name].copy_(hit)
            (self.time_outs if is_time_out else self.terminated).logical_or_(hit)
        # a world that both fails and times out on the same step counts as a failure
        self.time_outs.logical_and_(~self.terminated)
        return self.terminated | self.time_outs

    def flags(self) -> dict[str, torch.Tensor]:
        """Which term fired this step, ``[N]`` bool each (for masked logging)."""
        return {f"Episode_Termination/{name}": v for name, v in self.values.items()}

    def reset(self, env_ids: torch.Tensor) -> None:
        for term, _ in self.terms:
            term.reset(env_ids)
