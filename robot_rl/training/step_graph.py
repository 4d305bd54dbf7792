"""One optimisation step captured as a CUDA graph and replayed: the machinery the graphed learners
(``GraphedPPO``, ``GraphedDistillation``) share.

A learner's update runs the same small step many times (PPO: 20 minibatch steps; distillation:
600 gradient steps of two time steps each). Each step is a few hundred small kernels; launched from
Python, the GPU waits for the host between them. Captured once and replayed, the step costs one
launch. The step must read and write only tensors that stay at their addresses (inputs are copied
into static buffers by the caller) and must not read values back to the host or draw random
numbers.

On the CPU the step simply runs. On CUDA it runs eagerly ``WARMUP_STEPS`` times on a side stream
(autograd, cuBLAS and optimiser state are created lazily on first use, and a capture must not be
that first use), is then captured, and replayed from there on. A capture that fails is logged and
the step stays eager, unless it left the CUDA random generator unusable (the rollout samples with
it): then it stops with an error that names the switch to turn off.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable

import torch
from torch import nn

log = logging.getLogger(__name__)

WARMUP_STEPS = 3
"""Eager steps (on a side stream) before the capture (PyTorch's CUDA-graph notes)."""


class CapturedStep:
    """Runs ``step()`` eagerly, then (CUDA) as one captured graph; see the module docstring."""

    def __init__(self, step: Callable[[], None], device: str | torch.device, name: str, switch: str):
        """
        Args:
            step: the work of one step, host-free and RNG-free.
            device: where the step runs; graphs only on CUDA.
            name: what the step is, for log lines ("PPO minibatch step").
            switch: the config key that turns the graphed learner off, for error messages.
        """
        self._step = step
        self._cuda = torch.device(device).type == "cuda"
        self._device = device
        self.name, self.switch = name, switch
        self.graph: torch.cuda.CUDAGraph | None = None
        self.failed = False
        self.error: str | None = None  # why the capture failed (None: not tried, or captured)
        self._eager_steps = 0

    def reset(self) -> None:
        """Forget the graph (the tensors it read were re-allocated): warm up and capture again."""
        self.graph, self._eager_steps, self.failed, self.error = None, 0, False, None

    def __call__(self) -> None:
        if not self._cuda or self.failed:
            self._step()
            return
        if self.graph is not None:
            self.graph.replay()
            return
        if self._eager_steps < WARMUP_STEPS:
            side = torch.cuda.Stream()
            side.wait_stream(torch.cuda.current_stream())
            with torch.cuda.stream(side):
                self._step()
            torch.cuda.current_stream().wait_stream(side)
            self._eager_steps += 1
            return
        graph = torch.cuda.CUDAGraph()
        try:
            with torch.cuda.graph(graph):
                self._step()
        except Exception as err:  # noqa: BLE001 - any capture failure leaves the step eager
            self.failed, self.error = True, f"{type(err).__name__}: {err}"
            del graph
            try:  # a capture that died half-way can leave the CUDA generator unusable for the rollout
                torch.randn(1, device=self._device)
            except RuntimeError as rng_err:
                raise RuntimeError(f"the {self.name}'s CUDA-graph capture failed ({self.error}) and left the "
                                   f"random number generator unusable ({rng_err}); set {self.switch}=false") from err
            log.warning("%s could not be captured as a CUDA graph (%s); running it eagerly", self.name, self.error)
            self._step()
            return
        self.graph = graph
        log.info("%s captured as a CUDA graph", self.name)
        graph.replay()  # the capture recorded this step's work without running it


class HasCapturedStep:
    """For a learner that owns a ``CapturedStep`` as ``self._captured``: what gpu_check reports."""

    _captured: CapturedStep

    @property
    def capture_error(self) -> str | None:
        """Why the step's capture failed (None: not tried yet, or captured)."""
        return self._captured.error

    @property
    def _graph(self) -> torch.cuda.CUDAGraph | None:
        return self._captured.graph


@contextlib.contextmanager
def buffers_kept_in_place(*modules: nn.Module):
    """Module buffers that the body re-assigns (rsl-rl's normaliser does ``self._std = sqrt(var)``)
    are copied back into their original tensors: a captured graph reads those addresses."""
    before = [(m, name, t) for module in modules for m in module.modules() for name, t in m._buffers.items()
              if t is not None]
    yield
    for m, name, old in before:
        new = m._buffers[name]
        if new is not old:
            old.copy_(new)
            m._buffers[name] = old


def portable_optimizer_state(saved: dict) -> dict:
    """A capturable Adam's ``state_dict`` in the form a plain Adam loads (float lr, not capturable)."""
    saved["param_groups"] = [{**g, "lr": float(g["lr"]), "capturable": False, "foreach": None}
                             for g in saved["param_groups"]]
    return saved


def make_optimizer_capturable(optimizer: torch.optim.Optimizer, device: str | torch.device,
                              lr: float | torch.Tensor | None = None) -> None:
    """After ``load_state_dict`` of a portable state: capturable groups again (on CUDA), Adam's step
    counters on the device, and ``lr`` (a device tensor for a learning rate the graph updates)."""
    cuda = torch.device(device).type == "cuda"
    for group in optimizer.param_groups:
        group.update(capturable=cuda, foreach=cuda)
        if lr is not None:
            group["lr"] = lr
    for state in optimizer.state.values():
        if "step" in state:
            state["step"] = state["step"].to(device=device, dtype=torch.float32)
