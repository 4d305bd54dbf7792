"""Named indices into the G1's simulation arrays and the derived quantities terms need.

Everything is a torch view or a cheap batched expression over ``[num_envs, ...]`` tensors.
Free-joint convention (MuJoCo): ``qvel[:, 0:3]`` is the pelvis linear velocity in the world
frame, ``qvel[:, 3:6]`` its angular velocity in the pelvis (body) frame.
"""

from __future__ import annotations

import mujoco
import torch

from robot_rl.assets import g1
from robot_rl.sim import Simulation, name_to_ids
from robot_rl.utils.math import quat_rotate_inverse

_GRAVITY_W = (0.0, 0.0, -1.0)
_SCRATCH_BINS = 4096
"""Scratch bins that absorb the contact slots holding no robot-terrain contact."""


class Robot:
    """Index tables and accessors for the G1 in a ``Simulation``."""

    def __init__(self, sim: Simulation):
        self.sim = sim
        m, dev = sim.mj_model, sim.device
        self.joint_names = g1.G1_JOINT_NAMES
        jnt = name_to_ids(m, mujoco.mjtObj.mjOBJ_JOINT, self.joint_names)
        self.qpos_ids = torch.tensor([m.jnt_qposadr[j] for j in jnt], device=dev)
        self.qvel_ids = torch.tensor([m.jnt_dofadr[j] for j in jnt], device=dev)
        self.root_body = name_to_ids(m, mujoco.mjtObj.mjOBJ_BODY, [g1.PELVIS_BODY_NAME])[0]
        self.torso_body = name_to_ids(m, mujoco.mjtObj.mjOBJ_BODY, [g1.TORSO_BODY_NAME])[0]
        self.foot_bodies = torch.tensor(name_to_ids(m, mujoco.mjtObj.mjOBJ_BODY, g1.FOOT_BODY_NAMES), device=dev)
        self.foot_sites = torch.tensor(name_to_ids(m, mujoco.mjtObj.mjOBJ_SITE, g1.FOOT_SITE_NAMES), device=dev)
        self.total_mass = float(m.body_subtreemass[self.root_body])
        self.default_joint_pos = torch.tensor(
            [g1.DEFAULT_JOINT_POS.get(n, 0.0) for n in self.joint_names], device=dev, dtype=torch.float32)
        lo = torch.tensor([m.jnt_range[j][0] for j in jnt], device=dev, dtype=torch.float32)
        hi = torch.tensor([m.jnt_range[j][1] for j in jnt], device=dev, dtype=torch.float32)
        self.joint_limits = torch.stack((lo, hi), dim=-1)  # [21, 2] rad
        self.effort_limits = torch.tensor(m.actuator_forcerange[:, 1], device=dev, dtype=torch.float32)
        self.gravity_w = torch.tensor(_GRAVITY_W, device=dev).expand(sim.num_envs, 3)
        # geoms by role, for contact queries: per-geom role id (-1 none, 0 left sole, 1 right sole, 2 torso, 3 other robot)
        role = torch.full((m.ngeom,), -1, dtype=torch.long)
        for gid in range(m.ngeom):
            name = m.geom(gid).name
            body = m.geom_bodyid[gid]
            if m.geom_contype[gid] != g1.ROBOT_CONTYPE:
                continue
            if name.startswith("left_sole"):
                role[gid] = 0
            elif name.startswith("right_sole"):
                role[gid] = 1
            elif name == g1.TORSO_GEOM_NAME or body == self.torso_body:
                role[gid] = 2
            else:
                role[gid] = 3
        self.geom_role = role.to(dev)
        self.num_contact_roles = 4
        self._cache: dict[str, object] = {}
        self._contact_slots: torch.Tensor | None = None

    def _slot_ids(self, n: int, device) -> torch.Tensor:
        """``arange(n)`` over the contact buffer, built once (the buffer never changes size)."""
        if self._contact_slots is None or self._contact_slots.numel() != n:
            self._contact_slots = torch.arange(n, device=device)
        return self._contact_slots

    def invalidate(self) -> None:
        """Forget per-step cached quantities; the env calls this whenever the simulation state changes."""
        self._cache.clear()

    def _cached(self, key: str, fn):
        if key not in self._cache:
            self._cache[key] = fn()
        return self._cache[key]

    # -- state ---------------------------------------------------------------------------------
    @property
    def root_pos_w(self) -> torch.Tensor:
        """Pelvis position [num_envs, 3] m, world."""
        return self.sim.data.qpos[:, 0:3]

    @property
    def root_quat_w(self) -> torch.Tensor:
        """Pelvis orientation [num_envs, 4] (w, x, y, z), world."""
        return self.sim.data.qpos[:, 3:7]

    @property
    def root_lin_vel_w(self) -> torch.Tensor:
        """Pelvis linear velocity [num_envs, 3] m/s, world."""
        return self.sim.data.qvel[:, 0:3]

    @property
    def root_lin_vel_b(self) -> torch.Tensor:
        """Pelvis linear velocity [num_envs, 3] m/s, pelvis frame."""
        return quat_rotate_inverse(self.root_quat_w, self.root_lin_vel_w)

    @property
    def root_ang_vel_b(self) -> torch.Tensor:
        """Pelvis angular velocity [num_envs, 3] rad/s, pelvis frame."""
        return self.sim.data.qvel[:, 3:6]

    @property
    def projected_gravity_b(self) -> torch.Tensor:
        """Unit gravity direction [num_envs, 3] in the pelvis frame."""
        return quat_rotate_inverse(self.root_quat_w, self.gravity_w)

    @property
    def joint_pos(self) -> torch.Tensor:
        """Actuated joint angles [num_envs, 21] rad."""
        return self.sim.data.qpos[:, self.qpos_ids]

    @property
    def joint_vel(self) -> torch.Tensor:
        """Actuated joint velocities [num_envs, 21] rad/s."""
        return self.sim.data.qvel[:, self.qvel_ids]

    @property
    def joint_acc(self) -> torch.Tensor:
        """Actuated joint accelerations [num_envs, 21] rad/s^2 (of the last physics step)."""
        return self.sim.data.qacc[:, self.qvel_ids]

    @property
    def joint_torque(self) -> torch.Tensor:
        """Actuator torques [num_envs, 21] N m (after effort limits)."""
        return self.sim.data.actuator_force

    @property
    def foot_pos_w(self) -> torch.Tensor:
        """Midsole positions [num_envs, 2, 3] m, world (left, right)."""
        return self.sim.data.site_xpos[:, self.foot_sites]

    @property
    def foot_quat_w(self) -> torch.Tensor:
        """Foot (ankle-roll link) orientations [num_envs, 2, 4], world."""
        return self.sim.data.xquat[:, self.foot_bodies]

    @property
    def com_pos_w(self) -> torch.Tensor:
        """Whole-body centre of mass [num_envs, 3] m, world."""
        return self.sim.data.subtree_com[:, self.root_body]

    @property
    def com_vel_w(self) -> torch.Tensor:
        """Whole-body centre-of-mass velocity [num_envs, 3] m/s, world."""
        return self.sim.data.subtree_linvel[:, self.root_body]

    @property
    def angmom_com_w(self) -> torch.Tensor:
        """Whole-body angular momentum about the CoM [num_envs, 3] kg m^2/s, world."""
        return self.sim.data.subtree_angmom[:, self.root_body]

    def body_point_vel_w(self, body_ids: torch.Tensor, points_w: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Linear velocity of points fixed to bodies and the bodies' angular velocity, world frame.

        Args:
            body_ids: ``[B]`` body indices. points_w: ``[num_envs, B, 3]`` points on those bodies.
        Returns:
            ``(v [num_envs, B, 3] m/s, w [num_envs, B, 3] rad/s)``.

        ``cvel`` is the spatial velocity (angular; linear) of each body expressed at the subtree
        CoM of its kinematic tree's root, so a point's velocity is v + w x (p - c_root).
        """
        cvel = self.sim.data.cvel[:, body_ids]
        w, v = cvel[..., 0:3], cvel[..., 3:6]
        c_root = self.sim.data.subtree_com[:, self.root_body].unsqueeze(1)
        return v + torch.cross(w, points_w - c_root, dim=-1), w

    def foot_vel_w(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Midsole linear velocities and foot angular velocities, each ``[num_envs, 2, 3]``, world (cached per step)."""
        return self._cached("foot_vel_w", lambda: self.body_point_vel_w(self.foot_bodies, self.foot_pos_w))

    def contact_flags(self) -> torch.Tensor:
        """Which robot parts touch the terrain: ``[num_envs, 4]`` bool (left sole, right sole, torso, other).

        A part touches when one of its geoms has a contact with penetration (dist <= 0). Cached per step.
        """
        return self._cached("contact_flags", lambda: self._contact_flags(0.0))

    def side_contact_flags(self, max_abs_normal_z: float = 0.5) -> torch.Tensor:
        """Like :meth:`contact_flags`, counting only contacts whose normal is more horizontal than
        ``|n_z| < max_abs_normal_z`` (0.5: more than 60 degrees from vertical), i.e. a part pushing on
        a stone's side or edge rather than standing on a top. ``[num_envs, 4]`` bool; not cached
        (diagnostics)."""
        return self._contact_flags(0.0, max_abs_normal_z)

    def _contact_flags(self, max_dist: float, max_abs_normal_z: float | None = None) -> torch.Tensor:
        """Scan the whole contact buffer (``naconmax`` slots) with a validity mask: no host sync.

        Slots that hold no robot-terrain contact (most of the buffer: unused slots, terrain pairs)
        are sent to a spread of scratch bins rather than to world 0's bin: funnelling ~all slots
        into one address serialises the scatter. (The first H100 benchmark spent 12-13 ms in each
        of the two graph sections that call this, linear in the number of worlds, while they share
        no other heavy term; the earlier version used ``index_put_`` with accumulate, which sorts
        the indices and sums duplicates per index. Not yet re-measured on the GPU.)
        """
        c = self.sim.contact
        geom, world, dist = c.geom, c.worldid.long(), c.dist
        n = geom.shape[0]
        slot = self._slot_ids(n, geom.device)
        role = torch.maximum(self.geom_role[geom[:, 0].long().clamp_min(0)],
                             self.geom_role[geom[:, 1].long().clamp_min(0)])
        valid = (slot < self.sim.data.nacon) & (dist <= max_dist) & (role >= 0)
        if max_abs_normal_z is not None:
            valid &= c.frame[:, 0, 2].abs() < max_abs_normal_z  # frame row 0 is the contact normal
        bins = self.sim.num_envs * self.num_contact_roles
        flat = torch.where(valid, world.clamp(0, self.sim.num_envs - 1) * self.num_contact_roles + role,
                           bins + slot % _SCRATCH_BINS)
        out = torch.zeros(bins + _SCRATCH_BINS, device=geom.device, dtype=torch.int32)
        out.scatter_(0, flat, valid.to(torch.int32))  # a bin only ever receives 1s: plain stores suffice
        out = out[:bins]
        return out.view(self.sim.num_envs, self.num_contact_roles) > 0

