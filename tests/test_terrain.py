"""Course generation, height lookup and curriculum (pure torch, no simulation)."""

import math

import pytest
import torch

from robot_rl.terrains import (
    CourseTable,
    HeightScanConfig,
    HeightScanner,
    TerrainConfig,
    TerrainCurriculum,
    TerrainType,
    grid_pattern,
    level_cdf,
    random_levels,
    terrain_height,
)

TOL = 1e-5


def _table(types: TerrainType, n_per_level: int = 50, seed: int = 0, cfg: TerrainConfig | None = None):
    cfg = cfg or TerrainConfig()
    n = n_per_level * cfg.num_levels
    table = CourseTable(cfg, n)
    levels = torch.arange(cfg.num_levels).repeat_interleave(n_per_level)
    table.generate(None, levels, torch.full((n,), int(types)), torch.Generator().manual_seed(seed))
    return table, levels


def _check_common(table: CourseTable):
    cfg = table.cfg
    n, k, m = table.num_envs, cfg.num_boxes, cfg.num_footholds
    c, h, f = table.box_center_w, table.box_half_size, table.footholds_w
    assert c.shape == (n, k, 3) and h.shape == (n, k, 3) and f.shape == (n, m, 3)
    assert table.goal_x.shape == (n,) and table.spawn_pos_w.shape == (n, 3)
    assert (h > 0).all()
    # Lane y = 0, course starts at x = 0, floor 1 m below the lowest box top.
    assert torch.allclose(c[..., 1], torch.zeros(n, k))
    assert torch.allclose(f[..., 1], torch.zeros(n, m))
    assert torch.allclose(c[:, 0, 0] - h[:, 0, 0], torch.zeros(n), atol=TOL)
    assert torch.allclose(table.box_top_z.min(dim=1).values, torch.full((n,), cfg.floor_clearance), atol=TOL)
    assert (c[..., 2] - h[..., 2] >= -TOL).all()
    # Boxes in walking order and not overlapping.
    assert (c[:, 1:, 0] - h[:, 1:, 0] >= c[:, :-1, 0] + h[:, :-1, 0] - TOL).all()
    # Footholds lie on the top face of their box: spawn on box 0, stone i on box i, the rest on the
    # end platform.
    box_of = torch.cat([torch.arange(cfg.num_stones + 1), torch.full((cfg.num_end_footholds,), k - 1)])
    bc, bh = c[:, box_of], h[:, box_of]
    assert torch.allclose(f[..., 2], bc[..., 2] + bh[..., 2], atol=TOL)
    assert ((f[..., 0] - bc[..., 0]).abs() <= bh[..., 0] + TOL).all()
    assert torch.allclose(f[:, 0, 0], torch.full((n,), cfg.start_platform_length - cfg.spawn_offset), atol=TOL)
    assert torch.equal(table.spawn_pos_w, f[:, 0])
    assert torch.allclose(table.goal_x, f[:, cfg.num_stones, 0] + cfg.goal_distance, atol=TOL)
    end = c[:, -1, 0] + h[:, -1, 0]
    assert (table.goal_x < end).all()
    end_steps = f[:, cfg.num_stones + 1 :, 0].diff(dim=1)
    assert torch.allclose(end_steps, torch.full_like(end_steps, cfg.end_foothold_spacing), atol=TOL)


def _check_difficulty(table: CourseTable, levels: torch.Tensor):
    n_lv = table.cfg.num_levels
    d = table.difficulty
    assert (d >= levels / n_lv - TOL).all() and (d < (levels + 1) / n_lv + TOL).all()
    assert torch.equal(table.level, levels)


