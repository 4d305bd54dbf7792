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
