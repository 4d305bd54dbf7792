"""Where a training iteration's time goes, as the device executes it.

``SectionClock`` wraps chosen methods of live objects (the runner's learner, the env and its
simulation) so that each call records a start and an end marker: CUDA events on the GPU (no
synchronisation inside the timed loop, so the work is timed as it runs in training, queued behind
the work before it), wall-clock stamps on the CPU. ``totals()`` then gives seconds per section.

On the GPU a section's span is the stream time between its markers: its own kernels plus any idle
gap while the host had not yet queued them (a section that is slow to launch shows up as its
own time, not as its neighbour's). Nested sections (the env step's parts inside ``env.step``)
are reported on their own and also inside their parent.

    clock = SectionClock(device)
    clock.wrap(runner.alg, "act", "act")
    clock.wrap(env.sim, "step", "physics")
    with clock.timing():
        runner.learn(1)
    clock.totals()  # {"act": 0.012, "physics": 0.13, ..., "total": 0.25}
"""

from __future__ import annotations

import contextlib
import functools
import time
from collections import defaultdict
from typing import Any, Callable

import torch


_CLASS = object()  # marks an attribute that came from the class (restored by deleting the shadow)


class SectionClock:
    """Per-section time of wrapped calls [s]; one instance per measurement."""

    def __init__(self, device: torch.device | str):
        self.device = torch.device(device)
        self._cuda = self.device.type == "cuda"
        self._marks: dict[str, list[tuple[Any, Any]]] = defaultdict(list)
        self._patched: list[tuple[object, str, Any]] = []  # (obj, attr, its own attribute or _CLASS)
        self._total: tuple[Any, Any] | None = None

    def _stamp(self):
        if self._cuda:
            event = torch.cuda.Event(enable_timing=True)
            event.record()
            return event
        return time.perf_counter()

    def wrap(self, obj: object, attr: str, name: str | Callable[..., str]) -> None:
        """Time every call of ``obj.attr`` under ``name`` (or ``name(*args)``: one name per call,
        e.g. the graph name ``env._run`` was given). The instance attribute shadows the method
        until ``restore()``."""
        if not hasattr(obj, attr):
            raise AttributeError(f"{type(obj).__name__} has no attribute {attr!r} to time")
        inner = getattr(obj, attr)
        marks = self._marks

        @functools.wraps(inner)
        def timed(*args, **kwargs):
            start = self._stamp()
            try:
                return inner(*args, **kwargs)
            finally:
                marks[name(*args) if callable(name) else name].append((start, self._stamp()))

        own = vars(obj).get(attr, _CLASS) if hasattr(obj, "__dict__") else _CLASS
        setattr(obj, attr, timed)
        self._patched.append((obj, attr, own))

    def restore(self) -> None:
        """Remove every wrapper (the class's methods show through again)."""
        for obj, attr, own in reversed(self._patched):
            if own is _CLASS:
                delattr(obj, attr)
            else:  # an attribute of the instance itself (e.g. a wrapper someone else set): put it back
                setattr(obj, attr, own)
        self._patched.clear()

    @contextlib.contextmanager
    def timing(self):
        """The measured region: its span is ``totals()["total"]``; wrappers are removed on exit."""
        start = self._stamp()
        try:
            yield self
        finally:
            self._total = (start, self._stamp())
            self.restore()

    def _seconds(self, start, end) -> float:
        return start.elapsed_time(end) / 1e3 if self._cuda else end - start

    def totals(self) -> dict[str, float]:
        """Seconds per section summed over its calls, ``calls/<name>`` counts, and ``total``."""
        if self._cuda:
            torch.cuda.synchronize(self.device)
        out: dict[str, float] = {}
        for name, spans in self._marks.items():
            out[name] = sum(self._seconds(a, b) for a, b in spans)
            out[f"calls/{name}"] = len(spans)
        if self._total is not None:
            out["total"] = self._seconds(*self._total)
        return out
