"""scripts/privileged_observability.py: its fits and scores on hand-made data, its sample selection on a rollout."""

import math
from pathlib import Path

import pytest
import torch

STUDENT = Path(__file__).resolve().parents[1] / "policies" / "g1_stones_student_finetuned" / "model_5981.pt"


def _phase(s: torch.Tensor) -> torch.Tensor:
    return torch.stack((torch.sin(2 * math.pi * s), torch.cos(2 * math.pi * s)), dim=-1)


def test_ridge_recovers_a_linear_map(load_script):
    mod = load_script("privileged_observability")
    g = torch.Generator().manual_seed(0)
    x = torch.randn(400, 5, generator=g) * torch.tensor([1.0, 3.0, 0.1, 2.0, 1.0]) + 4.0
    a = torch.randn(5, 2, generator=g)
    y = x @ a + torch.tensor([0.5, -1.0])
    pred = mod.ridge(x[:300], y[:300], x[300:], l2=0.0)
    assert torch.allclose(pred, y[300:], atol=1e-4)


def test_phase_scores_of_exact_shifted_and_mean_predictions(load_script):
    mod = load_script("privileged_observability")
    s = torch.linspace(0, 3, 301)[:-1]  # three cycles
    truth = _phase(s)
    exact = mod.phase_scores(truth.clone(), truth)
    assert exact["r2_sin"] == pytest.approx(1.0) and exact["err_median"] == pytest.approx(0.0, abs=1e-6)
    quarter = mod.phase_scores(_phase(s + 0.25), truth)  # a quarter step late everywhere
    assert quarter["err_median"] == pytest.approx(0.25, abs=1e-4)
    assert quarter["err_p90"] == pytest.approx(0.25, abs=1e-4)
    mean = mod.phase_scores(truth.mean(0).expand_as(truth).clone(), truth)  # R^2 of predicting the mean is 0
    assert mean["r2_sin"] == pytest.approx(0.0, abs=1e-6) and mean["r2_cos"] == pytest.approx(0.0, abs=1e-6)


def test_an_input_constant_over_the_fit_samples_is_ignored(load_script):
    mod = load_script("privileged_observability")
    fit = torch.tensor([[0.0, 1.0], [2.0, 1.0], [4.0, 1.0]])
    standardise = mod.standardiser(fit)
    out = standardise(torch.tensor([[2.0, 5.0]]))  # the second input varies only in the test sample
    assert torch.allclose(out, torch.tensor([[0.0, 0.0]]))


def test_worlds_split_even_and_odd_and_masked_samples_drop(load_script):
    mod = load_script("privileged_observability")
    steps, worlds = 3, 4
    x = torch.arange(steps * worlds, dtype=torch.float32).reshape(steps, worlds, 1)  # value = 4 t + world
    keep = torch.ones(steps, worlds, dtype=torch.bool)
    keep[0] = False  # the first step of every world dropped
    fit, test = mod.split_by_world({"student": x, "action": 2 * x, "keep": keep})
    assert sorted(int(v) % worlds for v in fit["student"][:, 0]) == [0, 0, 2, 2]
    assert sorted(int(v) % worlds for v in test["student"][:, 0]) == [1, 1, 3, 3]
    assert int(fit["student"].min()) >= worlds and torch.equal(fit["action"], 2 * fit["student"])
    assert "keep" not in fit


def test_an_action_made_of_a_privileged_input_is_explained_only_with_it(load_script):
    """The report's action fits on hand-made samples: an action that is the stone delta's x is out of
    the student's reach and within the fits that are given the stones."""
    mod = load_script("privileged_observability")
    g = torch.Generator().manual_seed(1)

    def samples(n):
        stones = torch.randn(n, 6, generator=g)
        return {"student": torch.randn(n, 4, generator=g), "phase": _phase(torch.rand(n, generator=g)),
                "stones": stones, "action": stones[:, :1].clone()}

    lines = mod.report("x", samples(800), samples(200), mlp_steps=250, seed=0, hidden=(32,))
    r2 = {ln.split("action from ")[1].split(" mlp")[0].strip(): float(ln.split("R2 ")[1].split()[0])
          for ln in lines if "action from" in ln}
    assert r2["student"] < 0.2 and r2["student+phase"] < 0.2  # neither input holds the stones
    assert r2["student+stones"] > 0.9 and r2["teacher's"] > 0.9


def test_a_constant_column_is_left_out_of_the_mean_r2(load_script):
    mod = load_script("privileged_observability")
    truth = torch.stack((torch.linspace(0, 1, 50), torch.zeros(50)), dim=1)  # the second column never varies
    pred = truth + torch.tensor([0.0, 0.1])  # exact on the first, off by a constant on the second
    assert mod.r2_varying(pred, truth) == (pytest.approx(1.0), 1)


def test_a_rollout_keeps_no_sample_of_a_worlds_first_episode(load_script):
    mod = load_script("privileged_observability")
    # 1 s of 2 worlds: no episode ends, so every sample is of a first episode and none is kept
    data = mod.record(str(STUDENT), num_envs=2, seconds=1.0, skip_s=0.2, device="cpu", seed=0)
    assert data["student"].shape == (50, 2, 193) and data["phase"].shape == (50, 2, 2)
    assert data["stones"].shape == (50, 2, 6) and data["action"].shape == (50, 2, 21)
    assert not data["keep"].any()
    assert torch.allclose(data["phase"].pow(2).sum(-1), torch.ones(50, 2), atol=1e-5)  # sin^2 + cos^2
    with pytest.raises(SystemExit, match="second episodes"):
        mod.main([str(STUDENT), "--num-envs", "2", "--seconds", "1", "--mlp-steps", "1"])
