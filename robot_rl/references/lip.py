"""Sagittal linear inverted pendulum (LIP): closed forms used by the stepping planner.

State ``x = (p, L)``: ``p`` [m] is the CoM position relative to the stance foot along the walking
direction, ``L`` [m^2/s] the mass-normalised angular momentum about the stance foot (the y component of
``(r_com - r_foot) x v_com`` plus the centroidal part divided by the mass; positive when walking
forward). Dynamics (paper eq. 1):

    dp/dt = L / z0,        dL/dt = g p,        lambda = sqrt(g / z0).

Every function is batched: tensors broadcast over arbitrary leading dims, float32 and float64 work,
and ``z0`` / ``g`` may be Python floats or tensors broadcastable with the state (for the
slope-corrected height ``z~ = z0 - (h_des / l_des) p0``).
"""

from __future__ import annotations

import math

import torch

__all__ = [
    "lip_propagate",
    "orbital_energy",
    "step_time",
    "impact_momentum",
    "vertical_velocity_target",
]

Scalar = float | torch.Tensor


def _sqrt(x: Scalar) -> Scalar:
    # Python floats stay Python floats: no scalar host->device copies inside a batched step.
    return torch.sqrt(x) if isinstance(x, torch.Tensor) else math.sqrt(x)


def _cosh_sinh(x: Scalar) -> tuple[Scalar, Scalar]:
    if isinstance(x, torch.Tensor):
        return torch.cosh(x), torch.sinh(x)
    return math.cosh(x), math.sinh(x)


def lip_propagate(
    p0: torch.Tensor, L0: torch.Tensor, t: Scalar, z0: Scalar, g: Scalar = 9.81
) -> tuple[torch.Tensor, torch.Tensor]:
    """Closed-form LIP solution after time ``t``.

    Args:
        p0: CoM position relative to the stance foot [m], shape [...].
        L0: mass-normalised angular momentum about the stance foot [m^2/s], shape [...].
        t: elapsed time [s], broadcastable (may be negative: backward in time).
        z0: pendulum height [m], broadcastable.
        g: gravity [m/s^2].

    Returns:
        ``(p, L)`` at time ``t``:
        ``p = cosh(lam t) p0 + sinh(lam t) L0 / (lam z0)``,
        ``L = cosh(lam t) L0 + lam z0 sinh(lam t) p0``.
    """
    lam = _sqrt(g / z0)
    c, s = _cosh_sinh(lam * t)
    p = c * p0 + s * L0 / (lam * z0)
    L = c * L0 + lam * z0 * s * p0
    return p, L


def orbital_energy(p: torch.Tensor, L: torch.Tensor, z0: Scalar, g: Scalar = 9.81) -> torch.Tensor:
    """Orbital energy ``E = (L / z0)^2 - (g / z0) p^2`` [m^2/s^2] (no factor 1/2); conserved by the LIP."""
    return (L / z0) ** 2 - (g / z0) * p**2


def step_time(
    p0: torch.Tensor,
    L0: torch.Tensor,
    p_des: torch.Tensor | float,
    z0: Scalar,
    g: Scalar = 9.81,
    t_min: float = 0.2,
    t_max: float = 0.5,
    t_unreachable: float | None = None,
) -> torch.Tensor:
    """Time [s] for the LIP to first reach ``p(T) = p_des`` from ``(p0, L0)``, clamped to [t_min, t_max].

    With ``a = p0``, ``b = L0 / (lam z0)`` and ``w = exp(lam T)`` the condition
    ``a cosh(lam T) + b sinh(lam T) = p_des`` is the quadratic ``(a + b) w^2 - 2 p_des w + (a - b) = 0``.
    Both roots are formed in the cancellation-free way (``q = p_des + sign(p_des) sqrt(D)``,
    ``w1 = q / (a + b)``, ``w2 = (a - b) / q``, ``D = p_des^2 - a^2 + b^2 = p_des^2 + E / lam^2``);
    a root counts if it is finite and ``w >= 1`` (``T >= 0``); the smallest such ``T`` is the first crossing.

    Returns ``t_max`` where the crossing is later than ``t_max`` (target too far), ``t_min`` where it
    is reached before ``t_min``, and where the target is never reached (``D < 0``, moving away, or NaN
    inputs) ``t_unreachable`` (clamped into the bounds too), or ``t_min`` when that is None (the
    paper's rule). Shape: broadcast of the inputs.
    """
    if not isinstance(p_des, torch.Tensor):
        p_des = torch.full_like(p0, p_des)
    lam = _sqrt(g / z0)
    a = p0
    b = L0 / (lam * z0)
    a, b, p_des = torch.broadcast_tensors(a, b, p_des)
    disc = p_des * p_des - a * a + b * b
    root = torch.sqrt(torch.clamp(disc, min=0.0))
    sign = torch.where(p_des >= 0, torch.ones_like(p_des), -torch.ones_like(p_des))
    q = p_des + sign * root
    w1 = q / (a + b)
    w2 = (a - b) / q
    inf = torch.full_like(a, float("inf"))

    def _time(w: torch.Tensor) -> torch.Tensor:
        ok = torch.isfinite(w) & (w >= 1.0) & (disc >= 0)
        safe_w = torch.where(ok, w, torch.ones_like(w))
        return torch.where(ok, torch.log(safe_w) / lam, inf)

    T = torch.minimum(_time(w1), _time(w2))
    fallback = t_min if t_unreachable is None else t_unreachable
    T = torch.where(torch.isfinite(T), T, torch.full_like(T, fallback))
    return torch.clamp(T, t_min, t_max)


def impact_momentum(
    L_minus: torch.Tensor,
    x_sw: torch.Tensor,
    z_sw: torch.Tensor,
    zdot_minus: torch.Tensor,
    xdot_minus: torch.Tensor,
) -> torch.Tensor:
    """Angular momentum about the new stance foot after impact (paper eq. 7) [m^2/s].

    ``L+ = L- + x_sw zdot- - z_sw xdot-``, with ``(x_sw, z_sw)`` [m] the swing foot (new contact point)
    relative to the old stance foot and ``(xdot-, zdot-)`` [m/s] the CoM velocity just before impact.
    This is exact for the change of reference point of ``(r - c) x m v`` (velocity continuous).
    """
    return L_minus + x_sw * zdot_minus - z_sw * xdot_minus


def vertical_velocity_target(
    L_des: torch.Tensor,
    L_minus: torch.Tensor,
    h_des: torch.Tensor,
    xdot_minus: torch.Tensor,
    l_des: torch.Tensor,
    u_max: float = 1.0,
) -> torch.Tensor:
    """Pre-impact vertical CoM velocity [m/s] that makes the impact map give ``L+ = L_des`` (paper eq. 8).

    ``u_des = (L_des - L- + h_des xdot-) / l_des``, with ``l_des`` / ``h_des`` [m] the next foothold
    relative to the stance foot. Clipped to ``[-u_max, u_max]``; 0 where ``l_des <= 0``, ``l_des`` is
    NaN, or the result is not finite.
    """
    ok_l = l_des > 0
    safe_l = torch.where(ok_l, l_des, torch.ones_like(l_des))
    u = (L_des - L_minus + h_des * xdot_minus) / safe_l
    ok = ok_l & torch.isfinite(u)
    u = torch.where(ok, u, torch.zeros_like(u))
    return torch.clamp(u, -u_max, u_max)
