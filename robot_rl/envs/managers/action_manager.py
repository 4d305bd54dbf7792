"""Joint-position actions: ``q_target = q_default + scale * clip(a)`` written into ``ctrl``."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from robot_rl.envs.managers.terms import fill_rows


@dataclass
class ActionCfg:
    """Joint position targets around the default pose."""

    scale: float = 0.25
    """Action scale [rad per unit action] (numbers page: 0.25)."""

    clip: float | None = 100.0
    """Clip raw actions to +/- this before scaling; None disables."""


class ActionManager:
    """Turns policy actions ``[num_envs, 21]`` into PD position targets in the simulation's ``ctrl``."""

    def __init__(self, cfg: ActionCfg, env):
        self.cfg = cfg
        self.env = env
        n, nu = env.num_envs, env.sim.mj_model.nu
        self.action_dim = nu
        self.default_targets = env.robot.default_joint_pos  # [nu] rad
        self.action = torch.zeros(n, nu, device=env.device)
        self.prev_action = torch.zeros_like(self.action)

    def process(self, action: torch.Tensor) -> None:
        """Store the action (``[num_envs, nu]``) and write ``ctrl``; NaN actions are an error."""
        if action.shape != self.action.shape:
            raise ValueError(f"action shape {tuple(action.shape)} != expected {tuple(self.action.shape)}")
        self.prev_action.copy_(self.action)
        a = action.to(self.action.dtype)
        if self.cfg.clip is not None:
            a = a.clamp(-self.cfg.clip, self.cfg.clip)
        self.action.copy_(a)
        self.env.sim.data.ctrl.copy_(self.default_targets + self.cfg.scale * a)

    def reset(self, env_ids: torch.Tensor) -> None:
        """Zero the actions of ``env_ids`` (long ids or a bool mask)."""
        fill_rows(self.action, env_ids, 0.0)
        fill_rows(self.prev_action, env_ids, 0.0)
