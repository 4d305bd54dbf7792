"""Rerun logging of MuJoCo scenes: the robot's geoms, terrain boxes, footholds, scalars.

Entity layout (``prefix`` is e.g. ``world_0``; each prefix gets a static ``Transform3D`` offset so
worlds that share the simulation origin are drawn side by side):

    <prefix>/robot/capsules | boxes | spheres | cylinders   robot primitives (geom_xpos / geom_xmat)
    <prefix>/robot/meshes/<geom>                           robot meshes (static Mesh3D + a pose per step)
    <prefix>/robot/bodies                                  body origins (points)
    <prefix>/terrain/stones                                terrain boxes
    <prefix>/terrain/footholds                             planned footholds
    plots/<prefix>/<name>                                  scalar time series

Everything takes numpy arrays in the world frame of one world; the caller sets the time
(``RerunScene.set_time``) before logging a frame.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import rerun as rr

ROBOT_COLOR = (200, 200, 210)
SOLE_COLOR = (90, 160, 230)
STONE_COLOR = (155, 140, 120)
PLATFORM_COLOR = (120, 115, 105)
FOOTHOLD_COLOR = (240, 80, 60)
COM_COLOR = (40, 200, 90)
COM_REF_COLOR = (250, 170, 30)


def mat_to_quat_xyzw(mats: np.ndarray) -> np.ndarray:
    """Rotation matrices ``[..., 3, 3]`` -> unit quaternions ``[..., 4]`` in rerun's (x, y, z, w) order."""
    flat = np.asarray(mats, dtype=np.float64).reshape(-1, 9)
    out = np.empty((flat.shape[0], 4))
    q = np.empty(4)
    for i, m in enumerate(flat):
        mujoco.mju_mat2Quat(q, m)
        out[i] = (q[1], q[2], q[3], q[0])
    return out.reshape(np.shape(mats)[:-2] + (4,))


def robot_geom_ids(model: mujoco.MjModel, root_body: int, visual: bool | None = None) -> list[int]:
    """Geoms on the kinematic tree of ``root_body``; ``visual`` True: only mesh/visual geoms, False:
    only collision geoms, None: visual meshes if the model has any, else collision geoms."""
    tree = [g for g in range(model.ngeom) if model.body_rootid[model.geom_bodyid[g]] == root_body]
    is_visual = {g: model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in tree}
    if visual is None:
        visual = any(is_visual[g] and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH for g in tree)
    return [g for g in tree if is_visual[g] == visual]


class RobotGeoms:
    """The robot's geoms by kind, and how to log them from ``geom_xpos [G, 3]`` / ``geom_xmat [G, 9]``."""

    def __init__(self, model: mujoco.MjModel, root_body: int, visual: bool | None = None):
        self.model = model
        ids = robot_geom_ids(model, root_body, visual)
        T = mujoco.mjtGeom
        self.capsules = np.array([g for g in ids if model.geom_type[g] == T.mjGEOM_CAPSULE], dtype=np.int64)
        self.boxes = np.array([g for g in ids if model.geom_type[g] == T.mjGEOM_BOX], dtype=np.int64)
        self.spheres = np.array([g for g in ids if model.geom_type[g] in (T.mjGEOM_SPHERE, T.mjGEOM_ELLIPSOID)],
                                dtype=np.int64)
        self.cylinders = np.array([g for g in ids if model.geom_type[g] == T.mjGEOM_CYLINDER], dtype=np.int64)
        self.meshes = [g for g in ids if model.geom_type[g] == T.mjGEOM_MESH]
        self.body_ids = np.array(sorted({int(b) for b in range(model.nbody) if model.body_rootid[b] == root_body}))
        size = model.geom_size
        names = [model.geom(g).name for g in range(model.ngeom)]
        self._capsule_colors = [SOLE_COLOR if "sole" in names[g] else ROBOT_COLOR for g in self.capsules]
        self._mesh_names = [names[g] or f"{model.body(model.geom_bodyid[g]).name}_{g}" for g in self.meshes]
        self._size = size

    def log_static(self, rec: rr.RecordingStream, prefix: str) -> None:
        """The mesh shapes (once); their poses follow in ``log``."""
        m = self.model
        for g, name in zip(self.meshes, self._mesh_names):
            mid = m.geom_dataid[g]
            v0, nv = m.mesh_vertadr[mid], m.mesh_vertnum[mid]
            f0, nf = m.mesh_faceadr[mid], m.mesh_facenum[mid]
            rgba = (np.asarray(m.geom_rgba[g]) * 255).astype(np.uint8)
            rec.log(f"{prefix}/robot/meshes/{name}",
                    rr.Mesh3D(vertex_positions=m.mesh_vert[v0:v0 + nv], triangle_indices=m.mesh_face[f0:f0 + nf],
                              albedo_factor=rgba), static=True)

    def log(self, rec: rr.RecordingStream, prefix: str, geom_xpos: np.ndarray, geom_xmat: np.ndarray,
            body_xpos: np.ndarray | None = None) -> None:
        """One frame of the robot (``geom_xpos [ngeom, 3]``, ``geom_xmat [ngeom, 9 or 3x3]``)."""
        xmat = np.asarray(geom_xmat).reshape(-1, 3, 3)
        size = self._size
        if self.capsules.size:
            g = self.capsules
            axis = xmat[g][:, :, 2]
            half = size[g, 1]
            rec.log(f"{prefix}/robot/capsules", rr.Capsules3D(
                lengths=2.0 * half, radii=size[g, 0], translations=geom_xpos[g] - axis * half[:, None],
                quaternions=mat_to_quat_xyzw(xmat[g]), colors=self._capsule_colors))
        if self.boxes.size:
            g = self.boxes
            rec.log(f"{prefix}/robot/boxes", rr.Boxes3D(centers=geom_xpos[g], half_sizes=size[g],
                                                        quaternions=mat_to_quat_xyzw(xmat[g]), colors=ROBOT_COLOR))
        if self.spheres.size:
            g = self.spheres
            half = np.where(self.model.geom_type[g][:, None] == mujoco.mjtGeom.mjGEOM_SPHERE,
                            size[g, :1].repeat(3, 1), size[g])
            rec.log(f"{prefix}/robot/spheres", rr.Ellipsoids3D(centers=geom_xpos[g], half_sizes=half,
                                                               quaternions=mat_to_quat_xyzw(xmat[g]),
                                                               colors=ROBOT_COLOR, fill_mode="solid"))
        if self.cylinders.size:
            g = self.cylinders
            rec.log(f"{prefix}/robot/cylinders", rr.Cylinders3D(lengths=2.0 * size[g, 1], radii=size[g, 0],
                                                                centers=geom_xpos[g],
                                                                quaternions=mat_to_quat_xyzw(xmat[g]),
                                                                colors=ROBOT_COLOR))
        for g, name in zip(self.meshes, self._mesh_names):
            rec.log(f"{prefix}/robot/meshes/{name}",
                    rr.Transform3D(translation=geom_xpos[g], quaternion=mat_to_quat_xyzw(xmat[g])))
        if body_xpos is not None:
            rec.log(f"{prefix}/robot/bodies", rr.Points3D(body_xpos[self.body_ids], radii=0.012,
                                                         colors=(250, 250, 250)))


