"""Typed configuration of the stepping-stone courses, the height scan and the terrain curriculum.

All lengths are metres, angles radians. The numbers follow the PLANC paper (see
``shared/design/planc-numbers.md``, "Terrain and curriculum" and "Observations").
"""

from __future__ import annotations

import dataclasses
import enum


class TerrainType(enum.IntEnum):
    """Course type of one world; stored per world in ``CourseTable.terrain_type``."""

    UP_STAIRS = 0
    DOWN_STAIRS = 1
    FLAT_STONES = 2
    HEIGHT_STONES = 3
    FLAT_GROUND = 4
    """Level-0 flat stones at 0.3 m spacing: contiguous 0.3 m stones, i.e. flat ground."""


@dataclasses.dataclass
class HeightScanConfig:
    """Yaw-aligned grid of height samples under the pelvis."""

    num_x: int = 11
    """Number of grid points along the pelvis-yaw forward axis."""
    num_y: int = 11
    """Number of grid points along the pelvis-yaw left axis."""
    resolution: float = 0.1
    """Spacing of the grid points [m]; the grid is centred under the pelvis."""
    offset: float = -0.5
    """Added to ``sensor z - hit z`` (so a pelvis 0.5 m above the ground reads 0)."""
    clip: float = 1.0
    """The observation is clipped to ``[-clip, clip]``."""
    floor_z: float = 0.0
    """Height returned where no box is under a point (the ground plane) [m]."""


