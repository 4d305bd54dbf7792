"""Reward terms ``f(env, **params) -> [num_envs]`` (unweighted; the reward manager applies weights).

The end-to-end baseline uses the Unitree RL Lab G1 velocity terms (numbers page, "Baseline");
the CLF terms of the proposed method live in ``robot_rl.rewards``.
"""

from __future__ import annotations

import torch

from robot_rl.envs.managers.terms import register_term
from robot_rl.envs.mdp._select import constant, joint_indices
from robot_rl.utils.math import rotate_into_yaw_frame, yaw_from_quat


def _sq(x: torch.Tensor) -> torch.Tensor:
    return torch.sum(torch.square(x), dim=-1)


@register_term("reward")
def track_lin_vel_xy_exp(env, std: float = 0.5) -> torch.Tensor:
    """exp(-||cmd_xy - v_xy||^2 / std^2), velocity in the yaw-aligned frame."""
    v = rotate_into_yaw_frame(env.robot.root_lin_vel_w, yaw_from_quat(env.robot.root_quat_w))
    return torch.exp(-_sq(env.command_manager.command[:, :2] - v[:, :2]) / std**2)


@register_term("reward")
def track_ang_vel_z_exp(env, std: float = 0.5) -> torch.Tensor:
    """exp(-(cmd_yaw - w_z)^2 / std^2)."""
    return torch.exp(-torch.square(env.command_manager.command[:, 2] - env.robot.root_ang_vel_b[:, 2]) / std**2)


@register_term("reward")
def alive(env) -> torch.Tensor:
    """1 every step."""
    return torch.ones(env.num_envs, device=env.device)


@register_term("reward")
def lin_vel_z_l2(env) -> torch.Tensor:
    """Vertical pelvis velocity squared [m^2/s^2]."""
    return torch.square(env.robot.root_lin_vel_b[:, 2])


@register_term("reward")
def ang_vel_xy_l2(env) -> torch.Tensor:
    """Roll and pitch rate squared."""
    return _sq(env.robot.root_ang_vel_b[:, :2])


@register_term("reward")
def joint_vel_l2(env) -> torch.Tensor:
    return _sq(env.robot.joint_vel)


@register_term("reward")
def joint_acc_l2(env) -> torch.Tensor:
    return _sq(env.robot.joint_acc)


@register_term("reward")
def joint_torques_l2(env) -> torch.Tensor:
    """Sum of squared actuator torques [N^2 m^2]."""
    return _sq(env.robot.joint_torque)


@register_term("reward")
def action_rate_l2(env) -> torch.Tensor:
    return _sq(env.action_manager.action - env.action_manager.prev_action)


@register_term("reward")
def joint_pos_limits(env, soft_ratio: float = 0.9) -> torch.Tensor:
    """Sum of how far joints are outside the central ``soft_ratio`` of their range [rad]."""
    lim = env.robot.joint_limits
    mid, half = lim.mean(-1), 0.5 * (lim[:, 1] - lim[:, 0]) * soft_ratio
    q = env.robot.joint_pos
    return torch.sum((q - (mid + half)).clamp_min(0.0) + ((mid - half) - q).clamp_min(0.0), dim=-1)


@register_term("reward")
def energy(env) -> torch.Tensor:
    """Mechanical power sum |tau * qdot| [W]."""
    return torch.sum(torch.abs(env.robot.joint_torque * env.robot.joint_vel), dim=-1)


@register_term("reward")
def joint_deviation_l1(env, joints: list[str]) -> torch.Tensor:
    """Sum |q - q_default| over the joints matching the regex patterns ``joints``."""
    ids = joint_indices(env, joints)
    return torch.sum(torch.abs(env.robot.joint_pos[:, ids] - env.robot.default_joint_pos[ids]), dim=-1)


@register_term("reward")
def flat_orientation_l2(env) -> torch.Tensor:
    """Squared horizontal components of the projected gravity."""
    return _sq(env.robot.projected_gravity_b[:, :2])


@register_term("reward")
def base_height_l2(env, target: float = 0.78) -> torch.Tensor:
    """(pelvis height above the lower midsole - target)^2 [m^2]."""
    height = env.robot.root_pos_w[:, 2] - env.robot.foot_pos_w[:, :, 2].min(dim=-1).values
    return torch.square(height - target)


@register_term("reward")
def gait_phase_contact(env, period: float = 0.8, offsets: tuple[float, float] = (0.0, 0.5),
                       stance_ratio: float = 0.55) -> torch.Tensor:
    """Number of feet whose contact matches a clock gait (stance while phase < stance_ratio).

    Zero for envs commanded to stand still.
    """
    t = env.episode_time_s[:, None]
    phase = torch.remainder(t / period + constant(env, offsets), 1.0)
    should_stance = phase < stance_ratio
    contact = env.robot.contact_flags()[:, :2]
    match = (should_stance == contact).float().sum(dim=-1)
    moving = torch.linalg.vector_norm(env.command_manager.command[:, :2], dim=-1) > 0.1
    return match * moving


@register_term("reward")
def feet_slide(env) -> torch.Tensor:
    """Sum over feet in contact of the horizontal midsole speed [m/s]."""
    v, _ = env.robot.foot_vel_w()
    contact = env.robot.contact_flags()[:, :2].float()
    return torch.sum(torch.linalg.vector_norm(v[..., :2], dim=-1) * contact, dim=-1)


@register_term("reward")
def feet_clearance(env, target_height: float = 0.1, std: float = 0.05, tanh_mult: float = 2.0) -> torch.Tensor:
    """exp(-sum (foot height above terrain - target)^2 * tanh(k |v_xy|) / std): lift moving feet."""
    pos = env.robot.foot_pos_w
    ground = env.terrain.terrain_height_at(pos)
    v, _ = env.robot.foot_vel_w()
    err = torch.square(pos[..., 2] - ground - target_height) * torch.tanh(
        tanh_mult * torch.linalg.vector_norm(v[..., :2], dim=-1))
    return torch.exp(-err.sum(dim=-1) / std)


@register_term("reward")
def undesired_contacts(env) -> torch.Tensor:
    """Number of non-sole robot parts (torso, other links) touching the terrain."""
    return env.robot.contact_flags()[:, 2:].float().sum(dim=-1)


@register_term("reward")
class termination_penalty:
    """1 on the step where one of the named termination terms ends the episode, else 0 [num_envs].

    Not one of PLANC's terms: PLANC's rewards are positive per step and it has no termination
    penalty, so a world that stands still until ``stalled`` ends its episode keeps the reward of
    those seconds (the shipped student does this above deep stair risers, docs/training.md). Give
    it a negative weight; like every term it is multiplied by the control step, so a weight of
    ``-W`` costs ``W * step_dt`` once per ending. Termination terms are computed before rewards in
    a step, so this reads the current step's.
    """

    def __init__(self, env, terms: tuple[str, ...] | list[str] = ("stalled",)):
        names = env.termination_manager.values
        if not terms:
            raise ValueError("termination_penalty: name at least one termination term in 'terms'")
        unknown = [t for t in terms if t not in names]
        if unknown:
            raise ValueError(f"termination_penalty: no termination term {unknown}; the env has {sorted(names)}")
        self._flags = [names[t] for t in terms]  # live buffers, refreshed in place every step

    def __call__(self, env) -> torch.Tensor:
        hit = self._flags[0].clone()
        for flag in self._flags[1:]:
            hit |= flag
        return hit.float()
