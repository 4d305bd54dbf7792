"""Observation groups: each a concatenation of terms with optional scale, clip and uniform noise."""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from robot_rl.envs.managers.terms import Term, TermCfg


@dataclass
class ObsTermCfg(TermCfg):
    """One observation term."""

    scale: float = 1.0
    """Multiplier applied last, after noise and clip (IsaacLab's order), so that ``noise`` and ``clip``
    are in the term's own units: joint velocity noise 1.5 [rad/s] with scale 0.05 is +/-0.075 seen."""

    noise: float = 0.0
    """Half-width of additive uniform noise U(-noise, noise) in the term's units (before ``scale``),
    applied only if the group enables noise."""

    clip: float | None = None
    """Clip to +/- this (term units) after noise, before ``scale``; None disables."""


@dataclass
class ObsGroupCfg:
    """An observation group (one entry of the TensorDict handed to rsl-rl)."""

    terms: dict[str, ObsTermCfg] = field(default_factory=dict)
    """Terms in concatenation order."""

    enable_noise: bool = False
    """Add each term's noise (finetune stage) or not (teacher, distillation, evaluation)."""


class ObservationManager:
    """Computes every group as ``[num_envs, dim]`` float32 tensors."""

    def __init__(self, cfg: dict[str, ObsGroupCfg], env):
        self.cfg = cfg
        self.env = env
        self.groups = {g: [(Term("obs", name, tc, env), tc) for name, tc in gc.terms.items()]
                       for g, gc in cfg.items()}
        # Function terms with equal (func, params) appear in several groups (proprioception and the
        # height scan are in policy, teacher and critic): compute each once per step.
        self._memo_keys = {id(term): (tc.func, repr(sorted(tc.params.items()))) if term.stateless else None
                           for terms in self.groups.values() for term, tc in terms}
        self._dims: dict[str, int] | None = None
        # noise multiplier per group: a 0-dim device tensor the captured observation graph reads,
        # changed in place (a curriculum term ramps it); the float copy avoids rewriting an equal value
        self._noise_scale = {g: torch.ones((), device=env.device) for g in cfg}
        self._noise_scale_value = {g: 1.0 for g in cfg}

    def set_noise_scale(self, group: str, value: float) -> None:
        """Scale every noise half-width of ``group`` by ``value`` in [0, 1] (1: the configured noise)."""
        if group not in self.cfg:
            raise KeyError(f"no observation group {group!r} to scale the noise of; groups: {sorted(self.cfg)}")
        if not self.cfg[group].enable_noise:
            raise ValueError(f"observation group {group!r} has enable_noise=False: a noise scale would do "
                             "nothing; enable the group's noise or drop the curriculum term")
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"noise scale of {group!r} must be in [0, 1], got {value}")
        if value != self._noise_scale_value[group]:
            self._noise_scale[group].fill_(value)
            self._noise_scale_value[group] = value

    def noise_scale(self, group: str) -> float:
        """The multiplier now applied to ``group``'s noise."""
        return self._noise_scale_value[group]

    def compute(self) -> dict[str, torch.Tensor]:
        out = {}
        memo: dict[tuple, torch.Tensor] = {}
        for group, terms in self.groups.items():
            noisy = self.cfg[group].enable_noise
            scale = self._noise_scale[group]
            parts = []
            for term, tc in terms:
                key = self._memo_keys[id(term)]
                if key is not None and key in memo:
                    x = memo[key]
                else:
                    x = term().reshape(self.env.num_envs, -1).float()
                    if key is not None:
                        memo[key] = x
                if noisy and tc.noise > 0.0:
                    x = x + (torch.rand_like(x) * 2.0 - 1.0) * (scale * tc.noise)
                if tc.clip is not None:
                    x = x.clamp(-tc.clip, tc.clip)
                if tc.scale != 1.0:
                    x = x * tc.scale
                parts.append(x)
            out[group] = torch.cat(parts, dim=-1)
        if self._dims is None:
            self._dims = {g: v.shape[-1] for g, v in out.items()}
        return out

    @property
    def group_dims(self) -> dict[str, int]:
        if self._dims is None:
            self.compute()
        return dict(self._dims)

    def term_dims(self, group: str) -> dict[str, int]:
        """Width of each term of a group (for documentation and tests)."""
        return {t.name: t().reshape(self.env.num_envs, -1).shape[-1] for t, _ in self.groups[group]}

    def reset(self, env_ids: torch.Tensor) -> None:
        for terms in self.groups.values():
            for term, _ in terms:
                term.reset(env_ids)
