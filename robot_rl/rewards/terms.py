"""Reward terms of the proposed method, registered for the reward manager (numbers page, "Rewards").

They read the reference manager (``env.reference``): ``V``/``Vdot`` of the CLF and the stance
foot's holonomic errors. Weights come from the task config.
"""

from __future__ import annotations

import torch

from robot_rl.envs.managers.terms import register_term
from robot_rl.rewards.clf_terms import clf_decrease_penalty, clf_reward, holonomic_position, holonomic_velocity


def _reference(env):
    if env.reference is None:
        raise RuntimeError("CLF rewards need the stepping planner: set env.reference (a PlannerConfig dict)")
    return env.reference


@register_term("reward")
def clf_tracking(env) -> torch.Tensor:
    """exp(-min(V, 5 Vm) / Vm), Vm = lambda_max(P) 0.3^2."""
    ref = _reference(env)
    return clf_reward(ref.V, ref.V_scale)


@register_term("reward")
def clf_decrease(env) -> torch.Tensor:
    """clip(max(Vdot + V, 0) / M, 0, 1): violation of Vdot <= -V (use a negative weight)."""
    ref = _reference(env)
    return clf_decrease_penalty(ref.V, ref.Vdot, ref.Vdot_scale)


@register_term("reward")
def holonomic_stance_position(env, sigma: float = 0.05) -> torch.Tensor:
    """exp(-||[dx, dy, dz, roll, dyaw]||^2 / sigma) of the stance midsole vs its pose at step start."""
    return holonomic_position(_reference(env).holonomic_pos_err, sigma)


@register_term("reward")
def holonomic_stance_velocity(env, sigma: float = 0.1) -> torch.Tensor:
    """exp(-||[v_midsole, w_z]||^2 / sigma) of the stance foot."""
    return holonomic_velocity(_reference(env).holonomic_vel_err, sigma)
