"""Velocity commands ``[num_envs, 3]``: forward speed [m/s], lateral speed [m/s], yaw rate [rad/s]."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class VelocityCommandCfg:
    """Uniform velocity commands, redrawn on reset and every ``resample_s`` seconds."""

    lin_vel_x: tuple[float, float] = (0.6, 0.6)
    """Forward speed range [m/s] (numbers page: 0.6 on stones)."""

    lin_vel_y: tuple[float, float] = (0.0, 0.0)
    """Lateral speed range [m/s]."""

    ang_vel_z: tuple[float, float] = (0.0, 0.0)
    """Yaw rate range [rad/s]."""

    standing_fraction: float = 0.02
    """Fraction of envs commanded to stand still (zero command)."""

    resample_s: float = 0.0
    """Redraw period [s]; 0 keeps the command for the whole episode."""


class CommandManager:
    def __init__(self, cfg: VelocityCommandCfg, env):
        self.cfg = cfg
        self.env = env
        n = env.num_envs
        self.command = torch.zeros(n, 3, device=env.device)
        self.standing = torch.zeros(n, dtype=torch.bool, device=env.device)
        self._lo = torch.tensor([cfg.lin_vel_x[0], cfg.lin_vel_y[0], cfg.ang_vel_z[0]], device=env.device)
        self._hi = torch.tensor([cfg.lin_vel_x[1], cfg.lin_vel_y[1], cfg.ang_vel_z[1]], device=env.device)
        self._time_left = torch.zeros(n, device=env.device)

    def _draw(self, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        cmd = self._lo + (self._hi - self._lo) * torch.rand(n, 3, device=self.env.device)
        standing = torch.rand(n, device=self.env.device) < self.cfg.standing_fraction
        return torch.where(standing[:, None], torch.zeros_like(cmd), cmd), standing

    def reset(self, env_ids: torch.Tensor) -> None:
        """New commands for ``env_ids``: long ids, or a [N] bool mask (fixed shapes, no host sync)."""
        if env_ids.dtype == torch.bool:
            cmd, standing = self._draw(self.env.num_envs)
            self.command.copy_(torch.where(env_ids[:, None], cmd, self.command))
            self.standing.copy_(torch.where(env_ids, standing, self.standing))
            self._time_left.masked_fill_(env_ids, self.cfg.resample_s)
            return
        cmd, standing = self._draw(env_ids.numel())
        self.command[env_ids] = cmd
        self.standing[env_ids] = standing
        self._time_left[env_ids] = self.cfg.resample_s

    def step(self, dt: float) -> None:
        if self.cfg.resample_s <= 0.0:
            return
        self._time_left -= dt
        due = self._time_left <= 0.0
        cmd, standing = self._draw(self.env.num_envs)
        self.command.copy_(torch.where(due[:, None], cmd, self.command))
        self.standing.copy_(torch.where(due, standing, self.standing))
        self._time_left.copy_(torch.where(due, torch.full_like(self._time_left, self.cfg.resample_s),
                                          self._time_left))
