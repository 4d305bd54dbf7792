"""Joint selection by name patterns, resolved once per term and cached on the env."""

from __future__ import annotations

import re

import torch


def joint_indices(env, patterns: list[str] | tuple[str, ...]) -> torch.Tensor:
    """Indices into the 21 actuated joints whose names fully match any regex in ``patterns``."""
    key = ("joint_indices", tuple(patterns))
    cache = env.__dict__.setdefault("_term_cache", {})
    if key not in cache:
        names = env.robot.joint_names
        ids = [i for i, n in enumerate(names) if any(re.fullmatch(p, n) for p in patterns)]
        if not ids:
            raise ValueError(f"no joint matches {list(patterns)}; joints are {list(names)}")
        cache[key] = torch.tensor(ids, device=env.device)
    return cache[key]


def constant(env, values, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """A device tensor of ``values``, built once per env and reused.

    Terms run inside captured CUDA graphs, where a host-to-device copy (``torch.tensor(...,
    device='cuda')``) is not allowed; the first (eager, warm-up) call builds the tensor.
    """
    key = ("constant", tuple(values), dtype)
    cache = env.__dict__.setdefault("_term_cache", {})
    if key not in cache:
        cache[key] = torch.tensor(values, device=env.device, dtype=dtype)
    return cache[key]
