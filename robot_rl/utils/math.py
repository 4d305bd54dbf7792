"""Batched rotation helpers on torch tensors, shared by the env, the references and the tools.

Quaternions are ``[..., 4]`` in MuJoCo's (w, x, y, z) order, body -> world. Euler angles are
Z-Y-X (yaw, then pitch, then roll): ``R = Rz(yaw) Ry(pitch) Rx(roll)``. All functions broadcast
over leading dimensions and keep the input dtype and device.
"""

from __future__ import annotations

import math

import torch


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors ``v [..., 3]`` by unit quaternions ``q [..., 4]`` (body -> world)."""
    w, xyz = q[..., :1], q[..., 1:]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v + w * t + torch.cross(xyz, t, dim=-1)


def quat_rotate_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors ``v [..., 3]`` by the inverse of ``q [..., 4]`` (world -> body)."""
    w, xyz = q[..., :1], q[..., 1:]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v - w * t + torch.cross(xyz, t, dim=-1)


def yaw_from_quat(q: torch.Tensor) -> torch.Tensor:
    """Heading angle [rad] ``[...]`` of quaternions ``[..., 4]``."""
    w, x, y, z = q.unbind(-1)
    return torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def wrap_to_pi(angle: torch.Tensor) -> torch.Tensor:
    """Wrap angles [rad] into [-pi, pi)."""
    return torch.remainder(angle + math.pi, 2.0 * math.pi) - math.pi


def quat_to_matrix(quat: torch.Tensor) -> torch.Tensor:
    """Rotation matrix [..., 3, 3] (body -> world) of unit quaternions ``quat`` [..., 4] = (w, x, y, z)."""
    q = quat / torch.linalg.vector_norm(quat, dim=-1, keepdim=True)
    w, x, y, z = q.unbind(-1)
    r00 = 1 - 2 * (y * y + z * z)
    r01 = 2 * (x * y - w * z)
    r02 = 2 * (x * z + w * y)
    r10 = 2 * (x * y + w * z)
    r11 = 1 - 2 * (x * x + z * z)
    r12 = 2 * (y * z - w * x)
    r20 = 2 * (x * z - w * y)
    r21 = 2 * (y * z + w * x)
    r22 = 1 - 2 * (x * x + y * y)
    return torch.stack(
        (torch.stack((r00, r01, r02), -1), torch.stack((r10, r11, r12), -1), torch.stack((r20, r21, r22), -1)),
        -2,
    )


def euler_zyx_from_quat(quat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(roll, pitch, yaw) [rad] of unit quaternions [..., 4] (w, x, y, z), Z-Y-X convention.

    roll, yaw in [-pi, pi]; pitch in [-pi/2, pi/2].
    """
    q = quat / torch.linalg.vector_norm(quat, dim=-1, keepdim=True)
    w, x, y, z = q.unbind(-1)
    roll = torch.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = torch.asin(torch.clamp(2 * (w * y - z * x), -1.0, 1.0))
    yaw = torch.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def euler_zyx_rates(quat: torch.Tensor, angvel_w: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Time derivatives (roll_dot, pitch_dot, yaw_dot) [rad/s] of the Z-Y-X Euler angles.

    Args:
        quat: orientation [..., 4] (w, x, y, z), body -> world.
        angvel_w: angular velocity [..., 3] in the world frame [rad/s].

    Uses the exact kinematic map from the body-frame angular velocity ``w_b = R^T w_w``:
    ``yaw_dot = (w_y sin(roll) + w_z cos(roll)) / cos(pitch)``,
    ``pitch_dot = w_y cos(roll) - w_z sin(roll)``, ``roll_dot = w_x + yaw_dot sin(pitch)``.
    ``cos(pitch)`` is kept away from 0 (gimbal lock, |pitch| -> pi/2) by a floor of 1e-6.
    """
    roll, pitch, _ = euler_zyx_from_quat(quat)
    return _euler_rates(quat, angvel_w, roll, pitch)


def euler_zyx_with_rates(quat: torch.Tensor, angvel_w: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """``(rpy, rpy_dot)``, each [..., 3]: :func:`euler_zyx_from_quat` and :func:`euler_zyx_rates` in one pass.

    Stack several frames along a leading dim (e.g. ``[N, 3, 4]``) to get them all from one set of
    kernels: the planner calls this every control step.
    """
    roll, pitch, yaw = euler_zyx_from_quat(quat)
    rates = _euler_rates(quat, angvel_w, roll, pitch)
    return torch.stack((roll, pitch, yaw), -1), torch.stack(rates, -1)


def _euler_rates(quat, angvel_w, roll, pitch) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    w_b = quat_rotate_inverse(quat / torch.linalg.vector_norm(quat, dim=-1, keepdim=True), angvel_w)
    wx, wy, wz = w_b.unbind(-1)
    cp = torch.cos(pitch)
    cp = torch.where(cp.abs() < 1e-6, torch.full_like(cp, 1e-6), cp)
    sr, cr = torch.sin(roll), torch.cos(roll)
    yaw_dot = (wy * sr + wz * cr) / cp
    pitch_dot = wy * cr - wz * sr
    roll_dot = wx + yaw_dot * torch.sin(pitch)
    return roll_dot, pitch_dot, yaw_dot


def rotate_into_yaw_frame(vec_w: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Express world vectors [..., 3] in the frame rotated by ``yaw`` [...] about world z (``Rz(yaw)^T v``)."""
    c, s = torch.cos(yaw), torch.sin(yaw)
    vx, vy, vz = vec_w.unbind(-1)
    return torch.stack((c * vx + s * vy, -s * vx + c * vy, vz), -1)