class RerunScene:
    """A rerun recording to a ``.rrd`` file and/or a spawned viewer, with per-world offsets."""

    def __init__(self, application_id: str, out: str | Path | None = None, spawn: bool = False):
        if out is None and not spawn:
            raise ValueError("give a .rrd path (out) or spawn=True")
        self.rec = rr.RecordingStream(application_id)
        self.out = Path(out) if out is not None else None
        if self.out is not None:
            self.out.parent.mkdir(parents=True, exist_ok=True)
        if spawn and self.out is not None:
            self.rec.spawn(connect=False)
            self.rec.set_sinks(rr.GrpcSink(), rr.FileSink(str(self.out)))
        elif spawn:
            self.rec.spawn()
        else:
            self.rec.save(str(self.out))
        self.rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def set_time(self, t: float, step: int) -> None:
        self.rec.set_time("sim_time", duration=float(t))
        self.rec.set_time("step", sequence=int(step))

    def world_offset(self, prefix: str, offset) -> None:
        self.rec.log(prefix, rr.Transform3D(translation=np.asarray(offset, dtype=np.float64)), static=True)

    def boxes(self, path: str, centers: np.ndarray, half_sizes: np.ndarray, colors=STONE_COLOR,
              static: bool = False) -> None:
        self.rec.log(path, rr.Boxes3D(centers=centers, half_sizes=half_sizes, colors=colors, fill_mode="solid"),
                     static=static)

    def points(self, path: str, positions: np.ndarray, colors=FOOTHOLD_COLOR, radii: float = 0.02,
               static: bool = False) -> None:
        self.rec.log(path, rr.Points3D(np.asarray(positions).reshape(-1, 3), colors=colors, radii=radii),
                     static=static)

    def arrow(self, path: str, origin, vector, color=(230, 40, 40)) -> None:
        self.rec.log(path, rr.Arrows3D(origins=[origin], vectors=[vector], colors=[color]))

    def clear(self, path: str) -> None:
        self.rec.log(path, rr.Clear(recursive=False))

    def scalar(self, path: str, value: float) -> None:
        self.rec.log(path, rr.Scalars(float(value)))

    def text(self, path: str, message: str, level: str = "INFO") -> None:
        self.rec.log(path, rr.TextLog(message, level=level))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()


def terrain_colors(num_boxes: int) -> list[tuple[int, int, int]]:
    """Platform colour for the first and last box, stone colour for the others."""
    return [PLATFORM_COLOR if k in (0, num_boxes - 1) else STONE_COLOR for k in range(num_boxes)]


def recorded_entities(path: str | Path) -> set[str]:
    """Entity paths in an ``.rrd`` file (reads it back with ``rerun.chunk.RrdReader``)."""
    from rerun.chunk import RrdReader

    return {chunk.entity_path for chunk in RrdReader(str(path)).stream()}


def recorded_points(path: str | Path, entity: str) -> list[np.ndarray]:
    """The ``Points3D`` positions logged to ``entity`` in an ``.rrd`` file, one [P, 3] array per
    logged row in file order (empty if the entity has none)."""
    from rerun.chunk import RrdReader

    rows: list[np.ndarray] = []
    for chunk in RrdReader(str(path)).stream():
        if chunk.entity_path != entity:
            continue
        batch = chunk.to_record_batch()
        if "Points3D:positions" not in batch.schema.names:
            continue
        for row in batch.column("Points3D:positions").to_pylist():
            if row is not None:
                rows.append(np.asarray(row, dtype=np.float64).reshape(-1, 3))
    return rows
