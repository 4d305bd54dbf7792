"""The policy observation of one world computed from plain-MuJoCo state, exactly as the env does.

Driven by the ``obs_terms`` of ``policy.json`` (written by ``robot-rl export`` from the env's own
observation config): terms in concatenation order, each ``func`` (the env's observation function
name), width, scale and clip. Observation noise is never added. The functions mirror
``robot_rl/envs/mdp/observations.py``:

    base_ang_vel        qvel[3:6] (MuJoCo's free-joint angular velocity is in the pelvis frame)
    base_lin_vel        R(q)^T qvel[0:3]
    projected_gravity   R(q)^T (0, 0, -1)
    velocity_command    the command (v_x, v_y, yaw rate)
    joint_pos_rel       q - q_default (21 actuated joints by name)
    joint_vel           qdot
    last_action         the previous policy action (after the action clip)
    height_scan         clip(z_pelvis - hit z + offset) on the yaw-aligned grid, looked up in the
                        course's boxes (``terrain_height_np``, the twin of ``terrain_height``)

then ``clip(x, -clip, clip)`` and ``x * scale`` per term (the env's order: the clip is in the
term's units). Computed in float64, returned as float32.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robot_rl.tools.static_course import StaticCourse, terrain_height_np

SUPPORTED_FUNCS = ("base_ang_vel", "base_lin_vel", "projected_gravity", "velocity_command", "joint_pos_rel",
                   "joint_vel", "last_action", "height_scan")


def quat_rotate_inverse_np(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """World -> body rotation of ``v [3]`` by the unit quaternion ``q`` (w, x, y, z); as the env's torch helper."""
    w, xyz = q[0], q[1:]
    t = 2.0 * np.cross(xyz, v)
    return v - w * t + np.cross(xyz, t)


def yaw_from_quat_np(q: np.ndarray) -> float:
    w, x, y, z = q
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def grid_pattern_np(num_x: int, num_y: int, resolution: float) -> np.ndarray:
    """[P, 2] (forward, left) offsets, y fastest; as ``robot_rl.terrains.height_scan.grid_pattern``."""
    xs = (np.arange(num_x) - 0.5 * (num_x - 1)) * resolution
    ys = (np.arange(num_y) - 0.5 * (num_y - 1)) * resolution
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.stack([gx.reshape(-1), gy.reshape(-1)], axis=-1)


class StudentObservation:
    """Computes the exported policy's observation vector from an ``MjData`` of one world."""

    def __init__(self, layout: dict, model: mujoco.MjModel, course: StaticCourse):
        self.layout = layout
        self.terms = layout["obs_terms"]
        unknown = sorted({t["func"] for t in self.terms} - set(SUPPORTED_FUNCS))
        if unknown:
            raise ValueError(f"observation terms {unknown} cannot be computed outside the env (privileged); "
                             f"sim2sim supports {SUPPORTED_FUNCS}. Export a student policy.")
        self.obs_dim = int(layout["obs_dim"])
        self.course = course
        names = layout["joint_names"]
        jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        if min(jid) < 0:
            raise KeyError(f"joints {[n for n, j in zip(names, jid) if j < 0]} not in the MuJoCo model")
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in jid])
        self.qvel_adr = np.array([model.jnt_dofadr[j] for j in jid])
        free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if len(free) != 1:
            raise ValueError(f"expected one free joint (the pelvis), found {len(free)}")
        self.root_qpos = int(model.jnt_qposadr[free[0]])
        self.root_qvel = int(model.jnt_dofadr[free[0]])
        self.default_joint_pos = np.asarray(layout["default_joint_pos"], dtype=np.float64)
        hs = layout["height_scan"]
        self.scan = hs
        self.pattern = grid_pattern_np(hs["num_x"], hs["num_y"], hs["resolution"])

    def height_scan(self, pos: np.ndarray, yaw: float) -> np.ndarray:
        c, s = np.cos(yaw), np.sin(yaw)
        px, py = self.pattern[:, 0], self.pattern[:, 1]
        xy = np.stack([pos[0] + c * px - s * py, pos[1] + s * px + c * py], axis=-1)
        hit = terrain_height_np(xy, self.course.box_center, self.course.box_half, self.scan["floor_z"])
        return np.clip(pos[2] - hit + self.scan["offset"], -self.scan["clip"], self.scan["clip"])

    def term_values(self, qpos: np.ndarray, qvel: np.ndarray, last_action: np.ndarray,
                    command: np.ndarray) -> dict[str, np.ndarray]:
        """Each term's raw value (before scale and clip), by term name."""
        q = qpos[self.root_qpos + 3:self.root_qpos + 7]
        pos = qpos[self.root_qpos:self.root_qpos + 3]
        funcs = {
            "base_ang_vel": lambda: qvel[self.root_qvel + 3:self.root_qvel + 6],
            "base_lin_vel": lambda: quat_rotate_inverse_np(q, qvel[self.root_qvel:self.root_qvel + 3]),
            "projected_gravity": lambda: quat_rotate_inverse_np(q, np.array([0.0, 0.0, -1.0])),
            "velocity_command": lambda: np.asarray(command, dtype=np.float64),
            "joint_pos_rel": lambda: qpos[self.qpos_adr] - self.default_joint_pos,
            "joint_vel": lambda: qvel[self.qvel_adr],
            "last_action": lambda: np.asarray(last_action, dtype=np.float64),
            "height_scan": lambda: self.height_scan(pos, yaw_from_quat_np(q)),
        }
        return {t["name"]: np.asarray(funcs[t["func"]](), dtype=np.float64).reshape(-1) for t in self.terms}

    def compute_from(self, qpos: np.ndarray, qvel: np.ndarray, last_action: np.ndarray,
                     command: np.ndarray) -> np.ndarray:
        """The observation ``[obs_dim]`` float32 for a state given as arrays."""
        values = self.term_values(np.asarray(qpos, np.float64), np.asarray(qvel, np.float64), last_action, command)
        parts = []
        for t in self.terms:
            x = values[t["name"]]
            if x.size != t["dim"]:
                raise ValueError(f"term '{t['name']}' has {x.size} values, the layout says {t['dim']}")
            if t["clip"] is not None:
                x = np.clip(x, -t["clip"], t["clip"])
            if t["scale"] != 1.0:
                x = x * t["scale"]
            parts.append(x)
        return np.concatenate(parts).astype(np.float32)

    def compute(self, data: mujoco.MjData, last_action: np.ndarray, command: np.ndarray) -> np.ndarray:
        """The observation ``[obs_dim]`` float32 of the state in ``data``."""
        return self.compute_from(data.qpos, data.qvel, last_action, command)
