"""scripts/rollout_diagnostics.py: what a checkpoint's rollout earns per second, CLF term apart."""

import math
import re

import pytest
import torch

from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.training.checkpoints import latest_checkpoint
from robot_rl.training.train import resolve_train_cfg, train


def test_the_clf_counter_keeps_what_worlds_earned_before_a_reset(load_script):
    """The counter must equal the CLF term's episode sums when no world resets, and keep a reset
    world's earnings (its episode sum is zeroed, the counter is not)."""
    diagnostics = load_script("rollout_diagnostics")
    cfg = resolve_train_cfg([], ["task=G1-Stones-Teacher", "env.num_envs=3", "device=cpu"])
    env = ManagerBasedRLEnv(cfg.env, device="cpu")
    counter = diagnostics._ClfCounter(env)
    env.reset()
    actions = torch.zeros(env.num_envs, env.num_actions)
    for _ in range(5):
        env.step(actions)
    sums = env.reward_manager.episode_sums["clf"]
    assert float(counter.window) > 0.0
    assert float(counter.window) == pytest.approx(float(sums.sum()), rel=1e-5)  # no world ended in 0.1 s
    earned_by_0 = float(sums[0])
    env.reward_manager.reset(torch.tensor([0]))  # what an episode's end does to its sums
    assert float(env.reward_manager.episode_sums["clf"][0]) == 0.0
    kept = earned_by_0 + float(env.reward_manager.episode_sums["clf"][1:].sum())
    assert float(counter.window) == pytest.approx(kept, rel=1e-5)


def test_a_rollout_reports_reward_per_second_within_the_clf_terms_bound(tmp_path, load_script, capsys):
    run = train(resolve_train_cfg([], ["task=G1-Stones-Teacher", "env.num_envs=2", "agent.max_iterations=1",
                                       "agent.num_steps_per_env=4", "device=cpu", f"log_root={tmp_path}"]))
    diagnostics = load_script("rollout_diagnostics")
    assert diagnostics.main([str(latest_checkpoint(run)), "--num-envs", "2", "--seconds", "2"]) == 0
    out = capsys.readouterr().out
    window = re.search(r"reward/s (-?[\d.]+) \(clf ([\d.]+)\)", out)
    total = re.search(r"reward per second over 2 s: (-?[\d.]+) \(clf ([\d.]+)\)", out)
    assert window and total, out
    # one 2 s window: the rollout's figure is the window's
    assert abs(float(window.group(1)) - float(total.group(1))) < 0.01
    # the CLF term is weight * exp(-min(V, 5 Vm) / Vm) per second, weight 10: within (10 e^-5, 10]
    clf = float(total.group(2))
    assert 10 * math.exp(-5) - 1e-3 < clf <= 10.0


def test_the_step_time_law_reproduces_the_proposed_planners_step_times(load_script):
    """Fed the planner's stored start state of each step, the law must give the T_s the proposed
    planner chose for it (and under fixed_step_time the planner must keep 0.4 s whatever the law says)."""
    diagnostics = load_script("rollout_diagnostics")
    for variant, fixed in (([], None), (["env.reference.fixed_step_time=0.4"], 0.4)):
        cfg = resolve_train_cfg([], ["task=G1-Stones-Teacher", "env.num_envs=3", "device=cpu",
                                     "env.compile_reference=false", *variant])
        env = ManagerBasedRLEnv(cfg.env, device="cpu")
        law = diagnostics._StepTimeLaw(env)
        env.reset()
        actions = torch.zeros(env.num_envs, env.num_actions)
        compared, law_differs = 0, False
        for _ in range(45):  # 0.9 s: every world's first step (T_init = 0.4 s) ends, the next starts
            env.step(actions)
            law.observe()
            started = law.started()
            T_s = env.reference.planner.T_s[started]
            if fixed is None:
                torch.testing.assert_close(law.law_time()[started], T_s, rtol=0, atol=1e-5)
            else:
                assert torch.all(T_s == fixed)
                law_differs |= bool((law.law_time()[started] - fixed).abs().gt(0.05).any())
            compared += int(started.sum())
        assert compared >= 1 and int(law.steps) == compared
        assert fixed is None or law_differs  # the law reads these steps apart from the 0.4 s they got
        assert 0 <= int(law.u_clipped) <= int(law.walking) <= 45 * env.num_envs


def test_the_stone_count_advances_per_step_and_forgets_an_ended_episode(load_script):
    """Hand-made planner states: the counter must add each walked step's stance-index advance, count
    neither a new episode's first step nor a standing world's, and start a reset world's count from
    the new episode's stone, not the old episode's."""
    from types import SimpleNamespace

    from robot_rl.references.planner import PlannerConfig

    diagnostics = load_script("rollout_diagnostics")
    n = 2
    full = lambda v, dtype=torch.float32: torch.full((n,), v, dtype=dtype)  # noqa: E731
    planner = SimpleNamespace(cfg=PlannerConfig(), x_start=full(-0.1), v_start=full(0.3), l_des=full(0.3),
                              z_lip=full(0.72), energy_plus=full(0.1), u_des=full(0.0))
    env = SimpleNamespace(reference=SimpleNamespace(planner=planner), step_dt=0.02, device="cpu", num_envs=n)
    law = diagnostics._StepTimeLaw(env)

    def control_step(index, switch, step_started_at, standing=(False, False)):
        planner.stance_index = torch.tensor(index)
        planner.foot_switch = torch.tensor(switch)
        planner.t_step_start = torch.tensor(step_started_at)
        planner.standing = torch.tensor(standing)
        law.observe()

    control_step([0, 0], [True, True], [0.02, 0.02])      # both episodes' first step: not counted
    control_step([0, 0], [False, False], [0.02, 0.02])
    control_step([1, 2], [True, True], [0.42, 0.42])      # one stone, two stones
    assert (int(law.stones), int(law.stone_steps)) == (3, 2)
    control_step([1, 0], [False, False], [0.42, 0.02])    # world 1 reset: its first step, no switch flagged
    control_step([1, 1], [True, True], [0.82, 0.42])      # world 0 on the same stone; world 1 from 0 to 1
    assert (int(law.stones), int(law.stone_steps)) == (4, 4)
    control_step([2, 1], [True, False], [1.22, 0.42], standing=(True, False))  # a standing world's step
    control_step([3, 1], [True, False], [1.62, 0.42])     # its next step: the advance before it is unknown
    assert (int(law.stones), int(law.stone_steps)) == (4, 4)
    control_step([4, 2], [True, True], [2.02, 0.82])
    assert (int(law.stones), int(law.stone_steps)) == (6, 6)
    assert "stones a step 1.00" in law.summary()
    law.zero_()
    assert "stones a step 0.00" in law.summary() and int(law.stone_steps) == 0
