"""CLF and holonomic reward terms (numbers page "Rewards"); pure tensor functions, unweighted.

Weights (+10 CLF, -2 CLF decrease, +4 holonomic, +2 holonomic velocity) are applied by the reward
manager. ``V`` / ``Vdot`` come from :class:`robot_rl.references.clf.CLFTracker`, ``P`` from
:func:`robot_rl.references.clf.planc_clf_matrix`.
"""

from __future__ import annotations

import torch

from robot_rl.utils.math import euler_zyx_from_quat, wrap_to_pi

__all__ = [
    "lambda_max",
    "clf_reward_scale",
    "clf_decrease_scale",
    "clf_reward",
    "clf_decrease_penalty",
    "holonomic_position",
    "holonomic_velocity",
    "holonomic_position_error",
    "holonomic_velocity_error",
]


def lambda_max(P: torch.Tensor) -> torch.Tensor:
    """Largest eigenvalue of the symmetric matrix ``P`` [..., n, n] -> [...].

    ``eigvalsh`` synchronises with the host on CUDA: compute the scales once at set-up, not per step.
    """
    return torch.linalg.eigvalsh(P)[..., -1]


def clf_reward_scale(P: torch.Tensor, pos_error: float = 0.3) -> torch.Tensor:
    """``Vm = lambda_max(P) * pos_error^2`` (numbers page: ``pos_error = 0.3``)."""
    return lambda_max(P) * pos_error**2


def clf_decrease_scale(
    P: torch.Tensor, pos_error: float = 0.3, vel_error: float = 0.2, norm_ord: str | int = "fro"
) -> torch.Tensor:
    """``M = 2 ||P|| vel_error pos_error + lambda_max(P) vel_error^2`` (numbers page: 0.3, 0.2).

    ``||P||`` is the Frobenius norm by default (``torch.linalg.matrix_norm``'s default); pass
    ``norm_ord=2`` for the spectral norm (then ``||P|| = lambda_max(P)``).
    """
    return 2.0 * torch.linalg.matrix_norm(P, ord=norm_ord) * vel_error * pos_error + lambda_max(P) * vel_error**2


def clf_reward(V: torch.Tensor, Vm: torch.Tensor | float) -> torch.Tensor:
    """``exp(-min(V, 5 Vm) / Vm)`` in [exp(-5), 1]; ``V`` [N]."""
    return torch.exp(-torch.clamp(V, max=5.0 * Vm) / Vm)


def clf_decrease_penalty(V: torch.Tensor, Vdot: torch.Tensor, M: torch.Tensor | float) -> torch.Tensor:
    """``clip(max(Vdot + V, 0) / M, 0, 1)``: violation of the decrease condition ``Vdot <= -V``; [N]."""
    return torch.clamp(torch.clamp(Vdot + V, min=0.0) / M, 0.0, 1.0)


def holonomic_position(err: torch.Tensor, sigma: float = 0.05) -> torch.Tensor:
    """``exp(-||err||^2 / sigma)`` for the stance-foot pose error ``err`` [N, 5] = [dx, dy, dz, roll, dyaw]."""
    return torch.exp(-(err * err).sum(-1) / sigma)


def holonomic_velocity(err: torch.Tensor, sigma: float = 0.1) -> torch.Tensor:
    """``exp(-||err||^2 / sigma)`` for the stance-foot twist ``err`` [N, 4] = [vx, vy, vz, wz]."""
    return torch.exp(-(err * err).sum(-1) / sigma)


def holonomic_position_error(
    stance_pos_w: torch.Tensor,
    stance_quat_w: torch.Tensor,
    start_pos_w: torch.Tensor,
    start_quat_w: torch.Tensor,
) -> torch.Tensor:
    """Stance midsole pose error [N, 5] = [dx, dy, dz, roll, dyaw] against its pose at the step start.

    ``d* = position - start position`` (world) [m]; ``roll`` is the current Z-Y-X roll [rad] (flat stones);
    ``dyaw`` the yaw change since the step start, wrapped to [-pi, pi). Quaternions are (w, x, y, z).
    """
    roll, _, yaw = euler_zyx_from_quat(stance_quat_w)
    _, _, yaw0 = euler_zyx_from_quat(start_quat_w)
    return torch.cat((stance_pos_w - start_pos_w, roll.unsqueeze(-1), wrap_to_pi(yaw - yaw0).unsqueeze(-1)), -1)


def holonomic_velocity_error(stance_vel_w: torch.Tensor, stance_angvel_w: torch.Tensor) -> torch.Tensor:
    """Stance midsole twist [N, 4] = [v_x, v_y, v_z, w_z] (world frame) that should vanish in stance."""
    return torch.cat((stance_vel_w, stance_angvel_w[..., 2:3]), -1)
