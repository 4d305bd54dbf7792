"""The stalled termination on hand-made CoM tracks (no simulator)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
import torch

from robot_rl.envs.mdp.terminations import stalled

DT = 0.02


def _fake_env(n: int, standing: list[bool], cmd_x: list[float] | None = None):
    command = torch.zeros(n, 3)
    command[:, 0] = torch.tensor(cmd_x) if cmd_x is not None else 0.6  # the stones' forward command
    command[torch.tensor(standing), 0] = 0.0  # the command manager zeroes a standing world's command
    return SimpleNamespace(
        num_envs=n, device=torch.device("cpu"), step_dt=DT,
        episode_length_buf=torch.zeros(n, dtype=torch.long),
        robot=SimpleNamespace(com_pos_w=torch.zeros(n, 3)),
        command_manager=SimpleNamespace(standing=torch.tensor(standing), command=command),
    )


def _run(term, env, x_of_t, steps):
    """Step the fake env: CoM x from ``x_of_t(t) -> [N]``; returns the first firing step of each env."""
    first = [None] * env.num_envs
    for _ in range(steps):
        env.episode_length_buf += 1  # the env counts the step before terminations are computed
        t = env.episode_length_buf.float() * DT
        env.robot.com_pos_w[:, 0] = x_of_t(t)
        fired = term(env)
        for j in torch.nonzero(fired).flatten().tolist():
            if first[j] is None:
                first[j] = int(env.episode_length_buf[j])
    return first


def test_swaying_in_place_stalls_and_walking_does_not():
    env = _fake_env(4, standing=[False, False, False, True])
    term = stalled(env, min_speed=0.1, duration_s=4.0, sample_s=0.2)

    # env 0 sways in place (peak speed 0.39 m/s: an instantaneous speed test would keep restarting),
    # env 1 walks at 0.3 m/s, env 2 creeps at 0.05 m/s, env 3 is a standing env swaying in place
    sway = torch.tensor([0.05, 0.0, 0.0, 0.05])
    speed = torch.tensor([0.0, 0.3, 0.05, 0.0])

    def x(t):
        return sway * torch.sin(2 * math.pi * 1.25 * t) + speed * t

    first = _run(term, env, x, steps=400)
    # the window is full after 4 s (20 samples 0.2 s apart after the first): step 201 at the earliest
    assert first[0] == 201
    assert first[1] is None  # 0.3 m/s: 1.2 m per window
    assert first[2] == 201  # 0.05 m/s: 0.2 m per window, below 0.4 m
    assert first[3] is None  # standing envs are never stalled


def test_the_speed_to_keep_follows_a_slow_command():
    # commanded 0.05 m/s: tracking it (0.2 m per 4 s window, half the stones' 0.4 m) is not a stall,
    # standing still is; half the command is the bar (0.1 m per window): 0.02 m/s fails it.
    # Commanded 0.6 m/s the bar is min_speed (0.4 m per window), as on the stones.
    # A world commanded backwards or to stay (v_x <= 0, not flagged standing) never stalls.
    env = _fake_env(6, standing=[False] * 6, cmd_x=[0.05, 0.05, 0.05, 0.6, 0.0, -0.2])
    term = stalled(env, min_speed=0.1, duration_s=4.0, sample_s=0.2)
    speed = torch.tensor([0.05, 0.0, 0.02, 0.11, 0.0, -0.2])
    first = _run(term, env, lambda t: speed * t, steps=400)
    assert first == [None, 201, 201, None, None, None]
    # the bar moves with the command as it is redrawn: the same 0.05 m/s world, now told 0.6 m/s
    env.command_manager.command[0, 0] = 0.6
    env.episode_length_buf.zero_()
    first = _run(term, env, lambda t: speed * t, steps=400)
    assert first[0] == 201


def test_window_restarts_after_a_reset():
    env = _fake_env(2, standing=[False, False])
    term = stalled(env, duration_s=1.0, sample_s=0.2)
    still = lambda t: torch.zeros(2)  # noqa: E731
    first = _run(term, env, still, steps=60)
    assert first == [51, 51]  # 1 s window: 5 samples after the first, 10 steps apart
    env.episode_length_buf[1] = 0  # env 1 resets (the env zeroes its step counter)
    term.reset(torch.tensor([1]))
    fired = []
    for _ in range(60):
        env.episode_length_buf += 1
        fired.append(term(env).clone())
    fired = torch.stack(fired)
    assert fired[:, 0].all()  # env 0 stays stalled
    assert not fired[:49, 1].any() and fired[50:, 1].all()  # env 1 only once its new window is full


def test_bad_sampling_is_an_error():
    with pytest.raises(ValueError, match="sample_s"):
        stalled(_fake_env(1, [False]), duration_s=1.0, sample_s=2.0)
    with pytest.raises(ValueError, match="slow_fraction"):
        stalled(_fake_env(1, [False]), slow_fraction=0.0)


# ---------------------------------------------------------------- the penalty on chosen endings
def test_termination_penalty_reads_this_steps_flags():
    from robot_rl.envs.mdp.rewards import termination_penalty

    values = {"stalled": torch.zeros(3, dtype=torch.bool), "torso_contact": torch.zeros(3, dtype=torch.bool),
              "course_completed": torch.zeros(3, dtype=torch.bool)}
    env = SimpleNamespace(termination_manager=SimpleNamespace(values=values))
    term = termination_penalty(env, terms=["stalled", "torso_contact"])
    assert term(env).tolist() == [0.0, 0.0, 0.0]
    values["stalled"][0] = True  # the manager refreshes its buffers in place every step
    values["torso_contact"][2] = True
    values["course_completed"][1] = True  # not named: no penalty
    assert term(env).tolist() == [1.0, 0.0, 1.0]
    assert values["stalled"].tolist() == [True, False, False]  # the flags themselves untouched
    with pytest.raises(ValueError, match=r"no termination term \['stuck'\]"):
        termination_penalty(env, terms=["stuck"])
    with pytest.raises(ValueError, match="at least one"):
        termination_penalty(env, terms=[])


def test_the_stall_penalty_config_costs_a_stalled_world_its_weight_times_dt():
    from pathlib import Path

    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
    from robot_rl.training.train import resolve_train_cfg

    configs = Path(__file__).resolve().parents[1] / "configs"
    cfg = resolve_train_cfg([str(configs / "finetune.yaml"), str(configs / "finetune_stall_penalty.yaml")],
                            ["env.num_envs=2", "device=cpu"])
    assert cfg.env.terrain.type_proportions == (0.1, 0.2, 0.35, 0.35, 0.0)
    env = ManagerBasedRLEnv(cfg.env, device="cpu")
    try:
        rm, tm = env.reward_manager, env.termination_manager
        assert "stall_penalty" in [t.name for t, _ in rm.terms]
        for v in tm.values.values():
            v.zero_()
        base = rm.compute(env.step_dt).clone()
        tm.values["stalled"][1] = True
        diff = rm.compute(env.step_dt) - base
        assert diff[0].item() == 0.0
        assert diff[1].item() == pytest.approx(-3000.0 * env.step_dt)
    finally:
        env.close()