@dataclasses.dataclass
class TerrainConfig:
    """Stepping-stone courses: one course per world, built from ``num_boxes`` box bodies.

    Box index 0 is the start platform, ``1..num_stones`` the stones (or stair treads), and
    ``num_stones + 1`` the end platform. All worlds share the origin: every course starts at
    x = 0, the robot walks in +x along y = 0, and the ground plane is z = 0.
    """

    num_stones: int = 20
    """Stones (or stair treads) between the two platforms."""
    stone_length: float = 0.3
    """Stone size along x [m] (at every difficulty unless ``stone_length_hard`` is set)."""
    stone_length_hard: float | None = None
    """Stone size along x at d = 1 [m], linear in d from ``stone_length`` at d = 0; None keeps every
    stone ``stone_length`` long (the numbers page). The paper's parameter list gives stone x
    [0.13, 0.3]: on stones shorter than two feet a step-to gait (both feet on each stone) no longer
    fits, which 0.3 m stones allow."""
    stone_width: float = 0.75
    """Stone size along y [m]; also the width of the stairs."""
    stone_thickness: float = 0.15
    """Stone size along z [m]. Stair treads and platforms instead extend down to the floor."""
    start_platform_length: float = 1.0
    """Start platform size along x [m]; it spans x in [0, start_platform_length]."""
    end_platform_length: float = 2.0
    """End platform size along x [m]."""
    platform_width: float = 0.75
    """Start and end platform size along y [m]."""
    spawn_offset: float = 0.15
    """Spawn foothold (foothold 0) is this far behind the start platform's front edge [m].

    With 0.15 (half a stone) the last 0.3 m of the platform acts as stone 0, so the first stone
    is ``spacing`` ahead of it just as every later stone is ahead of its predecessor."""
    num_end_footholds: int = 6
    """Virtual footholds on the end platform after the last stone (planner targets)."""
    end_foothold_spacing: float = 0.3
    """Spacing of the virtual footholds on the end platform [m]."""
    goal_distance: float = 1.2
    """Success line: ``goal_x = last stone x + goal_distance`` [m]."""
    floor_clearance: float = 1.0
    """Every course is lifted so its lowest box top is this far above the floor (z = 0) [m]."""

    type_proportions: tuple[float, float, float, float, float] = (0.1, 0.1, 0.4, 0.4, 0.0)
    """Sampling weights of (up stairs, down stairs, flat stones, height-varying stones, flat
    ground), indexed by ``TerrainType``; normalised, need not sum to 1."""
    flat_ground: bool = False
    """If True every world gets ``TerrainType.FLAT_GROUND`` whatever ``type_proportions`` says."""

    num_levels: int = 10
    """Difficulty rows; a world at level ``l`` gets ``d = (l + U(0, 1)) / num_levels``."""
    max_level: int = 9
    """Highest level the curriculum promotes to (inclusive)."""
    init_level: int = 0
    """Level every world starts at in the curriculum."""
    promote_after: int = 3
    """Consecutive successes that promote a world one level."""

    spacing_min: float = 0.3
    """Stone centre spacing ``U(spacing_min, spacing_min + spacing_range * d)`` [m]."""
    spacing_range: float = 0.4
    """See ``spacing_min`` [m]."""
    height_step_range: float = 0.2
    """Height-varying stones: height step ``U(-r d, r d)`` per stone, cumulative [m]."""
    stair_tread_min: float = 0.2
    """Stair tread length ``U(stair_tread_min, stair_tread_max)`` [m]."""
    stair_tread_max: float = 0.3
    """See ``stair_tread_min`` [m]."""
    stair_riser_range: float = 0.2
    """Stair riser ``U(0, stair_riser_range * d)`` [m]."""
    stair_dims_per_step: bool = False
    """If False one tread and one riser are drawn per course (a regular staircase); if True
    they are drawn per step."""

    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    """MuJoCo geom friction (sliding, torsional, rolling) of the floor, stones and platforms."""
    condim: int = 3
    """Contact dimensionality of the terrain geoms (3: sliding friction, no torsion)."""
    contype: int = 1
    """Terrain ``contype`` bits. Terrain-terrain pairs never collide (no dofs on either side)."""
    conaffinity: int = 1
    """Terrain ``conaffinity`` bits; a robot geom touches the terrain iff
    ``(robot.contype & conaffinity) or (contype & robot.conaffinity)``."""
    floor_half_extent: float = 0.0
    """Half size of the drawn floor plane [m]; 0 draws it infinite (collision is always infinite)."""

    height_scan: HeightScanConfig = dataclasses.field(default_factory=HeightScanConfig)
    """Height scan observation settings."""

    @property
    def num_boxes(self) -> int:
        """K: start platform + stones + end platform."""
        return self.num_stones + 2

    @property
    def num_footholds(self) -> int:
        """M: spawn foothold + one per stone + the virtual end-platform footholds."""
        return 1 + self.num_stones + self.num_end_footholds

    @property
    def end_platform_index(self) -> int:
        """Box index of the end platform."""
        return self.num_stones + 1

    def __post_init__(self) -> None:
        if len(self.type_proportions) != len(TerrainType):
            raise ValueError(
                f"type_proportions needs {len(TerrainType)} weights, one per TerrainType "
                f"{[t.name for t in TerrainType]}, got {self.type_proportions}"
            )
        if any(p < 0 for p in self.type_proportions) or sum(self.type_proportions) <= 0:
            raise ValueError(f"type_proportions must be non-negative with a positive sum, got {self.type_proportions}")
        if not 0 <= self.max_level < self.num_levels:
            raise ValueError(f"max_level must be in [0, num_levels - 1 = {self.num_levels - 1}], got {self.max_level}")
        if not 0 <= self.init_level <= self.max_level:
            raise ValueError(f"init_level must be in [0, max_level = {self.max_level}], got {self.init_level}")
        if self.spacing_min < self.stone_length:
            raise ValueError(
                f"spacing_min ({self.spacing_min}) below stone_length ({self.stone_length}) would overlap stones"
            )
        if self.stone_length_hard is not None and not 0 < self.stone_length_hard <= self.spacing_min:
            raise ValueError(f"stone_length_hard must be in (0, spacing_min = {self.spacing_min}] m, "
                             f"got {self.stone_length_hard}")
        if self.num_stones < 1 or self.promote_after < 1:
            raise ValueError("num_stones and promote_after must be >= 1")
