"""DeviceEpisodeLogger against rsl-rl's Logger: same episode buffers, no host sync per env step.

Under rsl-rl-lib 5.x the episode bookkeeping is robot_rl's own; under 6.x it is rsl-rl's (which keeps
it on the device itself) and only the extras' reduction is robot_rl's. The same tests run on both.
"""

from __future__ import annotations

import pytest
import torch
from rsl_rl.utils.logger import Logger

from robot_rl.training.logger import DeviceEpisodeLogger
from robot_rl.training.rsl_rl_version import rsl_rl_major
from robot_rl.utils.op_count import capture_breakers

NUM_ENVS = 8
RSL_RL_6 = rsl_rl_major() >= 6


def _logger(cls):
    logger = cls(log_dir=None, cfg={"algorithm": {}, "num_steps_per_env": 4}, env_cfg={}, num_envs=NUM_ENVS,
                 is_distributed=False, gpu_world_size=1, gpu_global_rank=0, device="cpu")
    logger.writer = object()  # what init_logging_writer sets for a run with a log folder
    return logger


def _steps(n: int, seed: int = 0):
    gen = torch.Generator().manual_seed(seed)
    for _ in range(n):
        yield torch.randn(NUM_ENVS, generator=gen), torch.rand(NUM_ENVS, generator=gen) < 0.3


def _env_step(logger, rewards, dones, extras) -> None:
    """One env step into ``logger`` in the installed rsl-rl's signature (6.x: the algorithm's
    per-step values as ``step_dict``, PPO's being the rewards)."""
    if RSL_RL_6:
        logger.process_env_step(dones, extras, {"Training/mean_reward": rewards})
    else:
        logger.process_env_step(rewards, dones, extras)


def _finished(logger) -> tuple[list[float], list[float], torch.Tensor]:
    """(episode returns, episode lengths, running return sums) as the logger holds them."""
    if RSL_RL_6:
        logger._flush_pending_sums()
        return (list(logger.step_buffers["Training/mean_reward"]), list(logger.length_buffer),
                logger.cur_step_sums["Training/mean_reward"])
    if isinstance(logger, DeviceEpisodeLogger):
        logger.flush()  # its finished episodes are read once per iteration
    return list(logger.rewbuffer), list(logger.lenbuffer), logger.cur_reward_sum


def test_episode_buffers_equal_rsl_rl_logger():
    ref, ours = _logger(Logger), _logger(DeviceEpisodeLogger)
    for rewards, dones in _steps(30):
        for logger in (ref, ours):
            _env_step(logger, rewards, dones, {"log": {"x": rewards.mean()}})
    (ref_returns, ref_lengths, ref_sums), (returns, lengths, sums) = _finished(ref), _finished(ours)
    assert len(ref_returns) > 20  # episodes did finish
    assert returns == pytest.approx(ref_returns, abs=1e-6)
    assert lengths == ref_lengths
    torch.testing.assert_close(sums, ref_sums)
    torch.testing.assert_close(ours.cur_episode_length, ref.cur_episode_length)
    assert len(ours.ep_extras) == len(ref.ep_extras) == 30


def test_no_host_sync_per_env_step():
    steps = list(_steps(5))
    # 5.x's own logger reads the finished episodes back at every step; 6.x's does not
    for cls, expect_syncs in ((Logger, not RSL_RL_6), (DeviceEpisodeLogger, False)):
        logger = _logger(cls)

        def rollout():
            for rewards, dones in steps:
                _env_step(logger, rewards, dones, {"log": {}})

        assert bool(capture_breakers(rollout)) == expect_syncs, cls


def _with_5x_state(logger):
    """The 5.x Logger's episode state, fresh (6.x's Logger has none; robot_rl's 5.x path keeps it)."""
    from collections import deque

    logger.cur_reward_sum = torch.zeros(NUM_ENVS)
    logger.cur_episode_length = torch.zeros(NUM_ENVS)
    logger.rewbuffer, logger.lenbuffer, logger.ep_extras = deque(maxlen=1000), deque(maxlen=1000), []
    return logger


