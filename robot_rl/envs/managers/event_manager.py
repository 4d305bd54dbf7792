"""Events: 'startup' (once), 'reset' (on each env reset) and 'interval' (every U(a, b) seconds per env)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import torch

from robot_rl.envs.managers.terms import Term, TermCfg


@dataclass
class EventTermCfg(TermCfg):
    """One event, called as ``func(env, env_ids, **params)``.

    'startup' and 'reset' events get ``env_ids`` as a ``[k]`` long tensor; 'interval' events get a
    ``[num_envs]`` bool mask of the envs that are due (so the step needs no host sync) and must
    update only those, e.g. with ``torch.where``.
    """

    mode: Literal["startup", "reset", "interval"] = "reset"
    """When the event fires."""

    interval_range_s: tuple[float, float] = (10.0, 15.0)
    """For 'interval' events: each env draws its next firing time uniformly from this range [s]."""


class _EventTerm(Term):
    def __call__(self, env_ids):  # events take env_ids
        return self._callable(self._env, env_ids, **self._params)


class EventManager:
    def __init__(self, cfg: dict[str, EventTermCfg], env):
        self.env = env
        self.terms = {m: [] for m in ("startup", "reset", "interval")}
        for name, tc in cfg.items():
            self.terms[tc.mode].append((_EventTerm("event", name, tc, env), tc))
        n = env.num_envs
        self._time_left = {t.name: self._draw(tc, n) for t, tc in self.terms["interval"]}

    def _draw(self, tc: EventTermCfg, n: int) -> torch.Tensor:
        lo, hi = tc.interval_range_s
        return lo + (hi - lo) * torch.rand(n, device=self.env.device)

    def apply(self, mode: str, env_ids: torch.Tensor | None = None, dt: float = 0.0) -> None:
        if mode == "interval":
            for term, tc in self.terms["interval"]:
                left = self._time_left[term.name]
                left -= dt
                due = left <= 0.0
                term(due)
                left.copy_(torch.where(due, self._draw(tc, self.env.num_envs), left))
            return
        if env_ids is None:
            env_ids = torch.arange(self.env.num_envs, device=self.env.device)
        for term, _ in self.terms[mode]:
            term(env_ids)
