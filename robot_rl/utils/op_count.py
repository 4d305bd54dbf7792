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


def _caller() -> str:
    """``file:line`` of the innermost robot_rl frame below this module ("other" if none)."""
    frames = [f for f in traceback.extract_stack() if "robot_rl" in f.filename and f.filename != __file__]
    return f"{frames[-1].filename.split('robot_rl/')[-1]}:{frames[-1].lineno}" if frames else "other"


class _Recorder(TorchDispatchMode):
    def __init__(self, where: bool, keep: Callable[[str, tuple, dict], bool] | None = None):
        super().__init__()
        self.ops: collections.Counter = collections.Counter()
        self.where = where
        self.keep = keep  # (op name, args, kwargs) -> record it; None: every kernel-issuing op

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        name = func.__name__.split(".")[0]
        if name not in VIEW_OPS and (self.keep is None or self.keep(name, args, kwargs)):
            self.ops[_caller() if self.where else name] += 1
        return func(*args, **kwargs)


def count_ops(fn: Callable[[], object], by_source_line: bool = False) -> collections.Counter:
    """Run ``fn()`` once and count the kernel-issuing torch operations it dispatches.

    Keys are operation names (``mul``, ``copy_`` ...), or ``file:line`` of the innermost robot_rl
    frame with ``by_source_line`` (slow: a stack walk per operation).
    """
    recorder = _Recorder(by_source_line)
    with recorder:
        fn()
    return recorder.ops


_DATA_SIZED_OPS = frozenset({"nonzero", "masked_select", "_unique2", "unique_dim", "unique_consecutive",
                             "unique_dim_consecutive", "_local_scalar_dense"})
"""Ops whose output size (or Python value) is read from the data: the host waits for the GPU."""

_HOST_READS = ("tolist", "numpy", "cpu")
"""Tensor methods that read memory on the host; on the CPU device they dispatch nothing, so
:func:`capture_breakers` wraps them while it runs."""


def _is_mask(index) -> bool:
    return isinstance(index, torch.Tensor) and index.dtype in (torch.bool, torch.uint8)


def _breaks_capture(name: str, args: tuple, kwargs: dict) -> bool:
    """An op a CUDA graph capture refuses or that syncs with the host:

    - ``index_put_`` of a 0-dim value (a Python scalar, which PyTorch makes on the host and copies to
      the GPU);
    - indexing or index-writing with a boolean mask (``x[mask]``, ``x[mask] = y``: the mask becomes
      indices through ``nonzero``; ``torch.where`` / ``masked_fill_`` do not sync);
    - ops sized by their data: ``nonzero``, ``masked_select``, ``unique``, ``repeat_interleave``
      without ``output_size``, and ``.item()`` / ``bool()`` / ``int()`` of a tensor;
    - a copy from the GPU to the host (``.cpu()``, ``.to("cpu")``).
    """
    if name in ("index", "index_put", "index_put_") and any(_is_mask(i) for i in args[1]):
        return True
    if name in ("index_put", "index_put_"):
        return isinstance(args[2], torch.Tensor) and args[2].dim() == 0
    if name == "repeat_interleave":
        return kwargs.get("output_size") is None
    if name == "_to_copy":
        target = kwargs.get("device")
        return target is not None and torch.device(target).type == "cpu" and args[0].device.type != "cpu"
    return name in _DATA_SIZED_OPS


def capture_breakers(fn: Callable[[], object]) -> collections.Counter:
    """Run ``fn()`` once and count, by ``file:line``, the ops that would stop it from running inside a
    CUDA graph (see :func:`_breaks_capture`) and its host reads (``.tolist()``, ``.numpy()``,
    ``.cpu()``); found on any device, so CPU tests can guard the GPU."""
    recorder = _Recorder(True, keep=_breaks_capture)
    originals = {m: getattr(torch.Tensor, m) for m in _HOST_READS}
    own = {m for m in _HOST_READS if m in vars(torch.Tensor)}  # the rest are inherited from the C base

    def wrap(method):
        def read(self, *args, **kwargs):
            recorder.ops[_caller()] += 1
            with torch.utils._python_dispatch._disable_current_modes():  # count the read once
                return method(self, *args, **kwargs)
        return read

    try:
        for m, method in originals.items():
            setattr(torch.Tensor, m, wrap(method))
        with recorder:
            fn()
    finally:
        for m, method in originals.items():
            if m in own:
                setattr(torch.Tensor, m, method)
            else:
                delattr(torch.Tensor, m)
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
