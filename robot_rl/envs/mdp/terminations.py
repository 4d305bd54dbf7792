"""Termination terms ``f(env, **params) -> [num_envs] bool`` (numbers page, "Terrain and curriculum")."""

from __future__ import annotations

import torch

from robot_rl.envs.managers.terms import fill_rows, register_term


@register_term("termination")
def course_completed(env) -> torch.Tensor:
    """Both midsoles beyond the success line (last stone + 1.2 m). Configured as a time-out."""
    return env.past_goal()


@register_term("termination")
def off_course_lateral(env, half_width: float = 0.375) -> torch.Tensor:
    """Whole-body CoM more than half a stone width from the lane (y = 0)."""
    return env.robot.com_pos_w[:, 1].abs() > half_width


@register_term("termination")
def com_below_feet(env, min_height: float = 0.3) -> torch.Tensor:
    """CoM less than ``min_height`` [m] above the lower midsole (collapsed)."""
    return env.robot.com_pos_w[:, 2] < env.robot.foot_pos_w[:, :, 2].min(dim=-1).values + min_height


@register_term("termination")
def fell_off_course(env, margin: float = 0.3) -> torch.Tensor:
    """A midsole more than ``margin`` [m] below the lowest box top of the world's course (fell into a gap)."""
    lowest_top = env.terrain.table.box_top_z.min(dim=-1).values
    return env.robot.foot_pos_w[:, :, 2].min(dim=-1).values < lowest_top - margin


@register_term("termination")
def torso_contact(env) -> torch.Tensor:
    """The torso touches the terrain."""
    return env.robot.contact_flags()[:, 2]


@register_term("termination")
class stalled:
    """Forward speed below ``min_speed`` [m/s] for ``duration_s`` [s] while commanded to move."""

    def __init__(self, env, min_speed: float = 0.1, duration_s: float = 4.0):
        self.env = env
        self.min_speed = min_speed
        self.duration_s = duration_s
        self.slow_time = torch.zeros(env.num_envs, device=env.device)

    def __call__(self, env) -> torch.Tensor:
        slow = (env.robot.root_lin_vel_w[:, 0].abs() < self.min_speed) & ~env.command_manager.standing
        self.slow_time.copy_(torch.where(slow, self.slow_time + env.step_dt, torch.zeros_like(self.slow_time)))
        return self.slow_time >= self.duration_s

    def reset(self, env_ids: torch.Tensor) -> None:
        fill_rows(self.slow_time, env_ids, 0.0)