@pytest.mark.parametrize("kind", [TerrainType.FLAT_STONES, TerrainType.HEIGHT_STONES])
def test_stones_within_ranges(kind):
    table, levels = _table(kind)
    cfg = table.cfg
    _check_common(table)
    _check_difficulty(table, levels)
    assert (table.terrain_type == kind).all()
    d = table.difficulty[:, None]
    h, f = table.box_half_size, table.footholds_w
    stones = slice(1, cfg.num_stones + 1)
    # Stone size: 0.3 x 0.75 x 0.15.
    assert torch.allclose(2 * h[:, stones], torch.tensor([cfg.stone_length, cfg.stone_width, cfg.stone_thickness]))
    # Centre spacing U(0.3, 0.3 + 0.4 d), also from the spawn spot to stone 1 and from the last
    # stone to the first end-platform foothold.
    spacing = f[:, : cfg.num_stones + 2, 0].diff(dim=1)
    assert (spacing >= cfg.spacing_min - TOL).all()
    assert (spacing <= cfg.spacing_min + cfg.spacing_range * d + TOL).all()
    hi = table.difficulty > 0.5
    assert spacing[hi].max() > cfg.spacing_min + 0.5 * cfg.spacing_range  # the range is used
    # Heights: flat stones all at the platform height; height-varying steps U(-0.2 d, 0.2 d).
    tops = table.box_top_z
    dz = tops[:, : cfg.num_stones + 1].diff(dim=1)
    if kind == TerrainType.FLAT_STONES:
        assert torch.allclose(tops, tops[:, :1].expand_as(tops), atol=TOL)
    else:
        assert (dz.abs() <= cfg.height_step_range * d + TOL).all()
        assert dz[hi].abs().max() > 0.5 * cfg.height_step_range
        assert (dz[hi] > 0).any() and (dz[hi] < 0).any()
    # End platform at the last stone's height.
    assert torch.allclose(tops[:, -1], tops[:, -2], atol=TOL)


def test_stones_shrink_with_difficulty_when_asked():
    cfg = TerrainConfig(stone_length_hard=0.13)
    table, levels = _table(TerrainType.HEIGHT_STONES, n_per_level=8, cfg=cfg)
    _check_common(table)  # still in walking order, not overlapping, footholds on their boxes
    d = table.difficulty[:, None]
    stones = table.box_half_size[:, 1:cfg.num_stones + 1, 0] * 2
    torch.testing.assert_close(stones, (0.3 - 0.17 * d).expand_as(stones))
    assert stones.min() >= 0.13 - TOL and stones.max() <= 0.3 + TOL
    # flat ground keeps d = 0, so full-length contiguous stones
    flat, _ = _table(TerrainType.FLAT_GROUND, n_per_level=2, cfg=cfg)
    assert torch.allclose(flat.box_half_size[:, 1:cfg.num_stones + 1, 0], torch.full((20, cfg.num_stones), 0.15))
    with pytest.raises(ValueError, match="stone_length_hard"):
        TerrainConfig(stone_length_hard=0.0)


@pytest.mark.parametrize("kind", [TerrainType.UP_STAIRS, TerrainType.DOWN_STAIRS])
def test_stairs_within_ranges_and_contiguous(kind):
    table, levels = _table(kind)
    cfg = table.cfg
    _check_common(table)
    _check_difficulty(table, levels)
    d = table.difficulty[:, None]
    c, h = table.box_center_w, table.box_half_size
    # Contiguous: every box starts where the previous ends (platform, treads, platform).
    front, back = c[..., 0] - h[..., 0], c[..., 0] + h[..., 0]
    assert torch.allclose(front[:, 1:], back[:, :-1], atol=TOL)
    # Solid staircase: every box reaches the floor.
    assert torch.allclose(c[..., 2] - h[..., 2], torch.zeros_like(c[..., 2]), atol=TOL)
    tread = 2 * h[:, 1 : cfg.num_stones + 1, 0]
    assert (tread >= cfg.stair_tread_min - TOL).all() and (tread <= cfg.stair_tread_max + TOL).all()
    riser = table.box_top_z[:, : cfg.num_stones + 1].diff(dim=1)
    if kind == TerrainType.DOWN_STAIRS:
        riser = -riser
    assert (riser >= -TOL).all()
    assert (riser <= cfg.stair_riser_range * d + TOL).all()
    assert riser[table.difficulty > 0.5].max() > 0.5 * cfg.stair_riser_range
    # One tread and riser per course by default (a regular staircase).
    assert torch.allclose(tread, tread[:, :1].expand_as(tread), atol=TOL)
    assert torch.allclose(riser, riser[:, :1].expand_as(riser), atol=1e-4)
    # Up stairs: the start platform is the lowest; down stairs: the end platform is.
    lowest = 0 if kind == TerrainType.UP_STAIRS else cfg.num_boxes - 1
    assert torch.allclose(table.box_top_z[:, lowest], torch.full((table.num_envs,), cfg.floor_clearance), atol=TOL)


