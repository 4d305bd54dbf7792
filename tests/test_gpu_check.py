"""scripts/gpu_check.py's rollout on the CPU: the forced termination resets the pushed worlds."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def gpu_check(load_script):
    return load_script("gpu_check")


@pytest.mark.parametrize("resets", ["masked_resets=true", "masked_resets=false"])
def test_forced_reset_puts_the_pushed_worlds_back_at_spawn(gpu_check, resets):
    obs, rew, done, graphs, forced = gpu_check.rollout("G1-Stones-Teacher", 6, 12, graphs=False, seed=3,
                                                       overrides=[resets], reset_step=10, forced=2)
    assert forced["ok"], forced
    assert len(obs) == 12 and obs[0]["policy"].shape[0] == 4  # the pushed worlds are left out
    assert graphs == []  # nothing is captured on the CPU
    assert not any(d.any() for d in done[:10])  # no other world ended before the push


def test_graphed_update_check_passes_on_the_cpu(gpu_check):
    """The device's GraphedPPO-vs-rsl-rl comparison, run eagerly: it must pass here before it is
    asked to judge a capture on the GPU."""
    out = gpu_check.graphed_update_check("cpu")
    assert out["ok"], out
    assert out["max_weight_change"] > 1e-4 and out["graphed"]["capture_error"] is None


def test_graphed_distillation_check_passes_on_the_cpu(gpu_check):
    out = gpu_check.graphed_distillation_check("cpu")
    assert out["ok"], out
    assert out["max_weight_change"] > 1e-4 and out["graphed"]["capture_error"] is None


def test_graphed_act_check_passes_on_the_cpu(gpu_check):
    out = gpu_check.graphed_act_check("cpu")
    assert out["ok"], out
    assert out["samples_vary"] and not out["captured"] and out["capture_error"] is None
