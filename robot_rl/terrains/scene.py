"""Putting the courses into the simulation: the stone bodies in the MjSpec and per-world writes.

Every world holds the same ``K = cfg.num_boxes`` box bodies (mocap bodies named
``stone_00 .. stone_{K-1}``, one box geom each) and a ground plane at z = 0. A world's course is
written by moving its boxes (``data.mocap_pos[world, mocapid]``) and resizing their geoms
(``model.geom_size[world, geomid]`` plus the broadphase bounds ``geom_rbound`` and
``geom_aabb``); MuJoCo-Warp worlds never collide with each other, so all courses share one
origin.

What the simulation owner calls, in this order:

1. Building the model: ``add_stones_to_spec(spec, cfg)`` on the robot's ``mujoco.MjSpec`` (once,
   before ``spec.compile()``).
2. After ``model = mujoco_warp.put_model(mjm)`` and BEFORE the first ``step``/``forward`` and
   before any CUDA-graph capture: ``tile_model_fields(model, nworld)``, which gives the geom size
   and bound arrays one row per world (equivalently pass
   ``batch_sizes=terrain_batch_sizes(nworld)`` to ``put_model``). MuJoCo-Warp specialises its
   kernels on these leading dimensions, so they must not change afterwards.
3. ``writer = StoneWriter(mjm, model, data, cfg)`` once ``data = mujoco_warp.make_data(...)``
   exists. It keeps zero-copy torch views of the warp arrays, so its writes are seen by every
   later launch, and by graph replays as long as the arrays are not reallocated (only checked
   on warp's CPU device here, where there are no graphs).
4. On every reset of ``env_ids``: ``table.generate(env_ids, levels)`` then
   ``writer.write(table, env_ids)``, then place the robot from ``table.spawn_pos_w``. The new
   boxes take effect at the next ``step`` (its kinematics reads ``mocap_pos``); call
   ``mujoco_warp.kinematics``/``forward`` first if ``geom_xpos`` or contacts are needed before
   then. On CUDA, run the torch writes on the stream warp uses (``wp.stream_from_torch`` or
   ``torch.cuda.current_stream`` shared with warp), or synchronise, before the next launch.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
import torch
import warp as wp

from robot_rl.terrains.config import TerrainConfig, TerrainType
from robot_rl.terrains.courses import CourseTable

STONE_PREFIX = "stone_"
"""Body name prefix of the terrain boxes; box ``k`` is ``f"{STONE_PREFIX}{k:02d}"``."""
FLOOR_NAME = "terrain_floor"
"""Name of the ground plane geom."""
TERRAIN_MODEL_FIELDS: tuple[str, ...] = ("geom_size", "geom_rbound", "geom_aabb")
"""Model arrays the writer changes per world; they must be tiled to ``nworld``."""


def stone_body_name(k: int) -> str:
    """Name of terrain box body ``k`` (its geom is named the same with a ``_geom`` suffix)."""
    return f"{STONE_PREFIX}{k:02d}"


def default_course(cfg: TerrainConfig) -> CourseTable:
    """The one-world flat-ground course that ``add_stones_to_spec`` compiles into the model.

    Its ``spawn_pos_w[0]`` is where a robot stands in the compiled model alone (plain MuJoCo, before
    any ``StoneWriter`` write). With the default config the start platform spans x in [0, 1] and
    z in [0, 1], so a robot left at the origin stands half inside it.
    """
    course = CourseTable(cfg, 1)
    course.generate(None, 0, torch.tensor([int(TerrainType.FLAT_GROUND)]), torch.Generator().manual_seed(0))
    return course


def add_stones_to_spec(spec: mujoco.MjSpec, cfg: TerrainConfig) -> None:
    """Add the ground plane and the ``cfg.num_boxes`` mocap box bodies to ``spec``'s world body.

    The boxes are initially placed as a flat-ground course (so the compiled model alone is a
    valid scene); per-world courses are written later with ``StoneWriter``. All terrain geoms
    get ``cfg.condim``, ``cfg.friction``, ``cfg.contype``/``cfg.conaffinity``. Pairs of terrain
    geoms are never collision-checked (neither side has degrees of freedom).
    """
    common = dict(
        condim=cfg.condim,
        friction=list(cfg.friction),
        contype=cfg.contype,
        conaffinity=cfg.conaffinity,
    )
    spec.worldbody.add_geom(
        name=FLOOR_NAME,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[cfg.floor_half_extent, cfg.floor_half_extent, 0.05],
        rgba=[0.35, 0.38, 0.42, 1.0],
        **common,
    )
    default = default_course(cfg)
    centers = default.box_center_w[0].numpy().astype(np.float64)
    halves = default.box_half_size[0].numpy().astype(np.float64)
    for k in range(cfg.num_boxes):
        body = spec.worldbody.add_body(name=stone_body_name(k), mocap=True, pos=centers[k].tolist())
        platform = k in (0, cfg.num_boxes - 1)
        body.add_geom(
            name=stone_body_name(k) + "_geom",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=halves[k].tolist(),
            rgba=[0.55, 0.5, 0.45, 1.0] if platform else [0.62, 0.6, 0.55, 1.0],
            **common,
        )


def terrain_batch_sizes(nworld: int) -> dict[str, int]:
    """``batch_sizes`` for ``mujoco_warp.put_model`` that makes the terrain fields per-world."""
    return {name: nworld for name in TERRAIN_MODEL_FIELDS}


def tile_model_fields(model, nworld: int, fields: Sequence[str] = TERRAIN_MODEL_FIELDS) -> None:
    """Give the MuJoCo-Warp model arrays ``fields`` a leading world dimension of ``nworld``.

    ``put_model`` stores most model arrays with a leading dimension of 1 shared by all worlds;
    this replaces each listed array (in place on ``model``) by a copy repeated ``nworld`` times
    on the same device. Arrays already ``nworld`` long are left alone. Call it before the first
    step and before graph capture: kernels are specialised on these shapes.
    """
    for name in fields:
        arr = getattr(model, name, None)
        if not isinstance(arr, wp.array):
            raise ValueError(f"model has no warp array field {name!r}")
        if arr.shape[0] == nworld:
            continue
        if arr.shape[0] != 1:
            raise ValueError(f"model.{name} has leading dimension {arr.shape[0]}; expected 1 or nworld={nworld}")
        tiled = wp.empty((nworld,) + tuple(arr.shape[1:]), dtype=arr.dtype, device=arr.device)
        src = wp.to_torch(arr)
        wp.to_torch(tiled).copy_(src.expand((nworld,) + tuple(src.shape[1:])))
        setattr(model, name, tiled)


class StoneWriter:
    """Writes a ``CourseTable``'s boxes into the MuJoCo-Warp model/data of selected worlds.

    Holds zero-copy torch views of ``data.mocap_pos`` [nworld, nmocap, 3],
    ``model.geom_size`` [nworld, ngeom, 3], ``model.geom_rbound`` [nworld, ngeom] and
    ``model.geom_aabb`` [nworld, ngeom, 2, 3] (local centre, half size). The model fields must
    have been tiled first (``tile_model_fields``).
    """

    def __init__(self, mjm: mujoco.MjModel, model, data, cfg: TerrainConfig):
        self.cfg = cfg
        self.nworld = int(data.nworld)
        body_ids, geom_ids, mocap_ids = [], [], []
        for k in range(cfg.num_boxes):
            name = stone_body_name(k)
            bid = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, name)
            if bid < 0:
                raise ValueError(f"body {name!r} not in the model; build it with add_stones_to_spec(spec, cfg)")
            if mjm.body_geomnum[bid] != 1 or mjm.body_mocapid[bid] < 0:
                raise ValueError(f"body {name!r} must be a mocap body with exactly one geom")
            body_ids.append(bid)
            geom_ids.append(int(mjm.body_geomadr[bid]))
            mocap_ids.append(int(mjm.body_mocapid[bid]))
        for name in TERRAIN_MODEL_FIELDS:
            lead = getattr(model, name).shape[0]
            if lead != self.nworld:
                raise ValueError(
                    f"model.{name} has leading dimension {lead}, not nworld={self.nworld}: call "
                    f"tile_model_fields(model, nworld) (or put_model(mjm, batch_sizes=terrain_batch_sizes(nworld))) "
                    f"before the first step and before creating the StoneWriter"
                )
        self.mocap_pos = wp.to_torch(data.mocap_pos)
        self.geom_size = wp.to_torch(model.geom_size)
        self.geom_rbound = wp.to_torch(model.geom_rbound)
        self.geom_aabb = wp.to_torch(model.geom_aabb)
        device = self.mocap_pos.device
        self.body_ids = torch.tensor(body_ids, device=device)
        self.geom_ids = torch.tensor(geom_ids, device=device)
        self.mocap_ids = torch.tensor(mocap_ids, device=device)

    def write(self, table: CourseTable, env_ids: torch.Tensor | None = None) -> None:
        """Copy the boxes of ``table`` for worlds ``env_ids`` (all if None) into the simulation."""
        if env_ids is None:
            env_ids = torch.arange(self.nworld, device=self.mocap_pos.device)
        env_ids = env_ids.to(self.mocap_pos.device)
        rows = env_ids[:, None]
        center = table.box_center_w[env_ids].to(self.mocap_pos.device)
        half = table.box_half_size[env_ids].to(self.mocap_pos.device)
        self.mocap_pos[rows, self.mocap_ids] = center
        self.geom_size[rows, self.geom_ids] = half
        self.geom_rbound[rows, self.geom_ids] = torch.linalg.vector_norm(half, dim=-1)
        # a tensor, not the scalar 0.0: index_put_ moves a Python scalar to the GPU with a host copy,
        # which a CUDA graph capture refuses (the masked-reset graph writes every world's boxes here)
        self.geom_aabb[rows, self.geom_ids, 0] = torch.zeros_like(half)
        self.geom_aabb[rows, self.geom_ids, 1] = half
