"""Kernel budget of the env step, counted on the CPU (a device-free guard for GPU speed).

Every counted torch operation is at least one GPU kernel; the step's sections must issue the same
number of them whatever the number of worlds (no Python loop over worlds, no data-dependent
branches, which would also break CUDA-graph capture) and stay within budgets set from the counts
of this code (2026-12-13) plus headroom, so that an added per-step cost is noticed and justified.
"""

import pytest
import torch

from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.envs.tasks import task_cfg_factory
from robot_rl.utils.op_count import count_ops, step_sections

BUDGETS = {"planner": 850, "post_physics": 1050, "observations": 200, "masked_resets": 250}
"""Operations per call, teacher task (planner, CLF rewards, three observation groups)."""


def _section_counts(num_envs: int) -> dict[str, int]:
    cfg = task_cfg_factory("G1-Stones-Teacher")()
    cfg.num_envs = num_envs
    cfg.masked_resets = True
    env = ManagerBasedRLEnv(cfg, device="cpu")
    env.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(3):
        env.step(torch.rand(num_envs, env.num_actions, generator=gen) * 2 - 1)
    counts = {name: sum(count_ops(fn).values()) for name, fn in step_sections(env).items()}
    env.close()
    return counts


@pytest.fixture(scope="module")
def counts():
    return _section_counts(3), _section_counts(7)


def test_op_count_does_not_grow_with_the_number_of_worlds(counts):
    small, large = counts
    assert small == large


@pytest.mark.parametrize("section", sorted(BUDGETS))
def test_sections_stay_within_their_op_budget(counts, section):
    n = counts[0].get(section, 0)
    assert 0 < n <= BUDGETS[section], f"{section}: {n} ops per call (budget {BUDGETS[section]})"


def test_op_counter_counts_kernels_not_views():
    x = torch.ones(4, 3)
    ops = count_ops(lambda: (x.view(12) * 2 + 1).sum())
    assert dict(ops) == {"mul": 1, "add": 1, "sum": 1}
