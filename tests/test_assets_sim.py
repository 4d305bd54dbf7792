"""The G1 model and the batched simulation, checked against plain MuJoCo and hand-made cases."""

import mujoco
import numpy as np
import pytest
import torch

from robot_rl.assets import g1
from robot_rl.envs.manager_based_env import EnvCfg, build_scene
from robot_rl.sim import SimConfig, Simulation
from robot_rl.terrains import CourseTable, StoneWriter


@pytest.fixture(scope="module")
def scene():
    cfg = EnvCfg()
    return cfg, build_scene(cfg)


def test_g1_has_21_pd_joints_with_numbers_page_gains(scene):
    _, m = scene
    assert m.nu == 21
    assert [m.actuator(i).name for i in range(m.nu)] == [n.removesuffix("_joint") for n in g1.G1_JOINT_NAMES]
    for name in g1.LOCKED_JOINT_NAMES:
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name) == -1
    knee = m.actuator("left_knee")
    assert knee.gainprm[0] == pytest.approx(150.0) and knee.biasprm[2] == pytest.approx(-4.0)
    assert m.actuator("left_ankle_pitch").forcerange[1] == pytest.approx(50.0)
    assert m.actuator("right_elbow").forcerange[1] == pytest.approx(25.0)
    assert m.dof_armature[m.joint("left_hip_pitch_joint").dofadr[0]] == pytest.approx(0.01)
    # no mesh collision geoms remain; every robot collision geom is a primitive
    robot_geoms = [i for i in range(m.ngeom) if m.geom_contype[i] == g1.ROBOT_CONTYPE]
    assert robot_geoms and all(m.geom_type[i] != mujoco.mjtGeom.mjGEOM_MESH for i in robot_geoms)
    assert m.nmesh == 0


def test_default_keyframe_puts_midsoles_on_the_foothold(scene):
    cfg, m = scene
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("default").id)
    mujoco.mj_kinematics(m, d)
    for site in g1.FOOT_SITE_NAMES:
        assert d.site(site).xpos[2] == pytest.approx(0.0, abs=0.01)
    assert d.qpos[m.joint("left_knee_joint").qposadr[0]] == pytest.approx(0.46)


def _warp_and_plain_on_spawn(cfg: EnvCfg, sim_cfg: SimConfig):
    """Two MuJoCo-Warp worlds and a plain-MuJoCo ``MjData`` of the same model, all at the keyframe
    stood on the start platform's spawn foothold."""
    sim = Simulation(build_scene(cfg, keyframe_on_spawn=True), 2, sim_cfg, device="cpu")
    d = mujoco.MjData(sim.mj_model)
    mujoco.mj_resetDataKeyframe(sim.mj_model, d, 0)
    return sim, d


def _control_step(sim: Simulation, d: mujoco.MjData) -> None:
    """One control step of both engines: ``sim.step()`` and its ``decimation`` physics steps in C."""
    sim.step()
    for _ in range(sim.cfg.decimation):
        mujoco.mj_step(sim.mj_model, d)


def test_warp_matches_plain_mujoco_for_a_short_rollout(scene):
    """MuJoCo-Warp and C MuJoCo integrate the same model to the same state (first 0.1 s), the robot
    standing on the start platform (at the origin it would stand half inside it, where the solver's
    iteration cap, not the engines, decides the difference: scripts/compare_warp_mujoco.py)."""
    cfg, _ = scene
    sim, d = _warp_and_plain_on_spawn(cfg, SimConfig())
    for _ in range(5):
        _control_step(sim, d)
    qpos = sim.data.qpos.numpy()
    # 4.0 and 4.1: <= 6e-7 over these steps, float32 rounding (plain MuJoCo moves by 1.6e-6 from a 1e-6
    # start offset); 2e-5 leaves room for other CPUs, and different contacts or physics would be 1e-3 and up
    np.testing.assert_allclose(qpos[0], d.qpos, atol=2e-5)
    np.testing.assert_allclose(qpos[1], qpos[0], atol=1e-6)


def test_solver_iterations_used_match_plain_mujoco_and_stop_at_the_cap(scene):
    """Simulation.solver_iterations_used(): each world's Newton iterations of its last physics step,
    as C MuJoCo counts them (``MjData.solver_niter``) for the same steps; at a cap of 1 every world
    stops there."""
    cfg, _ = scene
    for cap in (1, 20):
        sim, d = _warp_and_plain_on_spawn(cfg, SimConfig(solver_iterations=cap))
        for _ in range(3):
            _control_step(sim, d)
            used = sim.solver_iterations_used().tolist()
            assert used == [int(d.solver_niter[0])] * 2
        if cap == 1:
            assert used == [1, 1]
        else:
            assert 1 < used[0] < cap


def test_geom_xmat_matches_plain_mujoco(scene):
    """Simulation.geom_xmat(): MuJoCo-Warp 4.0's geom_xmat, or 4.1's geom_xquat as matrices."""
    cfg, _ = scene
    m = build_scene(cfg)
    m.key_qpos[0, 3:7] = np.array([0.9, 0.1, 0.3, 0.2]) / np.linalg.norm([0.9, 0.1, 0.3, 0.2])
    sim = Simulation(m, 2, SimConfig(), device="cpu")
    d = mujoco.MjData(sim.mj_model)
    mujoco.mj_resetDataKeyframe(sim.mj_model, d, 0)
    mujoco.mj_kinematics(sim.mj_model, d)
    xmat = sim.geom_xmat().numpy()
    assert xmat.shape == (2, m.ngeom, 3, 3)
    np.testing.assert_allclose(xmat[0], d.geom_xmat.reshape(-1, 3, 3), atol=1e-6)


