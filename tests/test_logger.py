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


class _Writer:
    """Records ``add_scalar`` as tensorboard's SummaryWriter would receive it."""

    def __init__(self):
        self.scalars: dict[str, float] = {}

    def add_scalar(self, tag, value, step):
        self.scalars[tag] = float(value)


def _log(logger) -> None:
    logger.log(it=3, start_it=0, total_it=10, collect_time=0.2, learn_time=0.05,
               loss_dict={"value": 0.5}, learning_rate=1e-3, action_std=torch.ones(3), rnd_weight=None)


def _extras(step: int, gen: torch.Generator) -> dict:
    extras = {"Episode_Reward/clf": torch.rand((), generator=gen),  # a 0-dim tensor
              "Terrain/levels": torch.randint(0, 5, (3 + step % 2,), generator=gen),  # ints, varying length
              "Curriculum/noise": 0.1 * step}  # a Python number
    if step % 3 == 0:
        extras["Episode/only_some_steps"] = torch.tensor([float(step)])
    return extras


def _logged(cls, per_step: list[dict]):
    """A logger of class ``cls`` after 24 env steps with these extras and one ``log``; the
    kernel-issuing ops that ``log`` dispatched."""
    from robot_rl.utils.op_count import count_ops

    logger = _logger(cls)
    logger.writer = _Writer()
    for (rewards, dones), extras in zip(_steps(24), per_step):
        logger.process_env_step(rewards, dones, {"log": dict(extras)})
    ops = sum(count_ops(lambda: _log(logger)).values())
    assert logger.ep_extras == []
    return logger, ops


def test_logged_extras_equal_rsl_rl_logger(capsys):
    gen = torch.Generator().manual_seed(1)
    per_step = [_extras(i, gen) for i in range(24)]
    (ref, _), (ours, _) = _logged(Logger, per_step), _logged(DeviceEpisodeLogger, per_step)
    printed = capsys.readouterr().out
    assert set(ours.writer.scalars) == set(ref.writer.scalars)
    assert "Episode/only_some_steps" in ours.writer.scalars and "Terrain/levels" in ours.writer.scalars
    for tag, value in ref.writer.scalars.items():
        if not tag.startswith("Perf/"):
            assert ours.writer.scalars[tag] == pytest.approx(value, rel=1e-6), tag
    assert printed.count("Curriculum/noise:") == 2  # both console lines carry the extras
    assert ours.device == "cpu"  # the logger's own device again after log


def test_logging_the_extras_costs_two_device_ops_per_key_not_one_per_step():
    from robot_rl.utils.op_count import count_ops

    # what the env logs: 0-dim float tensors, 40 keys, every step
    per_step = [{f"Episode_Reward/term_{k}": torch.tensor(0.1 * k + i) for k in range(40)} for i in range(24)]
    ref, ref_ops = _logged(Logger, per_step)
    assert ref_ops > 40 * 24  # rsl-rl: a cat on the device per key and step, then a read per key
    ours = _logger(DeviceEpisodeLogger)
    ours.writer = _Writer()
    for (rewards, dones), extras in zip(_steps(24), per_step):
        ours.process_env_step(rewards, dones, {"log": dict(extras)})
    device_ops = sum(count_ops(ours.reduce_extras).values())  # what runs on the GPU in training
    assert device_ops <= 40 * 2 + 2, device_ops  # a cat and a mean per key, one stack, one copy
    _log(ours)  # the rest of rsl-rl's log, on host tensors
    assert ours.writer.scalars["Episode_Reward/term_7"] == pytest.approx(ref.writer.scalars["Episode_Reward/term_7"])
