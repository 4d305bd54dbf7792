"""Stepping-stone courses: generation, per-world placement in MuJoCo-Warp, height lookup, curriculum."""

from robot_rl.terrains.config import HeightScanConfig, TerrainConfig, TerrainType
from robot_rl.terrains.courses import CourseTable
from robot_rl.terrains.curriculum import TerrainCurriculum, level_cdf, random_levels
from robot_rl.terrains.height_scan import (
    HeightScanner,
    grid_pattern,
    scan_points_w,
    terrain_height,
    terrain_height_sorted,
)
from robot_rl.terrains.scene import (
    FLOOR_NAME,
    TERRAIN_MODEL_FIELDS,
    StoneWriter,
    add_stones_to_spec,
    default_course,
    stone_body_name,
    terrain_batch_sizes,
    tile_model_fields,
)

__all__ = [
    "FLOOR_NAME",
    "TERRAIN_MODEL_FIELDS",
    "CourseTable",
    "HeightScanConfig",
    "HeightScanner",
    "StoneWriter",
    "TerrainConfig",
    "TerrainCurriculum",
    "TerrainType",
    "add_stones_to_spec",
    "default_course",
    "grid_pattern",
    "level_cdf",
    "random_levels",
    "scan_points_w",
    "stone_body_name",
    "terrain_batch_sizes",
    "terrain_height",
    "terrain_height_sorted",
    "tile_model_fields",
]
