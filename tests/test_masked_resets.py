"""Masked (graph-capturable) resets do what the indexed resets do, on the CPU."""

import pytest
import torch

from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.envs.tasks import task_cfg_factory


@pytest.fixture(scope="module")
def env():
    cfg = task_cfg_factory("G1-Stones-Teacher")()
    cfg.num_envs = 4
    cfg.masked_resets = True
    cfg.episode_log_every = 2
    e = ManagerBasedRLEnv(cfg, device="cpu")
    yield e
    e.close()


def test_finished_world_restarts_on_a_new_course_and_others_keep_going(env):
    env.reset()
    for _ in range(3):
        env.step(torch.zeros(4, env.num_actions))
    before = {k: getattr(env.terrain.table, k).clone() for k in ("box_center_w", "footholds_w")}
    planner_idx = env.reference.planner.stance_index.clone()
    steps = env.episode_length_buf.clone()
    env.sim.data.qpos[1, 1] = 1.0  # off the lane: world 1 terminates this step
    env.sim.forward_kinematics()
    obs, rew, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert done.tolist() == [False, True, False, False]
    keep = torch.tensor([0, 2, 3])
    assert torch.equal(env.terrain.table.box_center_w[keep], before["box_center_w"][keep])
    assert not torch.equal(env.terrain.table.footholds_w[1], before["footholds_w"][1])
    assert env.episode_length_buf[1] == 0 and torch.equal(env.episode_length_buf[keep], steps[keep] + 1)
    # the robot stands on its new spawn with zero velocity, kinematics refreshed
    spawn = env.terrain.table.spawn_pos_w[1]
    assert torch.allclose(env.robot.root_pos_w[1], spawn + torch.tensor([0.0, 0.0, 0.785]))
    assert float(env.sim.data.qvel[1].abs().max()) == 0.0
    assert torch.allclose(env.robot.foot_pos_w[1, :, 2], spawn[2].expand(2), atol=0.01)
    # the written stones are the new course's
    writer = env.terrain.writer
    assert torch.allclose(writer.mocap_pos[1, writer.mocap_ids], env.terrain.table.box_center_w[1])
    # planner restarted in world 1 only
    planner = env.reference.planner
    assert planner.stance_index[1] == 0 and bool(planner._needs_init[1])  # restarts at the next update
    assert not planner._needs_init[keep].any() and torch.equal(planner.stance_index[keep], planner_idx[keep])


def test_episode_statistics_are_means_over_finished_episodes(env):
    env.reset()
    env._episode_stats.emit()
    env._steps_since_log = 0
    env.sim.data.qpos[[0, 2], 1] = 1.0
    env.sim.forward_kinematics()
    _, _, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert done.sum() == 2 and extras["log"] == {}
    _, _, _, extras = env.step(torch.zeros(4, env.num_actions))
    log = extras["log"]
    assert float(log["Episode/count"]) >= 2
    assert float(log["Episode_Termination/off_course_lateral"]) == pytest.approx(2 / float(log["Episode/count"]))
    assert "Episode_Reward/clf" in log and "Health/overflow_resets" in log


def test_reset_events_are_refused_with_masked_resets():
    from robot_rl.envs.managers.event_manager import EventTermCfg

    cfg = task_cfg_factory("G1-Flat-Baseline")()
    cfg.num_envs = 2
    cfg.masked_resets = True
    cfg.events["friction_each_episode"] = EventTermCfg(func="randomize_foot_friction", mode="reset")
    with pytest.raises(ValueError, match="masked_resets"):
        ManagerBasedRLEnv(cfg, device="cpu")


def test_planner_masked_reset_equals_indexed_reset():
    import copy

    from robot_rl.references.planner import SteppingPlanner

    n, m = 6, 27
    gen = torch.Generator().manual_seed(1)
    foot = torch.cumsum(torch.rand(n, m, 3, generator=gen) * torch.tensor([0.4, 0.0, 0.05]), dim=1)
    pl = SteppingPlanner(n, m)
    pl.reset(None, foot, standing=torch.zeros(n, dtype=torch.bool))
    quat = torch.tensor([1.0, 0.0, 0.0, 0.0]).expand(n, 4)
    for k in range(12):
        t = torch.full((n,), 0.02 * k)
        com = foot[:, 0] + torch.tensor([0.05 * k, 0.0, 0.72])
        pl.update(t, com, torch.tensor([0.5, 0.0, 0.0]).expand(n, 3), torch.full((n,), 0.3),
                  foot[:, 0], foot[:, 0] + torch.tensor([0.0, -0.2, 0.0]), quat, quat)
    a, b = copy.deepcopy(pl), copy.deepcopy(pl)
    mask = torch.tensor([True, False, True, False, False, True])
    new_foot = foot + 1.0
    standing = torch.tensor([False, True, True, False, True, False])
    a.reset(mask.nonzero().squeeze(-1), new_foot[mask], standing=standing[mask])
    b.reset_masked(mask, new_foot, standing)
    for name, value in vars(a).items():
        if isinstance(value, torch.Tensor):
            assert torch.equal(value, getattr(b, name)), name


def test_graph_sections_make_no_host_copies(env):
    """What a CUDA graph capture refuses, looked for on the CPU (``op_count._breaks_capture``): e.g. an
    ``index_put_`` whose value is a 0-dim tensor (a Python scalar, which PyTorch creates on the host
    and copies to the GPU), a boolean-mask index, a ``nonzero`` or an ``.item()`` (host syncs). The
    H100 run of 2026-12-13 lost its masked-reset graph to such a scalar write (4 ms of eager resets
    per step)."""
    from robot_rl.utils.op_count import capture_breakers

    env.reset()
    env.step(torch.zeros(4, env.num_actions))
    found = capture_breakers(env._post_physics)
    env._done_buf[[1, 2]] = True  # two worlds finish (set outside the scan: this write is the test's)
    found += capture_breakers(env._reset_masked)
    found += capture_breakers(env._observe)
    assert not found, found


def test_a_nan_world_is_reset_but_not_averaged_into_the_episode_statistics(env):
    env.reset()
    env._episode_stats.emit()
    env._steps_since_log = 0
    env.sim.data.qvel[0, :] = float("nan")  # broken
    env.sim.data.qpos[2, 1] = 1.0           # an ordinary termination
    env.sim.forward_kinematics()
    _, _, done, _ = env.step(torch.zeros(4, env.num_actions))
    assert done[[0, 2]].all()
    _, _, _, extras = env.step(torch.zeros(4, env.num_actions))
    log = extras["log"]
    assert float(log["Episode/count"]) == pytest.approx(1.0)
    assert all(bool(torch.isfinite(v)) for k, v in log.items() if k.startswith("Episode"))
    assert float(log["Health/nonfinite_resets"]) >= 1
