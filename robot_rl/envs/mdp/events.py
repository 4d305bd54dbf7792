"""Event terms ``f(env, env_ids, **params)``: domain randomisation and pushes (numbers page, "Training").

Physical parameters are per-world model fields (``SimConfig.per_world_fields``); each event
writes only its worlds. Startup/reset events get ``env_ids [k]``; interval events get a
``[num_envs]`` bool mask and update with ``torch.where`` so the step needs no host sync.
"""

from __future__ import annotations

import mujoco
import torch

from robot_rl.assets import g1
from robot_rl.envs.managers.terms import register_term
from robot_rl.envs.mdp._select import constant
from robot_rl.sim import name_to_ids


def _uniform(lo, hi, shape, device) -> torch.Tensor:
    lo = torch.as_tensor(lo, device=device, dtype=torch.float32)
    hi = torch.as_tensor(hi, device=device, dtype=torch.float32)
    return lo + (hi - lo) * torch.rand(shape, device=device)


def _ancestors(model: mujoco.MjModel, body: int) -> list[int]:
    chain = []
    while body > 0:
        chain.append(body)
        body = int(model.body_parentid[body])
    return chain


def _add_mass(env, env_ids: torch.Tensor, body: int, delta: torch.Tensor) -> None:
    """Add ``delta [k]`` kg to ``body`` and keep the subtree masses of its ancestors consistent."""
    m = env.sim.model
    m.body_mass[env_ids, body] += delta
    chain = torch.tensor(_ancestors(env.sim.mj_model, body), device=env.device)
    m.body_subtreemass[env_ids[:, None], chain] += delta[:, None]


@register_term("event")
def randomize_foot_friction(env, env_ids, friction_range: tuple[float, float] = (0.4, 1.0)) -> None:
    """Sliding friction of both soles, one draw per world (soles have contact priority over terrain)."""
    mj = env.sim.mj_model
    soles = [i for i in range(mj.ngeom) if mj.geom(i).name.startswith(("left_sole", "right_sole"))]
    ids = torch.tensor(soles, device=env.device)
    mu = _uniform(*friction_range, (env_ids.numel(), 1), env.device)
    env.sim.model.geom_friction[env_ids[:, None], ids, 0] = mu


@register_term("event")
def randomize_pelvis_mass(env, env_ids, scale_range: tuple[float, float] = (0.8, 1.2)) -> None:
    """Scale the pelvis mass by U(scale_range), from its nominal value."""
    body = name_to_ids(env.sim.mj_model, mujoco.mjtObj.mjOBJ_BODY, [g1.PELVIS_BODY_NAME])[0]
    nominal = float(env.sim.mj_model.body_mass[body])
    current = env.sim.model.body_mass[env_ids, body]
    target = nominal * _uniform(*scale_range, (env_ids.numel(),), env.device)
    _add_mass(env, env_ids, body, target - current)


@register_term("event")
def randomize_pelvis_com(env, env_ids, offset: tuple[float, float, float] = (0.05, 0.05, 0.01)) -> None:
    """Shift the pelvis CoM by U(-offset, offset) [m] from its nominal position (pelvis frame)."""
    body = name_to_ids(env.sim.mj_model, mujoco.mjtObj.mjOBJ_BODY, [g1.PELVIS_BODY_NAME])[0]
    nominal = torch.tensor(env.sim.mj_model.body_ipos[body], device=env.device, dtype=torch.float32)
    off = torch.tensor(offset, device=env.device)
    env.sim.model.body_ipos[env_ids, body] = nominal + _uniform(-off, off, (env_ids.numel(), 3), env.device)


@register_term("event")
def add_torso_mass(env, env_ids, mass: float = 0.616) -> None:
    """Add a fixed mass [kg] to the torso link (nominal + mass, idempotent per world)."""
    body = name_to_ids(env.sim.mj_model, mujoco.mjtObj.mjOBJ_BODY, [g1.TORSO_BODY_NAME])[0]
    nominal = float(env.sim.mj_model.body_mass[body])
    current = env.sim.model.body_mass[env_ids, body]
    _add_mass(env, env_ids, body, (nominal + mass) - current)


@register_term("event")
def push_by_velocity(env, due, lin_vel: tuple[float, float, float] = (0.5, 0.2, 0.0),
                     ang_vel: tuple[float, float, float] = (0.4, 0.4, 0.4)) -> None:
    """Add U(-lin_vel, lin_vel) [m/s] and U(-ang_vel, ang_vel) [rad/s] to the pelvis velocity of due worlds."""
    lim = constant(env, (*lin_vel, *ang_vel))
    dv = _uniform(-lim, lim, (env.num_envs, 6), env.device)
    qvel = env.sim.data.qvel
    qvel[:, :6] += torch.where(due[:, None], dv, torch.zeros_like(dv))
