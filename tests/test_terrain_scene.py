"""Courses inside MuJoCo-Warp (warp's CPU device): per-world boxes, rays, dropped boxes."""

import mujoco
import mujoco_warp as mjw
import pytest
import torch
import warp as wp
from mujoco_warp._src.types import vec6

from robot_rl.terrains import (
    CourseTable,
    HeightScanner,
    StoneWriter,
    TerrainConfig,
    TerrainType,
    add_stones_to_spec,
    terrain_batch_sizes,
    terrain_height,
    tile_model_fields,
)

PROBE_HALF = 0.05


@pytest.fixture(scope="module")
def scene():
    """Stones + a free 10 cm probe box, compiled once for the module."""
    cfg = TerrainConfig()
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.005
    add_stones_to_spec(spec, cfg)
    probe = spec.worldbody.add_body(name="probe", pos=[0.0, 0.0, 8.0])
    probe.add_freejoint()
    probe.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[PROBE_HALF] * 3, mass=1.0)
    mjm = spec.compile()
    return cfg, mjm, mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_BODY, "probe")


def _sim(mjm, cfg, nworld):
    model = mjw.put_model(mjm)
    tile_model_fields(model, nworld)
    data = mjw.make_data(mjm, nworld=nworld, nconmax=16, njmax=64)
    return model, data, StoneWriter(mjm, model, data, cfg)


def test_model_layout_and_tiling(scene):
    cfg, mjm, _ = scene
    assert mjm.nmocap == cfg.num_boxes
    floor = mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_GEOM, "terrain_floor")
    assert mjm.geom_type[floor] == mujoco.mjtGeom.mjGEOM_PLANE and mjm.geom_condim[floor] == cfg.condim
    model = mjw.put_model(mjm)
    data = mjw.make_data(mjm, nworld=2)
    with pytest.raises(ValueError, match="tile_model_fields"):
        StoneWriter(mjm, model, data, cfg)
    tile_model_fields(model, 2)
    assert model.geom_size.shape == (2, mjm.ngeom)
    assert model.geom_rbound.shape == (2, mjm.ngeom)
    assert model.geom_aabb.shape == (2, mjm.ngeom, 2)
    assert torch.equal(wp.to_torch(model.geom_size)[1], torch.from_numpy(mjm.geom_size).float())
    batched = mjw.put_model(mjm, batch_sizes=terrain_batch_sizes(2))
    assert batched.geom_aabb.shape == (2, mjm.ngeom, 2)
    # The writer's bounds match what MuJoCo computes for the same box sizes.
    writer = StoneWriter(mjm, model, data, cfg)
    writer.write(_default_like(cfg, 2))
    k = writer.geom_ids
    assert torch.allclose(wp.to_torch(model.geom_rbound)[0, k], torch.from_numpy(mjm.geom_rbound[k.numpy()]).float())
    aabb = wp.to_torch(model.geom_aabb)[0, k].reshape(-1, 6)
    assert torch.allclose(aabb, torch.from_numpy(mjm.geom_aabb[k.numpy()]).float())


def _default_like(cfg, n):
    """A table holding the compiled model's own (flat-ground) boxes."""
    table = CourseTable(cfg, n)
    table.generate(None, 0, torch.full((n,), int(TerrainType.FLAT_GROUND)))
    return table