def test_stairs_per_step_dims():
    table, _ = _table(TerrainType.UP_STAIRS, n_per_level=10, cfg=TerrainConfig(stair_dims_per_step=True))
    _check_common(table)
    tread = 2 * table.box_half_size[:, 1:-1, 0]
    assert (tread.std(dim=1) > 0).all()


def test_flat_ground_is_contiguous_and_flat():
    table, _ = _table(TerrainType.FLAT_GROUND, n_per_level=5)
    _check_common(table)
    c, h = table.box_center_w, table.box_half_size
    front, back = c[..., 0] - h[..., 0], c[..., 0] + h[..., 0]
    assert torch.allclose(front[:, 1:], back[:, :-1], atol=TOL)
    assert torch.allclose(table.box_top_z, torch.full_like(table.box_top_z, table.cfg.floor_clearance), atol=TOL)
    assert (table.difficulty == 0).all()

    cfg = TerrainConfig(flat_ground=True)
    flat = CourseTable(cfg, 8)
    flat.generate(None, 9)
    assert (flat.terrain_type == TerrainType.FLAT_GROUND).all()


def test_type_proportions_and_mixed_batch():
    cfg = TerrainConfig()
    n = 4000
    table = CourseTable(cfg, n)
    levels = torch.randint(0, 10, (n,), generator=torch.Generator().manual_seed(3))
    table.generate(None, levels, None, torch.Generator().manual_seed(4))
    _check_common(table)
    frac = torch.bincount(table.terrain_type, minlength=len(TerrainType)).float() / n
    expected = torch.tensor(cfg.type_proportions) / sum(cfg.type_proportions)
    assert torch.allclose(frac, expected, atol=0.03)


def test_determinism_and_partial_regeneration():
    cfg = TerrainConfig()
    a, b = CourseTable(cfg, 16), CourseTable(cfg, 16)
    lv = torch.arange(16) % 10
    a.generate(None, lv, None, torch.Generator().manual_seed(7))
    b.generate(None, lv, None, torch.Generator().manual_seed(7))
    for name in ("box_center_w", "box_half_size", "footholds_w", "goal_x", "terrain_type", "difficulty"):
        assert torch.equal(getattr(a, name), getattr(b, name)), name
    b.generate(None, lv, None, torch.Generator().manual_seed(8))
    assert not torch.equal(a.box_center_w, b.box_center_w)

    before = a.box_center_w.clone()
    ids = torch.tensor([2, 5, 11])
    height = torch.full((3,), int(TerrainType.HEIGHT_STONES))
    a.generate(ids, torch.tensor([9, 9, 9]), height, torch.Generator().manual_seed(1))
    keep = torch.ones(16, dtype=torch.bool)
    keep[ids] = False
    assert torch.equal(a.box_center_w[keep], before[keep])
    assert not torch.equal(a.box_center_w[ids], before[ids])
    assert (a.terrain_type[ids] == TerrainType.HEIGHT_STONES).all() and (a.level[ids] == 9).all()


