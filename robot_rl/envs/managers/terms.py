"""Term configuration and resolution shared by every manager.

A term is either a function ``f(env, **params) -> Tensor[num_envs, ...]`` or a class whose
instances are built as ``cls(env, **params)``, are callable the same way, and may define
``reset(env_ids)``. Terms are named in configs by a short registered name (``"lin_vel_tracking"``)
or by a full import path (``"package.module:function"``), so yaml files can refer to them.
"""

from __future__ import annotations

import difflib
import importlib
import inspect
from dataclasses import dataclass, field
from typing import Any, Callable

_REGISTRY: dict[str, dict[str, Callable]] = {}


def register_term(kind: str, name: str | None = None):
    """Decorator adding a term function or class to the registry of ``kind`` ('reward', 'obs', ...)."""

    def deco(obj):
        _REGISTRY.setdefault(kind, {})[name or obj.__name__] = obj
        return obj

    return deco


def _load_builtin_terms() -> None:
    # importing the mdp modules runs their @register_term decorators
    importlib.import_module("robot_rl.envs.mdp")


def resolve_term(kind: str, func: str) -> Callable:
    """Find a term by registered short name or ``module:attr`` path; errors list what exists."""
    if ":" in func:
        module_name, attr = func.split(":", 1)
        try:
            return getattr(importlib.import_module(module_name), attr)
        except (ImportError, AttributeError) as err:
            raise ValueError(f"cannot import {kind} term '{func}': {err}") from err
    _load_builtin_terms()
    table = _REGISTRY.get(kind, {})
    if func not in table:
        close = difflib.get_close_matches(func, table, n=1)
        hint = f" Did you mean '{close[0]}'?" if close else ""
        raise ValueError(f"unknown {kind} term '{func}'.{hint} Registered {kind} terms: {sorted(table)}")
    return table[func]


@dataclass
class TermCfg:
    """A term: what to call and with which keyword parameters."""

    func: str = ""
    """Registered term name or ``module:attr`` import path."""

    params: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments passed to the term."""


class Term:
    """A resolved, bound term: calls ``func(env, **params)`` or a class instance built once."""

    def __init__(self, kind: str, name: str, cfg: TermCfg, env):
        self.name = name
        self.cfg = cfg
        target = resolve_term(kind, cfg.func)
        self.stateless = not inspect.isclass(target)
        """True for plain functions: same inputs, same output within a step (safe to share)."""
        if inspect.isclass(target):
            self._callable = target(env, **cfg.params)
            self._params: dict[str, Any] = {}
        else:
            self._callable = target
            self._params = dict(cfg.params)
            _check_params(target, self._params, kind, name)
        self._env = env

    def __call__(self):
        return self._callable(self._env, **self._params)

    def reset(self, env_ids) -> None:
        reset = getattr(self._callable, "reset", None)
        if reset is not None:
            reset(env_ids)


def _check_params(func: Callable, params: dict[str, Any], kind: str, name: str) -> None:
    sig = inspect.signature(func)
    accepted = [p for p in list(sig.parameters)[1:]]
    has_var_kw = any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values())
    unknown = [k for k in params if k not in accepted]
    if unknown and not has_var_kw:
        raise ValueError(f"{kind} term '{name}' ({func.__name__}) got unknown params {unknown}; "
                         f"it accepts {accepted}")


def fill_rows(buf, env_ids, value) -> None:
    """Set the rows ``env_ids`` of ``buf`` [N, ...] to ``value``.

    ``env_ids`` is a ``[k]`` long tensor (eager resets) or a ``[N]`` bool mask (masked resets,
    which must stay free of host syncs: boolean indexing would call ``nonzero``).
    """
    import torch

    if isinstance(env_ids, torch.Tensor) and env_ids.dtype == torch.bool:
        buf.masked_fill_(env_ids.view(-1, *([1] * (buf.dim() - 1))), value)
    else:
        buf[env_ids] = value
