"""The manager-based env: shapes, dtypes, resets, terms, and the rsl-rl adapter."""

import pytest
import torch

from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.envs.managers.reward_manager import RewardTermCfg
from robot_rl.envs.managers.terms import resolve_term
from robot_rl.envs.tasks import task_cfg_factory
from robot_rl.envs.vecenv import RslRlVecEnv


@pytest.fixture(scope="module")
def env():
    cfg = task_cfg_factory("G1-Stones-Baseline")()
    cfg.num_envs = 4
    cfg.masked_resets = False  # the indexed path logs every step; tests/test_masked_resets.py covers the default
    e = ManagerBasedRLEnv(cfg, device="cpu")
    yield e
    e.close()


def test_step_shapes_and_dtypes(env):
    obs, rew, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert env.num_actions == 21
    assert obs["policy"].shape == (4, 193) and obs["policy"].dtype == torch.float32
    assert obs["critic"].shape[0] == 4 and obs["critic"].shape[1] > 193
    assert rew.shape == (4,) and rew.dtype == torch.float32 and torch.isfinite(rew).all()
    assert done.shape == (4,) and done.dtype == torch.bool
    assert extras["time_outs"].shape == (4,) and extras["time_outs"].dtype == torch.bool
    assert "Health/overflow_resets" in extras["log"]


def test_student_observation_layout(env):
    dims = env.observation_manager.term_dims("policy")
    assert dims == {"base_ang_vel": 3, "projected_gravity": 3, "velocity_command": 3, "joint_pos": 21,
                    "joint_vel": 21, "last_action": 21, "height_scan": 121}


def test_spawn_stands_on_its_course(env):
    env.reset()
    feet = env.robot.foot_pos_w
    spawn = env.terrain.table.spawn_pos_w
    assert torch.allclose(feet[..., 2], spawn[:, None, 2].expand(-1, 2), atol=0.01)
    # standing upright on the platform: the height scan under the pelvis reads ~ 0.785 - 0.5
    from robot_rl.envs.mdp.observations import height_scan

    scan = height_scan(env)  # the term itself: the group adds noise in this task
    assert torch.allclose(scan[:, 60], torch.full((4,), 0.285), atol=0.02)
    noisy = env.observation_manager.compute()["policy"][:, -121:]
    assert (noisy - scan).abs().max() <= 0.1 + 1e-6 and not torch.equal(noisy, scan)


def test_noise_is_in_the_terms_units_before_the_scale(env):
    """joint_vel: noise 1.5 rad/s, scale 0.05 -> at most 0.075 off in the observation (IsaacLab's order)."""
    from robot_rl.envs.mdp.observations import joint_vel

    env.reset()
    env.step(torch.zeros(4, env.num_actions))
    layout = env.observation_manager.term_dims("policy")
    names = list(layout)
    start = sum(layout[n] for n in names[: names.index("joint_vel")])
    clean = joint_vel(env) * 0.05
    devs = torch.stack([env.observation_manager.compute()["policy"][:, start:start + layout["joint_vel"]] - clean
                        for _ in range(20)])
    assert devs.abs().max() <= 0.075 + 1e-6
    assert devs.abs().max() > 0.05  # the noise is there, uniform over +/-0.075


def test_terminated_world_is_reset_and_logged(env):
    env.reset()
    env.sim.data.qpos[2, 1] = 1.0  # push world 2 off the lane: |y| > 0.375 terminates
    env.sim.forward_kinematics()
    obs, rew, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert bool(done[2]) and not bool(done[[0, 1, 3]].any())
    assert not bool(extras["time_outs"][2])
    assert extras["log"]["Episode_Termination/off_course_lateral"] == pytest.approx(1.0)
    assert float(extras["log"]["Episode/count"]) == 1.0  # what the logger weighs this step's means by
    assert env.episode_length_buf[2] == 0 and env.episode_length_buf[0] > 0
    assert abs(float(env.robot.root_pos_w[2, 1])) < 0.01


def test_nan_action_is_rejected_by_shape_and_nan_state_is_reset(env):
    with pytest.raises(ValueError, match="action shape"):
        env.step(torch.zeros(3, env.num_actions))
    env.reset()
    env.sim.data.qvel[1, :] = float("nan")
    obs, rew, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert bool(done[1]) and torch.isfinite(rew).all()
    assert all(torch.isfinite(v).all() for v in obs.values())
    assert float(extras["log"]["Health/nonfinite_resets"]) >= 1


def test_vecenv_returns_tensordict(env):
    vec = RslRlVecEnv(env)
    td = vec.get_observations()
    assert set(td.keys()) == {"policy", "critic"} and td.batch_size == torch.Size([4])
    # the env's values, but copies: rsl-rl keeps the observation an action was sampled from across
    # the step, which overwrites the env's static buffers
    buffers = env.get_observations()
    for k in td.keys():
        assert torch.equal(td[k], buffers[k]) and td[k].data_ptr() != buffers[k].data_ptr(), k
    before = td.clone()
    obs, rew, done, extras = vec.step(torch.rand(4, 21) * 2 - 1)
    assert done.dtype == torch.long
    assert all(torch.equal(td[k], before[k]) for k in td.keys())  # untouched by the step
    assert not torch.equal(obs["policy"], before["policy"])  # the step's own observation
    assert torch.equal(obs["policy"], env.get_observations()["policy"])


