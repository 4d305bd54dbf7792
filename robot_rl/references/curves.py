"""Phase-parameterised curves: Hermite cubic splines and Bezier polynomials (batched torch).

The phase ``s`` runs over [0, 1] during one step of duration ``T`` [s]; ``d/dt = (1 / T) d/ds``.
"""

from __future__ import annotations

import functools
import math

import torch

__all__ = ["cubic", "bezier", "bezier_derivative"]


def cubic(
    y0: torch.Tensor,
    dy0: torch.Tensor,
    y1: torch.Tensor,
    dy1: torch.Tensor,
    s: torch.Tensor,
    T: torch.Tensor | float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Hermite cubic through ``(y0, dy0)`` at ``s = 0`` and ``(y1, dy1)`` at ``s = 1``.

    Args:
        y0, y1: boundary values [unit of y], broadcastable.
        dy0, dy1: boundary rates per second ``dy/dt`` [unit/s] (not per unit phase).
        s: phase [...] in [0, 1] (not clamped here).
        T: duration of the segment [s], > 0, broadcastable.

    Returns:
        ``(y, dy)``: value and rate per second ``dy/dt`` at ``s``.
    """
    s2 = s * s
    s3 = s2 * s
    h00 = 2 * s3 - 3 * s2 + 1
    h10 = s3 - 2 * s2 + s
    h01 = -2 * s3 + 3 * s2
    h11 = s3 - s2
    d00 = 6 * s2 - 6 * s
    d10 = 3 * s2 - 4 * s + 1
    d01 = -6 * s2 + 6 * s
    d11 = 3 * s2 - 2 * s
    m0 = dy0 * T
    m1 = dy1 * T
    y = h00 * y0 + h10 * m0 + h01 * y1 + h11 * m1
    dy = (d00 * y0 + d10 * m0 + d01 * y1 + d11 * m1) / T
    return y, dy


@functools.lru_cache(maxsize=64)
def _binomials(n: int, dtype: torch.dtype, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """(k, C(n, k)) for k = 0..n, cached per device so the batched step makes no host->device copies."""
    k = torch.arange(n + 1, dtype=dtype, device=device)
    binom = torch.tensor([math.comb(n, i) for i in range(n + 1)], dtype=dtype, device=device)
    return k, binom


def _bernstein(n: int, s: torch.Tensor) -> torch.Tensor:
    """Bernstein basis of degree ``n`` at ``s`` [...] -> [..., n + 1]."""
    k, binom = _binomials(n, s.dtype, s.device)
    s_ = s.unsqueeze(-1)
    return binom * s_**k * (1 - s_) ** (n - k)


def bezier(ctrl: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
    """Bezier polynomial of degree ``n`` with control points ``ctrl`` [..., n + 1] at phase ``s`` [...].

    ``y(s) = sum_k C(n, k) s^k (1 - s)^(n - k) ctrl_k``; ``ctrl`` and ``s`` broadcast over leading dims.
    """
    n = ctrl.shape[-1] - 1
    return (_bernstein(n, s) * ctrl).sum(-1)


def bezier_derivative(ctrl: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
    """Phase derivative ``dy/ds`` of :func:`bezier` (divide by the step duration for ``d/dt``).

    ``dy/ds = n sum_k (ctrl_{k+1} - ctrl_k) B_k^{n-1}(s)``; zero for a degree-0 curve.
    """
    n = ctrl.shape[-1] - 1
    if n == 0:
        return torch.zeros(torch.broadcast_shapes(ctrl.shape[:-1], s.shape), dtype=s.dtype, device=s.device)
    return n * bezier(ctrl[..., 1:] - ctrl[..., :-1], s)
