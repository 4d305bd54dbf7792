"""Static courses for plain MuJoCo: a long mixed course of stones and stairs, built as fixed boxes.

The geometry follows ``robot_rl.terrains.courses`` (numbers page, "Terrain and curriculum"): stones
0.3 x 0.75 x 0.15 m with centre spacing ``U(0.3, 0.3 + 0.4 d)``, height steps ``U(-0.2 d, 0.2 d)``
(cumulative, height-varying segments only), stairs with tread ``U(0.2, 0.3)`` and riser
``U(0, 0.2 d)`` (one per staircase), all lifted so the lowest top is ``floor_clearance`` above the
floor at z = 0. Stones are slabs; stair treads and platforms are solid down to the floor. A course
is a sequence of segments, each leaving from a rest platform as an env course leaves its start
platform; 'narrow' segments are flat stones ``narrow_length`` long.

Everything is numpy, for one world; ``StaticCourse.from_table`` takes one world of an env's
``CourseTable`` so the same code can be checked against the env.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from robot_rl.terrains.config import TerrainConfig as _TRAINING  # one source of the course geometry

SEGMENT_KINDS = ("flat", "height", "up_stairs", "down_stairs", "narrow")

KIND_PLATFORM, KIND_STONE, KIND_TREAD = 0, 1, 2


@dataclass
class MixedCourseCfg:
    """A long course of segments (``kind:d``) separated by rest platforms. The geometry shared
    with the training courses defaults to ``TerrainConfig``'s: a change of the training defaults
    reaches the static course."""

    segments: tuple[str, ...] = (
        "flat:0.5", "height:0.5", "up_stairs:0.5", "down_stairs:0.5", "narrow:0.5",
        "flat:1.0", "height:1.0", "up_stairs:1.0", "down_stairs:1.0", "narrow:1.0",
    )
    """Segments in walking order: kind (flat, height, up_stairs, down_stairs, narrow) and difficulty d."""
    stones_per_segment: int = 6
    """Stones (or treads) per segment."""
    start_platform_length: float = _TRAINING.start_platform_length
    """Start platform length along x [m]."""
    rest_platform_length: float = 1.0
    """Platform between two segments [m]."""
    end_platform_length: float = _TRAINING.end_platform_length
    """End platform length along x [m]."""
    stone_length: float = _TRAINING.stone_length
    """Stone length along x [m] (all kinds but narrow)."""
    narrow_length: float = 0.15
    """Stone length along x of 'narrow' segments [m] (the paper's range is 0.13-0.3)."""
    stone_width: float = _TRAINING.stone_width
    """Stone and stair width along y [m]."""
    stone_thickness: float = _TRAINING.stone_thickness
    """Stone slab thickness [m]; treads and platforms reach down to the floor."""
    platform_width: float = _TRAINING.platform_width
    """Platform width along y [m]."""
    spawn_offset: float = _TRAINING.spawn_offset
    """Spawn foothold distance behind the start platform front edge [m]."""
    spacing_min: float = _TRAINING.spacing_min
    """Stone centre spacing U(spacing_min, spacing_min + spacing_range d) [m] (as in training)."""
    spacing_range: float = _TRAINING.spacing_range
    """See spacing_min [m]."""
    height_step_range: float = _TRAINING.height_step_range
    """Height-varying segments: cumulative steps U(-r d, r d) [m]."""
    stair_tread_min: float = _TRAINING.stair_tread_min
    """Stair tread U(stair_tread_min, stair_tread_max) [m]."""
    stair_tread_max: float = _TRAINING.stair_tread_max
    """See stair_tread_min [m]."""
    stair_riser_range: float = _TRAINING.stair_riser_range
    """Stair riser U(0, r d) [m]."""
    floor_clearance: float = _TRAINING.floor_clearance
    """Lowest box top above the floor (z = 0) [m]."""
    goal_distance: float = _TRAINING.goal_distance
    """Success line: last stone x + goal_distance [m]."""
    foothold_spacing: float = _TRAINING.end_foothold_spacing
    """Spacing of the virtual footholds on platforms [m]."""


@dataclass
class StaticCourse:
    """Axis-aligned boxes and footholds of one course (world frame, metres)."""

    box_center: np.ndarray
    """[K, 3] box centres."""
    box_half: np.ndarray
    """[K, 3] box half sizes."""
    box_kind: np.ndarray
    """[K] KIND_PLATFORM / KIND_STONE / KIND_TREAD."""
    footholds: np.ndarray
    """[M, 3] foothold points on box tops in walking order (first: the spawn spot)."""
    foothold_box: np.ndarray
    """[M] index of the box each foothold lies on."""
    goal_x: float
    """Success line [m]."""
    segments: list[dict] = field(default_factory=list)
    """Per segment: name (``kind:d`` as given), kind, d, x_start, x_end [m]."""
    floor_z: float = 0.0
    """Height of the floor plane [m]."""

    @property
    def box_top(self) -> np.ndarray:
        return self.box_center[:, 2] + self.box_half[:, 2]

    @property
    def spawn(self) -> np.ndarray:
        return self.footholds[0]

    @property
    def stone_ids(self) -> np.ndarray:
        """Boxes that are stones or stair treads (foothold targets)."""
        return np.flatnonzero(self.box_kind != KIND_PLATFORM)

    @classmethod
    def from_table(cls, table, world: int) -> "StaticCourse":
        """World ``world`` of an env ``CourseTable`` (box 0 and K-1 are the platforms)."""
        center = table.box_center_w[world].detach().cpu().double().numpy()
        half = table.box_half_size[world].detach().cpu().double().numpy()
        k = center.shape[0]
        kind = np.full(k, KIND_STONE)
        kind[0] = kind[-1] = KIND_PLATFORM
        feet = table.footholds_w[world].detach().cpu().double().numpy()
        fbox = np.array([box_under(center, half, p[:2]) for p in feet])
        return cls(center, half, kind, feet, fbox, float(table.goal_x[world]))

    def segment_at(self, x: float) -> str:
        """The segment (``kind:d``) a pelvis at ``x`` [m] is walking: from a segment's first stone up
        to the next segment's, its rest platform included (a fall there came off that segment);
        'start' before the first segment."""
        name = "start"
        for seg in self.segments:
            if x < seg["x_start"]:
                break
            name = seg.get("name", f"{seg['kind']}:{seg['d']}")
        return name

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """Terrain height under points ``xy [P, 2]`` (highest box top containing them, else the floor)."""
        return terrain_height_np(xy, self.box_center, self.box_half, self.floor_z)

    def box_at(self, xy) -> int:
        """Index of the highest box whose footprint contains ``xy``, or -1."""
        return box_under(self.box_center, self.box_half, xy)

    def nearest_stone(self, xy) -> int:
        """Index of the stone/tread box whose top centre is nearest to ``xy`` (in xy)."""
        ids = self.stone_ids
        d = np.linalg.norm(self.box_center[ids, :2] - np.asarray(xy)[None, :2], axis=-1)
        return int(ids[np.argmin(d)])


def terrain_height_np(xy: np.ndarray, center: np.ndarray, half: np.ndarray, floor_z: float = 0.0) -> np.ndarray:
    """Numpy twin of ``robot_rl.terrains.height_scan.terrain_height`` for one world."""
    top = center[:, 2] + half[:, 2]
    dx = np.abs(xy[:, None, 0] - center[None, :, 0])
    dy = np.abs(xy[:, None, 1] - center[None, :, 1])
    inside = (dx <= half[None, :, 0]) & (dy <= half[None, :, 1])
    hit = np.where(inside, top[None, :], floor_z).max(axis=-1)
    return np.maximum(hit, floor_z)


def box_under(center: np.ndarray, half: np.ndarray, xy) -> int:
    xy = np.asarray(xy, dtype=np.float64)
    inside = (np.abs(xy[0] - center[:, 0]) <= half[:, 0]) & (np.abs(xy[1] - center[:, 1]) <= half[:, 1])
    if not inside.any():
        return -1
    top = np.where(inside, center[:, 2] + half[:, 2], -np.inf)
    return int(np.argmax(top))


def parse_segment(spec: str) -> tuple[str, float]:
    kind, _, d = spec.partition(":")
    if kind not in SEGMENT_KINDS:
        raise ValueError(f"unknown segment kind '{kind}' in '{spec}'; kinds: {SEGMENT_KINDS}")
    d = float(d) if d else 0.5
    if not 0.0 <= d <= 1.0:
        raise ValueError(f"segment difficulty must be in [0, 1], got '{spec}'")
    return kind, d


def build_mixed_course(cfg: MixedCourseCfg | None = None, seed: int = 0) -> StaticCourse:
    """Draw a mixed course (see the module docstring); the same seed gives the same course."""
    cfg = cfg or MixedCourseCfg()
    if not cfg.segments:
        raise ValueError("a mixed course needs at least one segment")
    rng = np.random.default_rng(seed)
    boxes: list[tuple[float, float, float, float, bool, int]] = []  # cx, hx, top, hy, solid, kind
    feet: list[tuple[float, float, int]] = []  # x, top, box
    segments = []

    def add_box(cx: float, hx: float, top: float, hy: float, solid: bool, kind: int) -> int:
        boxes.append((cx, hx, top, hy, solid, kind))
        return len(boxes) - 1

    def platform(near: float, length: float, top: float, foot_xs) -> float:
        b = add_box(near + 0.5 * length, 0.5 * length, top, 0.5 * cfg.platform_width, True, KIND_PLATFORM)
        feet.extend((float(x), top, b) for x in foot_xs)
        return near + length

    def platform_feet(near: float, length: float) -> np.ndarray:
        lo, hi = near + cfg.spawn_offset, near + length - cfg.spawn_offset
        xs = np.arange(lo, hi + 1e-9, cfg.foothold_spacing)
        return xs if xs.size and xs[-1] >= hi - 1e-9 else np.append(xs, hi)

    top = 0.0
    spawn_x = cfg.start_platform_length - cfg.spawn_offset
    front = platform(0.0, cfg.start_platform_length, top, [spawn_x])
    n = cfg.stones_per_segment
    for j, spec in enumerate(cfg.segments):
        kind, d = parse_segment(spec)
        x_start = front
        if kind in ("up_stairs", "down_stairs"):
            tread = cfg.stair_tread_min + (cfg.stair_tread_max - cfg.stair_tread_min) * rng.random()
            riser = cfg.stair_riser_range * d * rng.random()
            sign = 1.0 if kind == "up_stairs" else -1.0
            back = front
            for _ in range(n):
                back += tread
                top += sign * riser
                b = add_box(back - 0.5 * tread, 0.5 * tread, top, 0.5 * cfg.stone_width, True, KIND_TREAD)
                feet.append((back - 0.5 * tread, top, b))
            last_stone_x, near = back - 0.5 * tread, back
        else:
            length = cfg.narrow_length if kind == "narrow" else cfg.stone_length
            x = front - cfg.spawn_offset
            for _ in range(n):
                x += cfg.spacing_min + cfg.spacing_range * d * rng.random()
                if kind == "height":
                    top += (2.0 * rng.random() - 1.0) * cfg.height_step_range * d
                b = add_box(x, 0.5 * length, top, 0.5 * cfg.stone_width, False, KIND_STONE)
                feet.append((x, top, b))
            last_stone_x = x
            near = x + cfg.spacing_min + cfg.spacing_range * d * rng.random() - cfg.spawn_offset
        segments.append({"name": spec, "kind": kind, "d": d, "x_start": float(x_start), "x_end": float(near)})
        last = j == len(cfg.segments) - 1
        length = cfg.end_platform_length if last else cfg.rest_platform_length
        front = platform(near, length, top, platform_feet(near, length))

    tops = np.array([b[2] for b in boxes])
    lift = cfg.floor_clearance - tops.min()
    center, half = [], []
    for cx, hx, t, hy, solid, _ in boxes:
        t = t + lift
        hz = 0.5 * t if solid else 0.5 * cfg.stone_thickness
        center.append((cx, 0.0, t - hz))
        half.append((hx, hy, hz))
    footholds = np.array([(x, 0.0, t + lift) for x, t, _ in feet])
    return StaticCourse(box_center=np.array(center), box_half=np.array(half),
                        box_kind=np.array([b[5] for b in boxes]), footholds=footholds,
                        foothold_box=np.array([b for _, _, b in feet]),
                        goal_x=float(last_stone_x + cfg.goal_distance), segments=segments)


def add_course_to_spec(spec: mujoco.MjSpec, course: StaticCourse, friction=(1.0, 0.005, 0.0001), condim: int = 3,
                       contype: int = 1, conaffinity: int = 1) -> list[str]:
    """Add a ground plane and the course's boxes as static world geoms; returns the geom names."""
    common = dict(condim=condim, friction=list(friction), contype=contype, conaffinity=conaffinity)
    names = ["course_floor"]
    spec.worldbody.add_geom(name=names[0], type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05],
                            pos=[0.0, 0.0, course.floor_z], rgba=[0.35, 0.38, 0.42, 1.0], **common)
    for k, (c, h, kind) in enumerate(zip(course.box_center, course.box_half, course.box_kind)):
        name = f"course_box_{k:03d}"
        rgba = [0.55, 0.5, 0.45, 1.0] if kind == KIND_PLATFORM else [0.62, 0.6, 0.55, 1.0]
        spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=c.tolist(), size=h.tolist(),
                                rgba=rgba, **common)
        names.append(name)
    return names