def _stand(sim, course, writer, standing_worlds=(0,), steps=50):
    """Spawn the robot on each world's foothold, hold the default pose, return the deepest
    penetration [m] seen in ``standing_worlds``."""
    writer.write(course)
    sim.reset(torch.arange(sim.num_envs))
    qpos = sim.init_qpos.repeat(sim.num_envs, 1)
    qpos[:, 0:3] = course.spawn_pos_w + torch.tensor([0.0, 0.0, 0.785])
    sim.data.qpos.copy_(qpos)
    sim.forward_kinematics()
    min_dist = 0.0
    for _ in range(steps):
        sim.step()
        nacon = int(sim.data.nacon[0])
        if nacon:
            dist, world = sim.contact.dist[:nacon], sim.contact.worldid[:nacon]
            mine = torch.isin(world, torch.tensor(standing_worlds, dtype=world.dtype))
            if mine.any():
                min_dist = min(min_dist, float(dist[mine].min()))
    return min_dist


def test_robot_stands_on_moved_stone_and_falls_where_it_was_moved_away(scene):
    cfg, m = scene
    sim = Simulation(m, 3, SimConfig(), device="cpu")
    course = CourseTable(cfg.terrain, 3, "cpu")
    course.generate(None, 0)
    writer = StoneWriter(sim.mj_model, sim.wp_model, sim.wp_data, cfg.terrain)
    # world 1: the start platform (box 0) moved 0.4 m sideways, and the robot spawned there too
    course.box_center_w[1, 0, 1] += 0.4
    course.spawn_pos_w[1, 1] += 0.4
    # world 2: the start platform moved far away; the robot spawns where it used to be
    course.box_center_w[2, 0, 1] += 5.0
    min_dist = _stand(sim, course, writer, standing_worlds=(0, 1), steps=50)  # 1 s
    z = sim.data.qpos[:, 2]
    top = course.spawn_pos_w[:, 2]
    assert (z[:2] - top[:2] > 0.7).all(), f"robot did not stand: pelvis above foothold {z - top}"
    assert z[2] - top[2] < 0.3, "robot should have fallen where the platform was moved away"
    assert min_dist > -0.005, f"penetration {min_dist:.4f} m exceeds 5 mm"


def test_max_penetration_reads_a_robot_pushed_into_the_platform(scene):
    """The benchmark's contact-quality figure: a robot spawned 3 cm too low reads over 1 cm more
    than one spawned at the right height (under 5 mm), after one 5 ms physics step."""
    cfg, m = scene
    sim = Simulation(m, 1, SimConfig(decimation=1), device="cpu")
    course = CourseTable(cfg.terrain, 1, "cpu")
    course.generate(None, 0)
    StoneWriter(sim.mj_model, sim.wp_model, sim.wp_data, cfg.terrain).write(course)
    readings = {}
    for sink in (0.0, 0.03):
        sim.reset(torch.arange(1))
        qpos = sim.init_qpos.repeat(1, 1)
        qpos[:, 0:3] = course.spawn_pos_w + torch.tensor([0.0, 0.0, 0.785 - sink])
        sim.data.qpos.copy_(qpos)
        sim.forward_kinematics()
        sim.step()  # collision runs at the start of the step, on the pose set above
        readings[sink] = sim.max_penetration()
    assert readings[0.0] < 0.005
    assert 0.01 < readings[0.03] - readings[0.0] and readings[0.03] < 0.04, readings


def test_resized_stone_supports_the_robot(scene):
    cfg, m = scene
    sim = Simulation(m, 2, SimConfig(), device="cpu")
    course = CourseTable(cfg.terrain, 2, "cpu")
    course.generate(None, 0)
    writer = StoneWriter(sim.mj_model, sim.wp_model, sim.wp_data, cfg.terrain)
    # shrink the platform to 4 cm wide in both worlds: a stance on it is impossible ...
    course.box_half_size[:, 0, 1] = 0.02
    # ... except in world 0, where it is widened back to 1.5 m
    course.box_half_size[0, 0, 1] = 0.75
    _stand(sim, course, writer, steps=50)
    z = sim.data.qpos[:, 2] - course.spawn_pos_w[:, 2]
    assert z[0] > 0.7 and z[1] < 0.3, f"pelvis heights above the foothold: {z}"


def test_health_check_flags_nonfinite_state_and_overflow():
    """Eight balls on a plane need 8 contacts and 32 rows: buffers of 2 and 8 must overflow."""
    xml = "<mujoco><worldbody><geom type='plane' size='5 5 .1'/>" + "".join(
        f"<body pos='{i * 0.3} 0 0.2'><freejoint/><geom type='sphere' size='0.1'/></body>" for i in range(8)
    ) + "</worldbody></mujoco>"
    m = mujoco.MjModel.from_xml_string(xml)
    sim = Simulation(m, 3, SimConfig(nconmax=2, njmax=8, per_world_fields=()), device="cpu")
    healthy = Simulation(m, 3, SimConfig(per_world_fields=()), device="cpu")
    sim.data.qvel[1, 0] = float("nan")
    for _ in range(10):
        sim.step()
        healthy.step()
    bad, n_overflow, n_nonfinite = sim.check_health()
    assert bool(bad.all()) and int(n_overflow) == 3 and int(n_nonfinite) >= 1
    assert not bool(healthy.check_health()[0].any())
    sim.reset(torch.tensor([0, 1, 2]))
    assert torch.isfinite(sim.data.qvel).all()
    assert int((sim.data.overflow != 0).sum()) == 0
