"""GraphedDistillation against rsl-rl's own Distillation.update: same rollout, same weights after."""

from __future__ import annotations

import copy

import pytest
import torch

from robot_rl.training.graphed_distillation_check import build, compare, fill_rollout, parameters
from robot_rl.training.graphed_ppo_check import continue_from_checkpoint


@pytest.mark.parametrize("overrides", [
    {},  # the numbers page: Huber loss, gradient length 2, grad norm 2
    {"loss_type": "mse", "gradient_length": 3, "max_grad_norm": None, "learning_rate": 1e-2},
])
def test_update_matches_rsl_rl_distillation(overrides):
    out = compare("cpu", updates=2, **overrides)
    ref, ours = out["rsl_rl"], out["graphed"]
    assert ours["losses"]["behavior"] == pytest.approx(ref["losses"]["behavior"], rel=1e-5)
    assert ours["stats"].keys() == ref["stats"].keys()  # rsl-rl-lib 6.x: lr and student std; 5.x: none
    for k, v in ref["stats"].items():
        assert ours["stats"][k] == pytest.approx(v, rel=1e-6), k
    assert out["max_weight_change"] > 1e-4  # the updates moved the student
    assert out["max_weight_diff"] < 1e-5
    # the teacher is never trained
    for alg in out["algorithms"].values():
        assert not any(p.grad is not None and p.grad.abs().sum() > 0 for p in alg.teacher.parameters())


def test_the_normaliser_is_updated_in_place():
    """The captured step reads the student's normaliser by address; rsl-rl's update re-assigns it."""
    alg = build(True)
    before = {n: b for n, b in alg.student.named_buffers()}
    fill_rollout(alg)
    alg.update()
    after = dict(alg.student.named_buffers())
    assert all(after[n] is before[n] for n in before)
    assert float(after["obs_normalizer.count"]) > 0


def test_checkpoint_round_trips_through_plain_distillation():
    ours = build(True)
    fill_rollout(ours)
    ours.update()
    saved = copy.deepcopy(ours.save())
    assert saved["optimizer_state_dict"]["param_groups"][0]["capturable"] is False
    plain = build(False)
    plain.load(copy.deepcopy(saved), None, strict=True)  # rsl-rl's own Distillation takes it
    back = build(True)
    back.load(copy.deepcopy(saved), None, strict=True)
    after = continue_from_checkpoint((plain, back), fill_rollout, parameters)
    for a, b in zip(*after):
        torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-6)


def test_unsupported_settings_are_refused_with_what_to_do():
    with pytest.raises(ValueError, match="graphed_update=false"):
        build(True, steps=5, gradient_length=2)  # 5 steps do not split into gradient steps of 2
