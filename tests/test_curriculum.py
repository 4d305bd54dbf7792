"""Step-driven curriculum terms: the finetune's observation-noise ramp, its effect on what the policy
sees, and its progress surviving a resume."""

import pytest
import torch

from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.training.train import resolve_train_cfg, train

SCAN = slice(-121, None)  # the student's height scan (11 x 11 points) closes its observation
SCAN_NOISE = 0.1  # numbers page: +/-0.1 m


def _finetune_cfg(*extra):
    return resolve_train_cfg([], ["task=G1-Stones-Finetune", "env.num_envs=2", "device=cpu",
                                  "env.curriculum.policy_noise.params.ramp_steps=4", *extra])


@pytest.fixture(scope="module")
def env():
    e = ManagerBasedRLEnv(_finetune_cfg().env, device="cpu")
    yield e
    e.close()


def _scan_noise_spread(env) -> float:
    """Largest difference between two noisy reads of the same state's height scan."""
    a = env.observation_manager.compute()["policy"][:, SCAN]
    b = env.observation_manager.compute()["policy"][:, SCAN]
    return float((a - b).abs().max())


def test_noise_ramps_from_zero_to_the_configured_half_width(env):
    zero = torch.zeros(env.num_envs, env.num_actions)
    assert env.observation_manager.noise_scale("policy") == 0.0
    assert _scan_noise_spread(env) == 0.0  # same state, no noise: identical reads
    env.step(zero)
    env.step(zero)
    assert env.observation_manager.noise_scale("policy") == pytest.approx(0.5)
    half = _scan_noise_spread(env)  # two draws of U(-0.05, 0.05) differ by < 0.1
    assert 0.3 * SCAN_NOISE < half <= SCAN_NOISE + 1e-6
    for _ in range(3):
        env.step(zero)
    assert env.observation_manager.noise_scale("policy") == 1.0  # held at the end of the ramp
    assert half < _scan_noise_spread(env) <= 2 * SCAN_NOISE + 1e-6
    assert env.curriculum_manager.log() == {"Curriculum/policy_noise": 1.0}
    # the other groups never see noise
    t = env.observation_manager.compute()["teacher"]
    assert torch.equal(t, env.observation_manager.compute()["teacher"])


def test_a_noise_scale_for_a_group_without_noise_or_out_of_range_is_refused(env):
    with pytest.raises(ValueError, match="enable_noise=False"):
        env.observation_manager.set_noise_scale("teacher", 0.5)
    with pytest.raises(KeyError, match="groups"):
        env.observation_manager.set_noise_scale("student", 0.5)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        env.observation_manager.set_noise_scale("policy", 1.5)


def test_an_unknown_curriculum_term_names_the_registered_ones():
    cfg = _finetune_cfg("env.curriculum.policy_noise.func=noise_ramp")
    with pytest.raises(ValueError, match="observation_noise_ramp"):
        ManagerBasedRLEnv(cfg.env, device="cpu")


def test_a_resumed_run_continues_the_ramp_where_it_stopped(tmp_path, load_script):
    """Iteration 2 (steps 9..12 of a 20-step ramp) logs the mean scale 0.525 after a resume; a ramp
    restarted from zero would log 0.125 again."""
    plot = load_script("plot_training")
    common = ["env.curriculum.policy_noise.params.ramp_steps=20", "agent.num_steps_per_env=4",
              f"log_root={tmp_path}"]
    run = train(_finetune_cfg(*common, "agent.max_iterations=2"))
    train(_finetune_cfg(*common, f"resume={run}", "agent.max_iterations=3"))
    logged = dict(plot.load_scalars(run)["Curriculum/policy_noise"])
    assert logged[0] == pytest.approx(0.125) and logged[2] == pytest.approx(0.525)


def test_a_finetune_checkpoint_is_evaluated_without_its_curriculum():
    """The evaluation protocol turns the noise off; the noise ramp of the finetune's config must go
    with it (it refuses to scale a group without noise) -- evaluate, play and export build this env."""
    from robot_rl.tools.loading import evaluation_env_cfg

    cfg = evaluation_env_cfg(_finetune_cfg().env, 2)
    assert cfg.curriculum == {} and not cfg.observations["policy"].enable_noise
    env = ManagerBasedRLEnv(cfg, device="cpu")
    obs = env.observation_manager.compute()["policy"]
    assert torch.equal(obs, env.observation_manager.compute()["policy"])
    env.close()
