"""Height scan: terrain height under a yaw-aligned grid, looked up in each world's course table.

The boxes are axis-aligned, so a point (x, y) is over box k iff ``|x - cx| <= hx`` and
``|y - cy| <= hy``; the hit height is the highest top among those boxes, else the floor. This is
one [N, P, K] comparison in torch and matches a downward ``mujoco_warp.rays`` cast from above
the course (tested in ``tests/test_terrain_scene.py``).
"""

from __future__ import annotations

import torch

from robot_rl.terrains.config import HeightScanConfig
from robot_rl.terrains.courses import CourseTable


def grid_pattern(cfg: HeightScanConfig, device: torch.device | str = "cpu") -> torch.Tensor:
    """[P, 2] offsets (forward, left) of the scan points in the pelvis yaw frame [m].

    ``P = num_x * num_y``, ordered with y fastest: point ``i * num_y + j`` is at
    ``((i - (num_x - 1) / 2) * res, (j - (num_y - 1) / 2) * res)``.
    """
    xs = (torch.arange(cfg.num_x, device=device, dtype=torch.float32) - 0.5 * (cfg.num_x - 1)) * cfg.resolution
    ys = (torch.arange(cfg.num_y, device=device, dtype=torch.float32) - 0.5 * (cfg.num_y - 1)) * cfg.resolution
    gx, gy = torch.meshgrid(xs, ys, indexing="ij")
    return torch.stack([gx.reshape(-1), gy.reshape(-1)], dim=-1)


def scan_points_w(pattern: torch.Tensor, pos_w: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """[N, P, 2] world xy of the pattern rotated by ``yaw`` [N] about ``pos_w`` [N, 3 or 2]."""
    c, s = torch.cos(yaw)[:, None], torch.sin(yaw)[:, None]
    px, py = pattern[None, :, 0], pattern[None, :, 1]
    x = pos_w[:, None, 0] + c * px - s * py
    y = pos_w[:, None, 1] + s * px + c * py
    return torch.stack([x, y], dim=-1)


def terrain_height(
    points_w: torch.Tensor,
    table: CourseTable,
    env_ids: torch.Tensor | None = None,
    floor_z: float = 0.0,
) -> torch.Tensor:
    """[N, P] terrain height under ``points_w`` [N, P, 2 or 3] in each world's own course.

    ``env_ids`` selects the table rows matching the N points (all worlds if None).
    """
    center = table.box_center_w if env_ids is None else table.box_center_w[env_ids]
    half = table.box_half_size if env_ids is None else table.box_half_size[env_ids]
    top = center[..., 2] + half[..., 2]  # [N, K]
    dx = (points_w[:, :, None, 0] - center[:, None, :, 0]).abs()  # [N, P, K]
    dy = (points_w[:, :, None, 1] - center[:, None, :, 1]).abs()
    inside = (dx <= half[:, None, :, 0]) & (dy <= half[:, None, :, 1])
    hit = torch.where(inside, top[:, None, :], floor_z).amax(dim=-1)
    return hit.clamp_min(floor_z)


def terrain_height_sorted(points_w: torch.Tensor, table: CourseTable, floor_z: float = 0.0) -> torch.Tensor:
    """[N, P] terrain height under ``points_w`` [N, P, 2 or 3], for courses whose boxes follow each
    other along x without overlapping (every generated course: platform, stones, platform).

    Same result as :func:`terrain_height`, at O(P log K) per world instead of O(P K): a binary
    search over the boxes' back edges finds the one box that can contain each point's x, then one
    containment test. This is the per-step path; ``terrain_height`` stays the general reference.
    """
    center, half = table.box_center_w, table.box_half_size
    back = (center[..., 0] - half[..., 0]).contiguous()  # [N, K], increasing along k
    x = points_w[..., 0].contiguous()
    k = (torch.searchsorted(back, x, right=True) - 1).clamp_min(0)  # [N, P]
    cx, cy, cz = (torch.gather(center[..., i], 1, k) for i in range(3))
    hx, hy, hz = (torch.gather(half[..., i], 1, k) for i in range(3))
    inside = ((x - cx).abs() <= hx) & ((points_w[..., 1] - cy).abs() <= hy)
    return torch.where(inside, cz + hz, floor_z).clamp_min(floor_z)


class HeightScanner:
    """Height scan observation: ``clip(sensor z - hit z + offset, -clip, clip)`` on a grid.

    The [P, 2] grid pattern is computed once; call the scanner every control step with the
    pelvis position and yaw.
    """

    def __init__(self, cfg: HeightScanConfig, device: torch.device | str = "cpu"):
        self.cfg = cfg
        self.pattern = grid_pattern(cfg, device)

    @property
    def num_points(self) -> int:
        """P, the observation size."""
        return self.pattern.shape[0]

    def points_w(self, pos_w: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
        """[N, P, 2] world xy of the scan points for pelvis ``pos_w`` [N, 3] and ``yaw`` [N]."""
        return scan_points_w(self.pattern, pos_w, yaw)

    def hit_z(
        self, pos_w: torch.Tensor, yaw: torch.Tensor, table: CourseTable, env_ids: torch.Tensor | None = None
    ) -> torch.Tensor:
        """[N, P] terrain height under the scan points [m]."""
        if env_ids is None:
            return terrain_height_sorted(self.points_w(pos_w, yaw), table, self.cfg.floor_z)
        return terrain_height(self.points_w(pos_w, yaw), table, env_ids, self.cfg.floor_z)

    def __call__(
        self, pos_w: torch.Tensor, yaw: torch.Tensor, table: CourseTable, env_ids: torch.Tensor | None = None
    ) -> torch.Tensor:
        """[N, P] height scan observation for pelvis ``pos_w`` [N, 3] and ``yaw`` [N] [rad]."""
        hit = self.hit_z(pos_w, yaw, table, env_ids)
        value = pos_w[:, 2:3] - hit + self.cfg.offset
        return value.clamp(-self.cfg.clip, self.cfg.clip)
