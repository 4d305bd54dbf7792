"""Batched generation of stepping-stone and stair courses, one per world, in torch.

Geometry of one course (all worlds share the origin; the robot walks in +x along y = 0):

* box 0, the start platform, spans x in ``[0, start_platform_length]``; the spawn foothold
  (foothold 0) is ``spawn_offset`` behind its front edge.
* boxes ``1..S`` are the stones (``S = num_stones``). Stone centres follow
  ``x_i = x_{i-1} + spacing_i`` from the spawn foothold ``x_0``; for height-varying stones the
  tops follow ``z_i = z_{i-1} + dz_i`` from the start platform top. Stair treads are contiguous
  from the platform's front edge, each ``riser`` above (up) or below (down) the previous one.
* box ``S + 1``, the end platform, starts one more spacing after the last stone (stones) or
  right after the last tread (stairs), at the last stone's height. Its first virtual foothold
  is ``spawn_offset`` past its near edge, the others follow every ``end_foothold_spacing``.
* the whole course is lifted so its lowest box top is ``floor_clearance`` above the floor
  (z = 0). Stones are ``stone_thickness`` thick; stair treads and both platforms reach down to
  the floor (solid blocks).
"""

from __future__ import annotations

import torch

from robot_rl.terrains.config import TerrainConfig, TerrainType