def test_lookup_matches_mujoco_warp_rays(scene):
    cfg, mjm, probe = scene
    nworld = 3
    model, data, writer = _sim(mjm, cfg, nworld)
    table = CourseTable(cfg, nworld)
    types = torch.tensor([int(TerrainType.HEIGHT_STONES), int(TerrainType.UP_STAIRS), int(TerrainType.DOWN_STAIRS)])
    table.generate(None, torch.tensor([9, 9, 6]), types, torch.Generator().manual_seed(5))
    writer.write(table)
    mjw.kinematics(m=model, d=data)

    g = torch.Generator().manual_seed(6)
    n_rand = 600
    length = table.box_center_w[:, -1, 0] + table.box_half_size[:, -1, 0]
    rand_x = torch.rand(nworld, n_rand, generator=g) * (length[:, None] + 1.0) - 0.5
    rand_y = (torch.rand(nworld, n_rand, generator=g) * 2 - 1) * 0.6
    scanner = HeightScanner(cfg.height_scan)
    pelvis = table.footholds_w[:, 7] + torch.tensor([0.05, 0.1, 0.8])
    yaw = torch.tensor([0.0, 0.4, -2.5])
    grid = scanner.points_w(pelvis, yaw)
    pts = torch.cat([torch.stack([rand_x, rand_y], dim=-1), grid], dim=1)  # [nworld, P, 2]
    nray = pts.shape[1]

    z0 = 10.0
    pnt = torch.cat([pts, torch.full((nworld, nray, 1), z0)], dim=-1).contiguous()
    vec = torch.zeros_like(pnt)
    vec[..., 2] = -1.0
    dist = wp.zeros((nworld, nray), dtype=float)
    geomid = wp.zeros((nworld, nray), dtype=int)
    normal = wp.zeros((nworld, nray), dtype=wp.vec3)
    exclude = wp.array([probe] * nray, dtype=int)
    mjw.rays(
        model,
        data,
        wp.from_torch(pnt, dtype=wp.vec3),
        wp.from_torch(vec.contiguous(), dtype=wp.vec3),
        vec6(-1.0, -1.0, -1.0, -1.0, -1.0, -1.0),
        True,
        exclude,
        dist,
        geomid,
        normal,
    )
    ray_z = z0 - wp.to_torch(dist)
    assert (wp.to_torch(dist) > 0).all()

    lookup = terrain_height(pts, table)
    # Away from box edges (1 cm) the lookup must agree with the rays to 1 mm.
    c, h = table.box_center_w, table.box_half_size
    ex = ((pts[:, :, None, 0] - c[:, None, :, 0]).abs() - h[:, None, :, 0]).abs() < 0.01
    ey = ((pts[:, :, None, 1] - c[:, None, :, 1]).abs() - h[:, None, :, 1]).abs() < 0.01
    keep = ~(ex | ey).any(dim=-1)
    assert keep.sum() > 0.8 * keep.numel()
    err = (lookup - ray_z).abs()[keep]
    assert err.max() < 1e-3, f"max |lookup - rays| = {err.max():.4g} m"
    # Both hit the floor and stones somewhere, in every world.
    assert ((lookup == 0) & keep).any(dim=1).all() and ((lookup > 0.9) & keep).any(dim=1).all()

    # The scan observation from the rays' hit heights matches the scanner's.
    grid_keep = keep[:, n_rand:]
    obs = scanner(pelvis, yaw, table)
    obs_rays = (pelvis[:, 2:3] - ray_z[:, n_rand:] - 0.5).clamp(-1, 1)
    assert (obs - obs_rays).abs()[grid_keep].max() < 1e-3


def test_dropped_box_lands_on_written_stones(scene):
    cfg, mjm, _ = scene
    nworld = 4
    model, data, writer = _sim(mjm, cfg, nworld)
    table = CourseTable(cfg, nworld)
    table.generate(None, 5, torch.full((nworld,), int(TerrainType.HEIGHT_STONES)), torch.Generator().manual_seed(2))
    for name in ("box_center_w", "box_half_size", "footholds_w"):
        getattr(table, name)[1:] = getattr(table, name)[0]
    k = 6
    offset_y = 0.6  # beyond the stone's half width (0.375) but on a 0.8 m half-width stone
    table.box_center_w[1, k, 1] = 3.0  # world 1: stone k moved away
    table.box_half_size[2, k, 1] = 0.8  # world 2: stone k widened; world 3: the same drop misses
    writer.write(table)
    assert torch.allclose(wp.to_torch(data.mocap_pos)[1, writer.mocap_ids[k]], table.box_center_w[1, k])

    stone = table.box_center_w[0, k]
    top = table.box_top_z[0, k]
    qpos = wp.to_torch(data.qpos)
    qpos[:, 0] = stone[0]
    qpos[:, 1] = torch.tensor([0.0, 0.0, offset_y, offset_y])
    qpos[:, 2] = top + 0.3
    qpos[:, 3:7] = torch.tensor([1.0, 0.0, 0.0, 0.0])

    mjw.forward(model, data)
    assert int(wp.to_torch(data.nacon)[0]) == 0  # stones, platforms and floor never collide with each other
    for _ in range(200):  # 1 s
        mjw.step(model, data)

    z = wp.to_torch(data.qpos)[:, 2]
    on_stone = top + PROBE_HALF
    assert abs(z[0] - on_stone) < 0.01, "world 0: the box should rest on stone k"
    assert abs(z[1] - PROBE_HALF) < 0.01, "world 1: stone k was moved away, the box should reach the floor"
    assert abs(z[2] - on_stone) < 0.01, "world 2: the widened stone should hold the box"
    assert abs(z[3] - PROBE_HALF) < 0.01, "world 3: the unwidened stone should miss the box"
    assert (wp.to_torch(data.qpos)[0, :2] - stone[:2]).abs().max() < 0.05
