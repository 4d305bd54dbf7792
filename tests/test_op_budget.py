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
from robot_rl.utils.op_count import capture_breakers, count_ops, step_sections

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


def _mask_write(x, mask):
    y = x.clone()
    y[mask] = x[mask] * 2


_X, _MASK, _REPEATS = torch.arange(6.0), torch.arange(6) % 2 == 0, torch.tensor([1, 0, 2, 1, 0, 1])

HOST_SYNCS = {
    "nonzero": lambda: _MASK.nonzero(),
    "mask index": lambda: _X[_MASK],
    "mask write": lambda: _mask_write(_X, _MASK),
    "masked_select": lambda: _X.masked_select(_MASK),
    "unique": lambda: torch.unique(_REPEATS),
    "repeat_interleave": lambda: _X.repeat_interleave(_REPEATS),
    "item": lambda: _X.sum().item(),
    "if on a tensor": lambda: 1 if _MASK.any() else 0,
    "scalar write": lambda: _X.clone().index_put_((torch.tensor([1]),), torch.tensor(3.0)),
    "tolist": lambda: _X.tolist(),
    "numpy": lambda: _X.numpy(),
    "cpu": lambda: _X.cpu(),
}
"""Each would stop a CUDA-graph capture or wait for the GPU: the detector must flag every one."""

GRAPH_SAFE = {
    "where": lambda: torch.where(_MASK, _X, 0.0),
    "masked_fill_": lambda: _X.clone().masked_fill_(_MASK, 0.0),
    "index by long tensor": lambda: _X[torch.tensor([0, 2])],
    "repeat_interleave with output_size": lambda: _X.repeat_interleave(_REPEATS, output_size=5),
    "arithmetic and reductions": lambda: (_X * 2 + 1).sum(),
}
"""Their sync-free counterparts: the detector must pass them."""


@pytest.mark.parametrize("case", sorted(HOST_SYNCS))
def test_capture_breakers_flags_each_host_sync(case):
    assert sum(capture_breakers(HOST_SYNCS[case]).values()) >= 1, case


@pytest.mark.parametrize("case", sorted(GRAPH_SAFE))
def test_capture_breakers_passes_sync_free_code(case):
    assert capture_breakers(GRAPH_SAFE[case]) == {}, case


def test_capture_breakers_puts_the_tensor_methods_back():
    methods = {m: getattr(torch.Tensor, m) for m in ("tolist", "numpy", "cpu")}
    capture_breakers(lambda: _X.tolist())
    assert {m: getattr(torch.Tensor, m) for m in methods} == methods
    assert capture_breakers(lambda: None) == {} and _X.tolist()[1] == 1.0