def test_unknown_term_names_are_errors_listing_valid_terms():
    with pytest.raises(ValueError, match="Did you mean 'alive'"):
        resolve_term("reward", "alivee")
    with pytest.raises(ValueError, match="unknown params"):
        cfg = task_cfg_factory("G1-Flat-Baseline")()
        cfg.num_envs = 2
        cfg.rewards["alive"] = RewardTermCfg(func="alive", weight=1.0, params={"bogus": 1})
        ManagerBasedRLEnv(cfg, device="cpu")


def test_push_event_changes_only_due_worlds(env):
    from robot_rl.envs.mdp.events import push_by_velocity

    env.reset()
    before = env.sim.data.qvel[:, :6].clone()
    due = torch.tensor([False, True, False, False])
    push_by_velocity(env, due)
    after = env.sim.data.qvel[:, :6]
    assert torch.equal(after[[0, 2, 3]], before[[0, 2, 3]])
    assert not torch.equal(after[1], before[1])
    assert (after[1, 0] - before[1, 0]).abs() <= 0.5 and (after[1, 1] - before[1, 1]).abs() <= 0.2


def test_contact_flags_see_soles_on_the_platform_and_a_torso_on_the_floor(env):
    env.reset()
    for _ in range(3):
        env.step(torch.zeros(4, env.num_actions))
    flags = env.robot.contact_flags()
    assert flags[:, :2].all() and not flags[:, 2].any()
    # world 3: lay the robot on its back on the start platform -> torso contact terminates it
    top = env.terrain.table.spawn_pos_w[3, 2]
    env.sim.data.qpos[3, 2] = top + 0.08
    env.sim.data.qpos[3, 3:7] = torch.tensor([0.7071, 0.0, -0.7071, 0.0])
    env.sim.forward_kinematics()
    obs, rew, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert bool(done[3])
    assert extras["log"]["Episode_Termination/torso_contact"] > 0


def test_terrain_log_has_a_level_distribution(env):
    log = env.terrain.log()
    fracs = [float(log[f"Terrain/level_frac_{i}"]) for i in range(env.cfg.terrain.num_levels)]
    assert sum(fracs) == pytest.approx(1.0)
    levels = env.terrain.levels_now()
    assert fracs[int(levels[0])] >= 1 / env.num_envs


def test_a_diverged_world_is_reset_and_kept_out_of_the_episode_figures(env):
    """A finite but exploding world (|qvel| above sim.max_abs_qvel) is broken like a NaN one: reset,
    counted in Health/*, and not averaged into the episode means (it once logged -34 m per episode)."""
    env.reset()
    before = float(env._health_counts["nonfinite"])
    env.sim.data.qpos[1, 0] -= 50.0   # world 1 flung 50 m backwards ...
    env.sim.data.qvel[1, 0] = 5.0e3   # ... at 5 km/s: finite, diverged
    env.sim.data.qpos[2, 1] = 1.0     # world 2 leaves the lane: an ordinary termination
    env.sim.forward_kinematics()
    _, rew, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert done.tolist() == [False, True, True, False]
    assert float(env._health_counts["nonfinite"]) == before + 1
    assert float(rew[1]) == 0.0
    log = extras["log"]
    # only world 2's episode is in the means: off the lane, not stalled, and not 50 m back
    assert float(log["Episode_Termination/off_course_lateral"]) == pytest.approx(1.0)
    assert abs(float(log["Episode/distance_m"])) < 1.0


def test_an_episode_log_is_left_out_when_only_broken_worlds_ended(env):
    env.reset()
    env.sim.data.qvel[3, :] = float("nan")
    _, _, done, extras = env.step(torch.zeros(4, env.num_actions))
    assert done.tolist() == [False, False, False, True]
    assert not any(k.startswith("Episode") for k in extras["log"])  # not a success rate of 0
    assert float(extras["log"]["Health/nonfinite_resets"]) >= 1


def test_weighted_random_levels_put_every_course_where_the_weights_say():
    """``env.levels.random_weights`` reaches the masked reset path: all weight on level 9, every
    world's course is at level 9. The evaluation of such a run ('fixed' mode) ignores them; with the
    curriculum they are an error that says so."""
    cfg = task_cfg_factory("G1-Stones-Teacher")()
    cfg.num_envs = 3
    cfg.levels.mode = "random"
    cfg.levels.random_weights = [0.0] * 9 + [1.0]
    e = ManagerBasedRLEnv(cfg, device="cpu")
    try:
        e.reset()
        assert e.terrain.levels_now().tolist() == [9, 9, 9]
        e.terrain.reset_masked(torch.tensor([True, False, True]), torch.zeros(3, dtype=torch.bool))
        assert e.terrain.levels_now().tolist() == [9, 9, 9]
    finally:
        e.close()
    cfg.levels.mode, cfg.levels.fixed_level = "fixed", 2
    e = ManagerBasedRLEnv(cfg, device="cpu")
    try:
        e.reset()
        assert e.terrain.levels_now().tolist() == [2, 2, 2]
    finally:
        e.close()
    cfg.levels.mode = "curriculum"
    with pytest.raises(ValueError, match="set env.levels.mode=random"):
        ManagerBasedRLEnv(cfg, device="cpu")