def test_height_lookup_small_cases():
    cfg = TerrainConfig(num_stones=1)
    table = CourseTable(cfg, 2)
    # World 0: two overlapping boxes (the higher wins) and a gap; world 1: one box far away.
    table.box_center_w[:] = torch.tensor([[0.5, 0.0, 0.5], [1.0, 0.0, 0.7], [3.0, 0.0, 0.5]])
    table.box_half_size[:] = torch.tensor([[0.5, 0.5, 0.5], [0.2, 0.2, 0.1], [0.5, 0.5, 0.5]])
    table.box_center_w[1, :, 1] = 10.0
    pts = torch.tensor([[0.2, 0.0], [0.9, 0.1], [2.0, 0.0], [3.4, -0.4]]).expand(2, 4, 2)
    hit = terrain_height(pts, table)
    assert torch.allclose(hit[0], torch.tensor([1.0, 1.0, 0.0, 1.0]))
    assert torch.allclose(hit[1], torch.zeros(4))
    assert torch.allclose(terrain_height(pts[:1], table, torch.tensor([0])), hit[:1])


def test_height_scan_grid_yaw_and_clip():
    scfg = HeightScanConfig()
    pattern = grid_pattern(scfg)
    assert pattern.shape == (121, 2)
    assert torch.allclose(pattern[60], torch.zeros(2))
    assert torch.allclose(pattern.amax(dim=0), torch.tensor([0.5, 0.5]))
    assert torch.allclose(pattern[1] - pattern[0], torch.tensor([0.0, 0.1]))  # y fastest

    cfg = TerrainConfig(num_stones=1)
    table = CourseTable(cfg, 2)
    # A 1 m high block covering x > 0 only (all boxes the same), floor elsewhere.
    table.box_center_w[:] = torch.tensor([5.0, 0.0, 0.5])
    table.box_half_size[:] = torch.tensor([5.0, 5.0, 0.5])
    scanner = HeightScanner(scfg)
    pos = torch.tensor([[0.0, 0.0, 1.7], [0.0, 0.0, 1.7]])
    yaw = torch.tensor([0.0, math.pi])
    obs = scanner(pos, yaw, table).view(2, 11, 11)
    # Yaw 0: forward points (x > 0) are over the block: 1.7 - 1.0 - 0.5 = 0.2; behind: clipped 1.2 -> 1.
    assert torch.allclose(obs[0, 6:], torch.full((5, 11), 0.2), atol=1e-5)
    assert torch.allclose(obs[0, :5], torch.ones(5, 11))
    # Yaw pi: the forward half now looks back, over the floor.
    assert torch.allclose(obs[1], obs[0].flip(0).flip(1), atol=1e-5)
    low = scanner(torch.tensor([[0.0, 0.0, 0.2]]), torch.zeros(1), table, torch.tensor([0]))
    assert low.min() >= -1.0 and torch.isclose(low.view(11, 11)[6:], torch.tensor(-1.0)).all()


def test_curriculum_promotion_no_demotion_cap():
    cfg = TerrainConfig(max_level=2)
    cur = TerrainCurriculum(cfg, 3)
    ids = torch.tensor([0, 1])
    t, f = torch.tensor([True, True]), torch.tensor([True, False])
    assert cur.update(ids, t).tolist() == [0, 0]
    assert cur.update(ids, t).tolist() == [0, 0]
    assert cur.update(ids, f).tolist() == [1, 0]  # world 0: third success; world 1: streak reset
    assert cur.update(ids, t).tolist() == [1, 0]
    assert cur.update(ids, t).tolist() == [1, 0]
    assert cur.update(ids, t).tolist() == [2, 1]  # both: three in a row (world 1 after its failure)
    for _ in range(3):
        cur.update(ids, torch.tensor([False, False]))
    assert cur.levels.tolist() == [2, 1, 0]  # failures never demote; world 2 untouched
    for _ in range(12):
        cur.update(ids, t)
    assert cur.levels.tolist() == [2, 2, 0]  # capped at max_level
    stats = cur.stats()
    assert stats["terrain/level_max"] == 2.0
    assert math.isclose(stats["terrain/level_frac_2"], 2 / 3, rel_tol=1e-6)
    assert math.isclose(sum(cur.level_histogram().tolist()), 1.0, rel_tol=1e-6)
    lv = random_levels(cfg, 1000, torch.Generator().manual_seed(0))
    assert lv.min() == 0 and lv.max() == 2


