"""robot-rl play: the .rrd recording holds the robot, stones, footholds and plots of every world."""

import numpy as np
import pytest
import torch

from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.envs.tasks import task_cfg_factory
from robot_rl.tools.loading import evaluation_env_cfg
from robot_rl.tools.play import EnvLogger, play
from robot_rl.tools.rerun_log import RerunScene, mat_to_quat_xyzw, recorded_entities, recorded_points
from robot_rl.training.train import resolve_train_cfg, train


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    return train(resolve_train_cfg([], ["task=G1-Flat-Baseline", "env.num_envs=4", "agent.max_iterations=1",
                                        "agent.num_steps_per_env=4", "device=cpu", f"log_root={root}"]))


def test_play_writes_a_recording_with_every_world(run_dir, tmp_path):
    out = play(run_dir, out=tmp_path / "run.rrd", num_worlds=2, steps=40, device="cpu", terrain="height",
               difficulty=1.0)
    assert out == tmp_path / "run.rrd" and out.stat().st_size > 0
    entities = recorded_entities(out)
    for w in (0, 1):
        for path in ("robot/capsules", "robot/bodies", "terrain/stones", "terrain/footholds", "com/actual"):
            assert f"/world_{w}/{path}" in entities, (w, path, sorted(entities))
        assert f"/plots/world_{w}/vx" in entities
    assert "/world_2/robot/capsules" not in entities


class _StubReference:
    def __init__(self, n):
        self.y_des = torch.zeros(n, 21)
        self.y_act = torch.zeros(n, 21)
        self.V = torch.ones(n)
        self.T_s = torch.full((n,), 0.4)
        self.stance_side = torch.zeros(n, dtype=torch.long)
        self.next_foothold_w = torch.zeros(n, 3)


def test_reference_entities_when_the_env_has_a_planner(tmp_path):
    cfg = evaluation_env_cfg(task_cfg_factory("G1-Stones-Baseline")(), 2)
    env = ManagerBasedRLEnv(cfg, device="cpu")
    env.reference = _StubReference(2)
    env.reference.y_des[:, 2] = 0.7  # CoM 0.7 m above the stance midsole
    scene = RerunScene("test", tmp_path / "ref.rrd")
    logger = EnvLogger(env, scene, num_worlds=2, world_spacing=2.0)
    scene.set_time(0.0, 0)
    logger.log_terrain(logger.worlds)
    logger.log_frame()
    scene.close()
    entities = recorded_entities(tmp_path / "ref.rrd")
    for name in ("/world_0/com/reference", "/world_1/reference/next_foothold", "/plots/world_0/T_s",
                 "/plots/world_1/V", "/plots/world_0/com_x/desired", "/plots/world_0/swing_x/actual"):
        assert name in entities, name


def test_logged_positions_are_the_simulators(tmp_path):
    """What the recording shows is where the simulated robot is: the CoM logged for each world is the
    env's, after some steps of a random policy (so the worlds differ)."""
    cfg = evaluation_env_cfg(task_cfg_factory("G1-Flat-Baseline")(), 2)
    env = ManagerBasedRLEnv(cfg, device="cpu")
    env.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(5):
        env.step(torch.rand(2, env.num_actions, generator=gen) * 2 - 1)
    scene = RerunScene("test", tmp_path / "pos.rrd")
    logger = EnvLogger(env, scene, num_worlds=2, world_spacing=2.0)
    scene.set_time(0.0, 0)
    logger.log_frame()
    scene.close()
    com = env.robot.com_pos_w.numpy()
    assert not np.allclose(com[0], com[1])
    for w in (0, 1):
        (logged,) = recorded_points(tmp_path / "pos.rrd", f"/world_{w}/com/actual")
        np.testing.assert_allclose(logged[0], com[w], atol=1e-6)


def test_rotation_to_quaternion_matches_mujoco_convention():
    angle = 0.3
    rz = np.array([[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0], [0.0, 0.0, 1.0]])
    q = mat_to_quat_xyzw(np.stack([np.eye(3), rz]))
    np.testing.assert_allclose(q[0], [0.0, 0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(q[1], [0.0, 0.0, np.sin(angle / 2), np.cos(angle / 2)], atol=1e-12)
