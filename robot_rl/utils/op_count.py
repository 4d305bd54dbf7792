"""Count the torch operations a piece of env code issues: a device-free proxy for its kernel launches.

On the GPU every counted operation is at least one kernel, and inside a CUDA graph a small kernel
still costs a few microseconds; a section's count times that is a floor under its time. Counting
runs on any device (the CPU tests use it as a budget), and a count that grows with the number of
worlds reveals a Python loop over worlds.
"""

from __future__ import annotations

import collections
import traceback
from collections.abc import Callable

import torch
from torch.utils._python_dispatch import TorchDispatchMode

VIEW_OPS = frozenset({
    "view", "as_strided", "empty", "empty_strided", "_reshape_alias", "expand", "unsqueeze", "squeeze",
    "select", "slice", "t", "transpose", "permute", "detach", "alias", "unbind", "split", "narrow",
    "reshape", "_unsafe_view", "split_with_sizes", "lift_fresh", "resolve_conj", "resolve_neg",
})
"""Operations that only make tensor metadata (no kernel on the GPU); not counted."""


class _Recorder(TorchDispatchMode):
    def __init__(self, where: bool, keep: Callable[[str, tuple], bool] | None = None):
        super().__init__()
        self.ops: collections.Counter = collections.Counter()
        self.where = where
        self.keep = keep  # (op name, args) -> record it; None: every kernel-issuing op

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        name = func.__name__.split(".")[0]
        if name not in VIEW_OPS and (self.keep is None or self.keep(name, args)):
            key = name
            if self.where:
                frames = [f for f in traceback.extract_stack() if "robot_rl" in f.filename and f.filename != __file__]
                key = f"{frames[-1].filename.split('robot_rl/')[-1]}:{frames[-1].lineno}" if frames else "other"
            self.ops[key] += 1
        return func(*args, **(kwargs or {}))


def count_ops(fn: Callable[[], object], by_source_line: bool = False) -> collections.Counter:
    """Run ``fn()`` once and count the kernel-issuing torch operations it dispatches.

    Keys are operation names (``mul``, ``copy_`` ...), or ``file:line`` of the innermost robot_rl
    frame with ``by_source_line`` (slow: a stack walk per operation).
    """
    recorder = _Recorder(by_source_line)
    with recorder:
        fn()
    return recorder.ops


def _breaks_capture(name: str, args: tuple) -> bool:
    """An op a CUDA graph capture refuses or that syncs with the host: ``index_put_`` of a 0-dim value
    (a Python scalar, which PyTorch makes on the host and copies to the GPU), ``nonzero``, ``.item()``."""
    if name in ("index_put", "index_put_"):
        return isinstance(args[2], torch.Tensor) and args[2].dim() == 0
    return name in ("nonzero", "_local_scalar_dense")


def capture_breakers(fn: Callable[[], object]) -> collections.Counter:
    """Run ``fn()`` once and count, by ``file:line``, the ops that would stop it from running inside a
    CUDA graph (see :func:`_breaks_capture`); found on any device, so CPU tests can guard the GPU."""
    recorder = _Recorder(True, keep=_breaks_capture)
    with recorder:
        fn()
    return recorder.ops


def step_sections(env) -> dict[str, Callable[[], object]]:
    """The fixed-shape sections of a ``ManagerBasedRLEnv`` step, by name, as callables to count.

    The planner update (part of ``post_physics``) is listed on its own when the task has one; the
    masked-reset section needs ``env.masked_resets`` (``cfg.masked_resets=True`` on the CPU).
    """
    sections: dict[str, Callable[[], object]] = {}
    if env.reference is not None:
        sections["planner"] = env.reference.update
    sections.update(post_physics=env._post_physics, observations=env._observe)
    if env.masked_resets:
        sections["masked_resets"] = env._reset_masked
    return sections