def test_weighted_random_levels_follow_their_weights_and_never_draw_a_zero_weight():
    cfg = TerrainConfig(max_level=3)
    cdf = level_cdf([0, 1, 0, 3], cfg.max_level)
    assert torch.allclose(cdf, torch.tensor([0.0, 0.25, 0.25, 1.0]))
    lv = random_levels(cfg, 40000, torch.Generator().manual_seed(0), cdf=cdf)
    frac = torch.bincount(lv, minlength=4).double() / lv.numel()
    assert frac[0] == 0 and frac[2] == 0  # weight 0: never
    assert abs(frac[1].item() - 0.25) < 0.01 and abs(frac[3].item() - 0.75) < 0.01  # binomial sd ~0.002
    # one level only: every draw, even a uniform sample at rounding distance below 1
    only_top = random_levels(cfg, 1000, torch.Generator().manual_seed(1), cdf=level_cdf([0, 0, 0, 2.5], 3))
    assert (only_top == 3).all()


@pytest.mark.parametrize("weights, match", [([1, 1], "one entry per level"), ([1, -1, 1], "non-negative"),
                                            ([0, 0, 0], "not all zero"), ([1, float("nan"), 1], "finite")])
def test_bad_level_weights_are_errors_that_say_why(weights, match):
    with pytest.raises(ValueError, match=match):
        level_cdf(weights, 2)


def test_config_validation():
    with pytest.raises(ValueError, match="type_proportions"):
        TerrainConfig(type_proportions=(1.0, 0.0))
    with pytest.raises(ValueError, match="max_level"):
        TerrainConfig(max_level=10)


def test_sorted_lookup_equals_the_general_one_on_every_course_type():
    """The per-step binary-search lookup gives the same heights as the all-boxes comparison."""
    import torch

    from robot_rl.terrains import CourseTable, TerrainConfig, terrain_height, terrain_height_sorted

    cfg = TerrainConfig(type_proportions=(1.0, 1.0, 1.0, 1.0, 1.0))
    table = CourseTable(cfg, 200, "cpu")
    gen = torch.Generator().manual_seed(5)
    table.generate(None, torch.randint(0, 10, (200,), generator=gen), generator=gen)
    x = torch.rand(200, 500, generator=gen) * 14.0 - 0.5
    y = (torch.rand(200, 500, generator=gen) - 0.5) * 1.2
    pts = torch.stack((x, y), dim=-1)
    assert torch.equal(terrain_height_sorted(pts, table), terrain_height(pts, table))


def test_curriculum_state_round_trip_and_a_different_world_count():
    from robot_rl.terrains.curriculum import TerrainCurriculum

    cfg = TerrainConfig(max_level=5)
    a = TerrainCurriculum(cfg, 6)
    a.levels.copy_(torch.tensor([0, 1, 2, 3, 4, 5]))
    a.streak.copy_(torch.tensor([1, 0, 1, 0, 1, 0]))
    b = TerrainCurriculum(cfg, 6)
    held = b.levels  # captured graphs hold this tensor: loading must write into it
    b.load_state_dict(a.state_dict())
    assert b.levels is held and b.levels.tolist() == [0, 1, 2, 3, 4, 5] and b.streak.tolist() == [1, 0, 1, 0, 1, 0]
    # 1000 worlds from a 4-world state: only saved levels, in about their proportions, no streaks
    c = TerrainCurriculum(cfg, 1000)
    c.load_state_dict({"levels": torch.tensor([1, 1, 1, 4]), "streak": torch.tensor([2, 2, 2, 2])},
                      generator=torch.Generator().manual_seed(0))
    assert set(c.levels.tolist()) == {1, 4} and 0.2 < float((c.levels == 4).float().mean()) < 0.3
    assert int(c.streak.sum()) == 0
    low = TerrainCurriculum(TerrainConfig(max_level=2), 6)
    low.load_state_dict(a.state_dict())
    assert low.levels.tolist() == [0, 1, 2, 2, 2, 2]  # capped to this config's max_level
    with pytest.raises(ValueError, match="damaged"):
        b.load_state_dict({"levels": torch.tensor([-1, 0, 0, 0, 0, 0]), "streak": torch.zeros(6)})