class CourseTable:
    """Per-world course description, allocated once for all worlds and refilled on reset.

    Attributes (``N`` worlds, ``K = cfg.num_boxes`` boxes, ``M = cfg.num_footholds``):
        box_center_w: [N, K, 3] box centres in the world frame [m] (boxes are axis-aligned).
        box_half_size: [N, K, 3] box half sizes [m].
        footholds_w: [N, M, 3] foothold points on box tops in walking order [m]: 0 the spawn
            spot, ``1..S`` the stone (tread) top centres, then the virtual end-platform footholds.
        spawn_pos_w: [N, 3] the spawn foothold (a point on the start platform's top) [m].
        goal_x: [N] success line, last stone x + ``goal_distance`` [m].
        terrain_type: [N] ``TerrainType`` values (long).
        level: [N] curriculum level the course was drawn at (long).
        difficulty: [N] the ``d`` in [0, 1) the course was drawn with (0 for flat ground).
    """

    def __init__(self, cfg: TerrainConfig, num_envs: int, device: torch.device | str = "cpu",
                 compile_build: bool = False):
        """``compile_build``: ``torch.compile`` the course arithmetic (``_build_courses``, ~90 small
        ops on [N, K] tensors) for a table regenerated at one fixed size, as the masked-reset graph does."""
        self.cfg = cfg
        self.num_envs = num_envs
        self.device = torch.device(device)
        n, k, m = num_envs, cfg.num_boxes, cfg.num_footholds
        f = dict(device=self.device, dtype=torch.float32)
        self.box_center_w = torch.zeros(n, k, 3, **f)
        self.box_half_size = torch.zeros(n, k, 3, **f)
        self.footholds_w = torch.zeros(n, m, 3, **f)
        self.spawn_pos_w = torch.zeros(n, 3, **f)
        self.goal_x = torch.zeros(n, **f)
        self.difficulty = torch.zeros(n, **f)
        self.terrain_type = torch.full((n,), int(TerrainType.FLAT_GROUND), device=self.device, dtype=torch.long)
        self.level = torch.zeros(n, device=self.device, dtype=torch.long)
        weights = torch.tensor(cfg.type_proportions, **f)
        self._type_probs = weights / weights.sum()
        self._build = torch.compile(self._build_courses, dynamic=False) if compile_build else self._build_courses

    @property
    def box_top_z(self) -> torch.Tensor:
        """[N, K] z of every box's top face [m]."""
        return self.box_center_w[..., 2] + self.box_half_size[..., 2]

    def sample_types(self, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
        """Draw ``n`` terrain types from ``cfg.type_proportions`` (or all flat ground)."""
        if self.cfg.flat_ground:
            return torch.full((n,), int(TerrainType.FLAT_GROUND), device=self.device, dtype=torch.long)
        # inverse-CDF draw rather than torch.multinomial: plainly sync-free, so generate() can run
        # inside a captured CUDA graph (masked resets)
        u = torch.rand(n, generator=generator, device=self.device)
        cdf = torch.cumsum(self._type_probs, dim=0)
        return torch.searchsorted(cdf, u, right=True).clamp_max(len(cdf) - 1)

    def generate(
        self,
        env_ids: torch.Tensor | None,
        levels: torch.Tensor | int,
        types: torch.Tensor | None = None,
        generator: torch.Generator | None = None,
        difficulty: torch.Tensor | float | None = None,
    ) -> None:
        """Draw new courses for the worlds ``env_ids`` (all if None) and store them in place.

        Args:
            env_ids: [n] world indices (long) or None for all worlds.
            levels: [n] difficulty rows in ``[0, cfg.num_levels)`` (or one int for all).
            types: [n] ``TerrainType`` values; None draws them from ``cfg.type_proportions``.
            generator: torch generator on ``self.device`` for reproducible courses.
            difficulty: [n] (or one float) exact ``d`` in [0, 1] to draw the courses at instead of
                ``(level + U(0, 1)) / num_levels`` (evaluation at a fixed difficulty); ``levels`` is
                then only recorded. Flat ground stays at d = 0.

        The random draws do not depend on the types, so one seed gives the same spacings and
        heights whatever types are asked for. Writing the new boxes into the simulation is a
        separate step (``StoneWriter.write``).
        """
        cfg = self.cfg
        if env_ids is None:
            env_ids = torch.arange(self.num_envs, device=self.device)
        n = env_ids.numel()
        if n == 0:
            return
        S = cfg.num_stones
        f = dict(device=self.device, dtype=torch.float32)
        levels = torch.as_tensor(levels, device=self.device, dtype=torch.long).expand(n)
        if types is None:
            types = self.sample_types(n, generator)
        types = torch.as_tensor(types, device=self.device, dtype=torch.long).expand(n)

        # Random draws in a fixed order, for every world whatever its type.
        u_level = torch.rand(n, generator=generator, **f)
        u_spacing = torch.rand(n, S + 1, generator=generator, **f)
        u_height = torch.rand(n, S, generator=generator, **f)
        stair_cols = S if cfg.stair_dims_per_step else 1
        u_tread = torch.rand(n, stair_cols, generator=generator, **f)
        u_riser = torch.rand(n, stair_cols, generator=generator, **f)

        if difficulty is None:
            d_drawn = (levels.to(torch.float32) + u_level) / cfg.num_levels
        elif isinstance(difficulty, torch.Tensor):
            d_drawn = difficulty.to(**f).expand(n)
        else:  # a fill, not a host-to-device copy: generate() may run inside a captured graph
            d_drawn = torch.full((n,), float(difficulty), **f)

        center, half, footholds, goal_x, d = self._build(types, d_drawn, u_spacing, u_height, u_tread, u_riser)
        self.box_center_w[env_ids] = center
        self.box_half_size[env_ids] = half
        self.footholds_w[env_ids] = footholds
        self.spawn_pos_w[env_ids] = footholds[:, 0]
        self.goal_x[env_ids] = goal_x
        self.terrain_type[env_ids] = types
        self.level[env_ids] = levels
        self.difficulty[env_ids] = d

    def _build_courses(self, types: torch.Tensor, d_drawn: torch.Tensor, u_spacing: torch.Tensor,
                       u_height: torch.Tensor, u_tread: torch.Tensor, u_riser: torch.Tensor):
        """The courses of ``n`` worlds from their types [n] (long), drawn difficulties [n] and uniform
        draws (``u_spacing`` [n, S+1], ``u_height`` [n, S], ``u_tread`` / ``u_riser`` [n, S or 1]).

        Pure tensor arithmetic with no random draws and no host reads, so ``torch.compile`` can fuse
        it (``compile_build``). Returns box centres [n, K, 3], box half sizes [n, K, 3], footholds
        [n, M, 3], goal x [n] and the difficulty d [n] actually used (0 on flat ground).
        """
        cfg = self.cfg
        n, S = types.shape[0], cfg.num_stones
        f = dict(device=types.device, dtype=torch.float32)
        # (terrain types compared as plain ints: torch.compile does not trace a tensor == IntEnum)
        flat_ground = types == int(TerrainType.FLAT_GROUND)
        d = torch.where(flat_ground, 0.0, d_drawn)
        dc = d[:, None]

        # Stones: centre spacing, cumulative height steps (height-varying stones only).
        spacing = cfg.spacing_min + cfg.spacing_range * dc * u_spacing  # [n, S + 1]
        x0 = cfg.start_platform_length - cfg.spawn_offset
        stone_x = x0 + torch.cumsum(spacing[:, :S], dim=1)  # [n, S]
        dz = (2.0 * u_height - 1.0) * cfg.height_step_range * dc
        dz = torch.where((types == int(TerrainType.HEIGHT_STONES))[:, None], dz, 0.0)
        stone_top = torch.cumsum(dz, dim=1)  # relative to the start platform top
        if cfg.stone_length_hard is None:
            stone_len = torch.full_like(stone_x, cfg.stone_length)
        else:  # shorter stones at higher difficulty (the spacing is centre to centre: gaps grow)
            stone_len = (cfg.stone_length + (cfg.stone_length_hard - cfg.stone_length) * dc).expand_as(stone_x)
        end_near_stones = stone_x[:, -1] + spacing[:, S] - cfg.spawn_offset

        # Stairs: contiguous treads, cumulative risers up or down.
        tread = (cfg.stair_tread_min + (cfg.stair_tread_max - cfg.stair_tread_min) * u_tread).expand(n, S)
        riser = (cfg.stair_riser_range * dc * u_riser).expand(n, S)
        sign = torch.where(types == int(TerrainType.DOWN_STAIRS), -1.0, 1.0)[:, None]
        tread_back = cfg.start_platform_length + torch.cumsum(tread, dim=1)
        stair_x = tread_back - 0.5 * tread
        stair_top = sign * torch.cumsum(riser, dim=1)
        end_near_stairs = tread_back[:, -1]

        stairs = (types == int(TerrainType.UP_STAIRS)) | (types == int(TerrainType.DOWN_STAIRS))
        sc = stairs[:, None]
        mid_x = torch.where(sc, stair_x, stone_x)
        mid_top = torch.where(sc, stair_top, stone_top)
        mid_len = torch.where(sc, tread, stone_len)
        end_near = torch.where(stairs, end_near_stairs, end_near_stones)

        # Tops of all K boxes, lifted so the lowest one is floor_clearance above the floor.
        zeros = torch.zeros(n, 1, **f)
        top_rel = torch.cat([zeros, mid_top, mid_top[:, -1:]], dim=1)  # [n, K]
        top = top_rel + (cfg.floor_clearance - top_rel.min(dim=1, keepdim=True).values)

        center_x = torch.cat(
            [
                torch.full((n, 1), 0.5 * cfg.start_platform_length, **f),
                mid_x,
                (end_near + 0.5 * cfg.end_platform_length)[:, None],
            ],
            dim=1,
        )
        half_x = 0.5 * torch.cat(
            [
                torch.full((n, 1), cfg.start_platform_length, **f),
                mid_len,
                torch.full((n, 1), cfg.end_platform_length, **f),
            ],
            dim=1,
        )
        half_y = torch.full_like(half_x, 0.5 * cfg.stone_width)
        half_y[:, 0] = 0.5 * cfg.platform_width
        half_y[:, -1] = 0.5 * cfg.platform_width
        # Stones are slabs; stair treads and platforms are solid down to the floor.
        solid = torch.zeros(n, cfg.num_boxes, device=types.device, dtype=torch.bool)
        solid[:, 0] = True
        solid[:, -1] = True
        solid[:, 1:-1] = sc
        half_z = torch.where(solid, 0.5 * top, 0.5 * cfg.stone_thickness)

        center = torch.stack([center_x, torch.zeros_like(center_x), top - half_z], dim=-1)
        half = torch.stack([half_x, half_y, half_z], dim=-1)

        # Footholds: spawn spot, stone tops, virtual footholds on the end platform.
        j = torch.arange(cfg.num_end_footholds, **f)
        end_x = (end_near + cfg.spawn_offset)[:, None] + cfg.end_foothold_spacing * j
        foot_x = torch.cat([torch.full((n, 1), x0, **f), mid_x, end_x], dim=1)
        foot_z = torch.cat([top[:, :-1], top[:, -1:].expand(n, cfg.num_end_footholds)], dim=1)
        footholds = torch.stack([foot_x, torch.zeros_like(foot_x), foot_z], dim=-1)
        return center, half, footholds, mid_x[:, -1] + cfg.goal_distance, d
