"""DeviceEpisodeLogger against rsl-rl's Logger: same episode buffers, no host sync per env step."""

from __future__ import annotations

import pytest
import torch
from rsl_rl.utils.logger import Logger

from robot_rl.training.logger import DeviceEpisodeLogger
from robot_rl.utils.op_count import capture_breakers

NUM_ENVS = 8


def _logger(cls):
    logger = cls(log_dir=None, cfg={"algorithm": {}, "num_steps_per_env": 4}, env_cfg={}, num_envs=NUM_ENVS,
                 is_distributed=False, gpu_world_size=1, gpu_global_rank=0, device="cpu")
    logger.writer = object()  # what init_logging_writer sets for a run with a log folder
    return logger


def _steps(n: int, seed: int = 0):
    gen = torch.Generator().manual_seed(seed)
    for _ in range(n):
        yield torch.randn(NUM_ENVS, generator=gen), torch.rand(NUM_ENVS, generator=gen) < 0.3


def test_episode_buffers_equal_rsl_rl_logger():
    ref, ours = _logger(Logger), _logger(DeviceEpisodeLogger)
    for rewards, dones in _steps(30):
        for logger in (ref, ours):
            logger.process_env_step(rewards, dones, {"log": {"x": rewards.mean()}})
    ours.flush()
    assert len(ref.rewbuffer) > 20  # episodes did finish
    assert list(ours.rewbuffer) == pytest.approx(list(ref.rewbuffer), abs=1e-6)
    assert list(ours.lenbuffer) == list(ref.lenbuffer)
    torch.testing.assert_close(ours.cur_reward_sum, ref.cur_reward_sum)
    torch.testing.assert_close(ours.cur_episode_length, ref.cur_episode_length)
    assert len(ours.ep_extras) == len(ref.ep_extras) == 30


def test_no_host_sync_per_env_step():
    steps = list(_steps(5))
    for cls, expect_syncs in ((Logger, True), (DeviceEpisodeLogger, False)):
        logger = _logger(cls)

        def rollout():
            for rewards, dones in steps:
                logger.process_env_step(rewards, dones, {"log": {}})

        assert bool(capture_breakers(rollout)) == expect_syncs, cls
