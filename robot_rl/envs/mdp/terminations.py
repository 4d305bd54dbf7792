"""Termination terms ``f(env, **params) -> [num_envs] bool`` (numbers page, "Terrain and curriculum")."""

from __future__ import annotations

import torch

from robot_rl.envs.managers.terms import register_term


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
    """Forward progress of the whole-body CoM below ``min_speed * duration_s`` [m] over the last
    ``duration_s`` [s] while commanded to move.

    The numbers page's "|v_x| < 0.1 m/s for 4 s" read as a mean over the window: an instantaneous
    speed test is reset by every sway of a robot stepping in place, which then never times out and
    learns to stand (seen on the GPU: 36 s episodes, 0 m travelled). The CoM x is sampled every
    ``sample_s`` into a ring of ``duration_s / sample_s + 1`` slots per env, so the window spans
    ``[duration_s, duration_s + sample_s)``. Fixed shapes, no host sync.

    The speed a world must keep is ``min(min_speed, slow_fraction * v_cmd_x)`` [m/s] for its commanded
    forward speed ``v_cmd_x``: on the stones (0.6 m/s) that is ``min_speed``, and a velocity task that
    commands 0.05 m/s does not end the episodes of worlds that track it (they would learn to walk
    faster than told); a world commanded to stand or to go nowhere forward (``v_cmd_x <= 0``) never
    stalls.
    """

    def __init__(self, env, min_speed: float = 0.1, duration_s: float = 4.0, sample_s: float = 0.2,
                 slow_fraction: float = 0.5):
        if not 0 < sample_s <= duration_s:
            raise ValueError(f"stalled: need 0 < sample_s <= duration_s, got sample_s={sample_s}, "
                             f"duration_s={duration_s}")
        if not 0 < slow_fraction <= 1:
            raise ValueError(f"stalled: need 0 < slow_fraction <= 1, got {slow_fraction}")
        self.env = env
        self.min_speed = min_speed
        self.duration_s = duration_s
        self.slow_fraction = slow_fraction
        self.every = max(1, round(sample_s / env.step_dt))
        self.slots = round(duration_s / (self.every * env.step_dt)) + 1
        self.com_x_hist = torch.zeros(env.num_envs, self.slots, device=env.device)
        self._arange = torch.arange(env.num_envs, device=env.device)

    def __call__(self, env) -> torch.Tensor:
        k = env.episode_length_buf - 1  # control steps since the reset: 0 on the first step
        sample = torch.div(k, self.every, rounding_mode="floor")
        slot = sample.remainder(self.slots)
        x = env.robot.com_pos_w[:, 0]
        current = self.com_x_hist[self._arange, slot]
        self.com_x_hist[self._arange, slot] = torch.where(k.remainder(self.every) == 0, x, current)
        oldest = self.com_x_hist[self._arange, (slot + 1).remainder(self.slots)]
        full = sample >= self.slots - 1
        cmd_x = env.command_manager.command[:, 0]
        min_progress = self.duration_s * torch.clamp(self.slow_fraction * cmd_x, max=self.min_speed)  # [num_envs] m
        moving = (cmd_x > 0) & ~env.command_manager.standing
        return full & (x - oldest < min_progress) & moving

    def reset(self, env_ids: torch.Tensor) -> None:
        """Nothing to clear: a world's ring is refilled from its reset on before it is read."""