def test_the_5x_bookkeeping_finds_the_episodes_counted_by_hand():
    """robot_rl's own 5.x path (``_process_env_step_5x`` + ``flush``) under whichever rsl-rl is
    installed, against the finished episodes counted world by world in plain Python, in rsl-rl's
    order (step by step, worlds in order within a step)."""
    steps = list(_steps(30, seed=1))
    logger = _with_5x_state(_logger(DeviceEpisodeLogger))
    returns, lengths = [], []
    running, length = [0.0] * NUM_ENVS, [0] * NUM_ENVS
    for rewards, dones in steps:
        logger._process_env_step_5x(rewards, dones, {"log": {"x": 1.0}})
        for i in range(NUM_ENVS):
            running[i] += float(rewards[i])
            length[i] += 1
            if dones[i]:
                returns.append(running[i])
                lengths.append(length[i])
                running[i], length[i] = 0.0, 0
    assert len(logger.rewbuffer) == 0  # nothing is read back before the iteration's flush
    logger.flush()
    assert len(returns) > 40 and list(logger.lenbuffer) == lengths
    assert list(logger.rewbuffer) == pytest.approx(returns, abs=1e-5)
    assert logger.cur_reward_sum.tolist() == pytest.approx(running, abs=1e-5)
    assert logger.cur_episode_length.tolist() == length and len(logger.ep_extras) == 30


def test_the_5x_steps_read_nothing_back_and_the_flush_does():
    """The detector's positive control on this logger: the per-step path is sync-free, the flush (once
    per iteration) is the one host read."""
    logger = _with_5x_state(_logger(DeviceEpisodeLogger))
    steps = list(_steps(5))

    def rollout():
        for rewards, dones in steps:
            logger._process_env_step_5x(rewards, dones, {"log": {}})

    assert capture_breakers(rollout) == {}
    assert capture_breakers(logger.flush)


class _Writer:
    """Records ``add_scalar`` as tensorboard's SummaryWriter would receive it."""

    def __init__(self):
        self.scalars: dict[str, float] = {}

    def add_scalar(self, tag, value, step):
        self.scalars[tag] = float(value)


def _log(logger) -> None:
    if RSL_RL_6:
        logger.log(it=3, start_it=0, total_it=10, collect_time=0.2, learn_time=0.05, loss_dict={"value": 0.5},
                   stats_dict={"Optimizer/learning_rate": 1e-3, "Model/mean_policy_std": 1.0})
    else:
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
        _env_step(logger, rewards, dones, {"log": dict(extras)})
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
        if not tag.startswith(("Perf/", "Performance/")):  # timings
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
        _env_step(ours, rewards, dones, {"log": dict(extras)})
    device_ops = sum(count_ops(ours.reduce_extras).values())  # what runs on the GPU in training
    assert device_ops <= 40 * 2 + 2, device_ops  # a cat and a mean per key, one stack, one copy
    _log(ours)  # the rest of rsl-rl's log, on host tensors
    assert ours.writer.scalars["Episode_Reward/term_7"] == pytest.approx(ref.writer.scalars["Episode_Reward/term_7"])


def test_read_outs_of_one_iteration_are_weighted_by_their_episodes():
    """Two read-outs of the episode statistics in one iteration (the indexed-reset path logs each
    step with an ending): one episode that failed, then three of which two completed. The iteration
    logs 2 of 4 completed and 4 episodes, not the mean of 0 and 2/3 and a count of 2."""
    logger = _logger(DeviceEpisodeLogger)
    logger.writer = _Writer()
    read_outs = [{"Episode_Termination/course_completed": torch.tensor(0.0), "Episode/count": torch.tensor(1.0),
                  "Terrain/level_mean": torch.tensor(3.0)},
                 {},
                 {"Episode_Termination/course_completed": torch.tensor(2 / 3), "Episode/count": torch.tensor(3.0),
                  "Terrain/level_mean": torch.tensor(5.0)},
                 {}]
    for (rewards, dones), extras in zip(_steps(4), read_outs):
        _env_step(logger, rewards, dones, {"log": dict(extras)})
    _log(logger)
    scalars = logger.writer.scalars
    assert scalars["Episode_Termination/course_completed"] == pytest.approx(0.5)
    assert scalars["Episode/count"] == pytest.approx(4.0)
    assert scalars["Terrain/level_mean"] == pytest.approx(4.0)  # not an episode mean: rsl-rl's plain mean
