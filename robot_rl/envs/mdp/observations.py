"""Observation terms ``f(env) -> [num_envs, d]``; scale, noise and clip come from the group config."""

from __future__ import annotations

import torch

from robot_rl.envs.managers.terms import register_term
from robot_rl.utils.math import yaw_from_quat


@register_term("obs")
def base_ang_vel(env) -> torch.Tensor:
    """Pelvis angular velocity in the pelvis frame [rad/s], ``[N, 3]``."""
    return env.robot.root_ang_vel_b


@register_term("obs")
def base_lin_vel(env) -> torch.Tensor:
    """Pelvis linear velocity in the pelvis frame [m/s], ``[N, 3]`` (privileged)."""
    return env.robot.root_lin_vel_b


@register_term("obs")
def projected_gravity(env) -> torch.Tensor:
    """Gravity direction in the pelvis frame, ``[N, 3]``."""
    return env.robot.projected_gravity_b


@register_term("obs")
def velocity_command(env) -> torch.Tensor:
    """Commanded (v_x, v_y, yaw rate), ``[N, 3]``."""
    return env.command_manager.command


@register_term("obs")
def joint_pos_rel(env) -> torch.Tensor:
    """Joint angles minus the default pose [rad], ``[N, 21]``."""
    return env.robot.joint_pos - env.robot.default_joint_pos


@register_term("obs")
def joint_vel(env) -> torch.Tensor:
    """Joint velocities [rad/s], ``[N, 21]``."""
    return env.robot.joint_vel


@register_term("obs")
def last_action(env) -> torch.Tensor:
    """The previous policy action, ``[N, 21]``."""
    return env.action_manager.action


@register_term("obs")
def height_scan(env) -> torch.Tensor:
    """11 x 11 yaw-aligned height scan under the pelvis (sensor z - hit z - 0.5, clipped), ``[N, 121]``."""
    return env.terrain.height_scan(env.robot.root_pos_w, yaw_from_quat(env.robot.root_quat_w))


@register_term("obs")
def foot_contacts(env) -> torch.Tensor:
    """Left/right sole in contact (0/1), ``[N, 2]`` (privileged)."""
    return env.robot.contact_flags()[:, :2].float()


@register_term("obs")
def foot_lin_vel(env) -> torch.Tensor:
    """Midsole linear velocities, world [m/s], ``[N, 6]`` (privileged)."""
    return env.robot.foot_vel_w()[0].reshape(env.num_envs, 6)


@register_term("obs")
def reference_phase(env) -> torch.Tensor:
    """sin and cos of 2 pi times the planner's step phase, ``[N, 2]`` (privileged)."""
    return env.reference.phase_features()


@register_term("obs")
def reference_stone_deltas(env) -> torch.Tensor:
    """Next-minus-current and after-next-minus-next foothold xyz [m], ``[N, 6]`` (privileged)."""
    return env.reference.stone_deltas()


@register_term("obs")
def reference_outputs(env) -> torch.Tensor:
    """Actual and desired outputs and their rates, ``[N, 84]`` (critic)."""
    return env.reference.output_features()
