"""Sampling the Gaussian policy without a host read.

rsl-rl's ``GaussianDistribution.sample`` calls ``torch.distributions.Normal.sample``, which is
``torch.normal(mean, std)`` with a tensor ``std``. On CUDA that op checks ``std >= 0`` by reading a
reduction back to the host: two host syncs per env step (the benchmark's host-sync census counted
48 per 24-step iteration at ``normal.py:80``), each one draining the GPU queue before the env step
can be launched behind it, and an illegal operation inside a CUDA-graph capture (it invalidated
the capture of ``agent.graphed_act`` on the H100, 2026-12-13).

``mean + std * eps`` with ``eps`` from the in-place ``normal_()`` (what ``Normal.rsample`` does) is
the same distribution without the check; the std is clamped to a positive range by rsl-rl before
it gets here, so the check has nothing to catch. GraphedPPO installs it on its actor, and the
trainer on rsl-rl's own PPO (``agent.graphed_update=false``, multi-GPU runs). Measured on an H100
(docs/benchmarks.md, eighth session): host syncs per iteration 53 -> 5, 382 k -> 405 k env steps/s.
"""

from __future__ import annotations

import types

import torch
from rsl_rl.modules.distribution import GaussianDistribution
from torch import nn


def _sample_without_host_read(distribution) -> torch.Tensor:
    """[num_envs, num_actions] one draw from the current Normal, no grad (as ``Normal.sample``)."""
    with torch.no_grad():
        return distribution._distribution.rsample()


def make_sampling_host_free(actor: nn.Module) -> bool:
    """Replace the sampling of ``actor``'s Gaussian output distribution (rsl-rl's
    ``GaussianDistribution`` or its state-dependent variant) by the host-free draw. Returns whether
    it did; an actor with another distribution (or none) is left alone."""
    distribution = getattr(actor, "distribution", None)
    if not isinstance(distribution, GaussianDistribution):  # the heteroscedastic one included
        return False
    distribution.sample = types.MethodType(_sample_without_host_read, distribution)
    return True
