"""The host-free Gaussian draw (robot_rl.training.sampling) against the law it replaces."""

from __future__ import annotations

import torch
from rsl_rl.modules.distribution import GaussianDistribution
from torch import nn

from robot_rl.training.sampling import make_sampling_host_free


class _Actor(nn.Module):
    def __init__(self, distribution):
        super().__init__()
        self.distribution = distribution


def test_the_draw_has_the_policys_mean_and_std_and_never_calls_torch_normal(monkeypatch):
    dist = GaussianDistribution(3, init_std=0.5)
    assert make_sampling_host_free(_Actor(dist))
    mean = torch.tensor([0.0, 1.0, -2.0]).expand(200_000, 3)
    dist.update(mean)

    def refuse(*args, **kwargs):  # the op with the host-side std check
        raise AssertionError("torch.normal(mean, std) was called")

    monkeypatch.setattr(torch, "normal", refuse)
    torch.manual_seed(0)
    draw = dist.sample()
    assert draw.shape == (200_000, 3) and not draw.requires_grad
    # standard error of the mean 0.5 / sqrt(2e5) ~ 1.1e-3; of the std ~ 0.8e-3
    torch.testing.assert_close(draw.mean(0), torch.tensor([0.0, 1.0, -2.0]), atol=6e-3, rtol=0)
    torch.testing.assert_close(draw.std(0), torch.full((3,), 0.5), atol=5e-3, rtol=0)


def test_an_actor_without_a_gaussian_is_left_alone():
    assert not make_sampling_host_free(_Actor(None))
    assert not make_sampling_host_free(nn.Linear(2, 2))


def test_the_trainer_gives_rsl_rls_ppo_the_host_free_draw_too(tmp_path):
    """Multi-GPU runs train with rsl-rl's own PPO (no graphed update): its sampler is replaced too."""
    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
    from robot_rl.training.train import build_runner, resolve_train_cfg

    cfg = resolve_train_cfg([], ["task=G1-Flat-Baseline", "env.num_envs=2", "device=cpu",
                                 "agent.graphed_update=false", f"log_root={tmp_path}"])
    env = ManagerBasedRLEnv(cfg.env, device="cpu")
    runner = build_runner(cfg, env, None)
    assert type(runner.alg).__name__ == "PPO"
    assert runner.alg.actor.distribution.sample.__func__.__name__ == "_sample_without_host_read"
    env.close()
