"""Curriculum terms: env settings that change with training progress (IsaacLab's curriculum manager).

A term is a function ``f(env, **params) -> float`` called once per env step, before the physics, on
the host: it reads ``env.common_step_counter`` (env steps since training started; restored from the
checkpoint's iteration when a run resumes) and writes the setting it controls in place, so that the
captured graphs see the new value with no re-capture. The value it returns is logged as
``Curriculum/<name>``. The terrain level curriculum is per world and per episode and lives in the
terrain manager (``LevelCfg``).
"""

from __future__ import annotations

from dataclasses import dataclass

from robot_rl.envs.managers.terms import Term, TermCfg


@dataclass
class CurriculumTermCfg(TermCfg):
    """One curriculum term (``func`` registered under kind 'curriculum', see ``mdp/curriculums.py``)."""


class CurriculumManager:
    """Calls every curriculum term once per env step; keeps the last values for the log."""

    def __init__(self, cfg: dict[str, CurriculumTermCfg], env):
        self.terms = [Term("curriculum", name, tc, env) for name, tc in cfg.items()]
        self.values: dict[str, float] = {}
        self.update()

    def update(self) -> None:
        for term in self.terms:
            self.values[term.name] = float(term())

    def log(self) -> dict[str, float]:
        return {f"Curriculum/{name}": v for name, v in self.values.items()}
