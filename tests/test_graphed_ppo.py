"""GraphedPPO against rsl-rl's own PPO.update: same rollout, same seed, same weights after."""

from __future__ import annotations

import copy

import pytest
import torch

from robot_rl.training.agent_cfg import AgentCfg
from robot_rl.training.graphed_ppo_check import build, compare, continue_from_checkpoint, fill_rollout, parameters


@pytest.mark.parametrize("ppo_overrides", [
    {},  # the teacher's settings: adaptive KL, clipped value loss
    {"learning_rate": 0.05, "desired_kl": 0.001},  # large steps: the learning rate goes down
    {"learning_rate": 1e-4, "desired_kl": 0.5},  # tiny steps: it goes up
    {"normalize_advantage_per_mini_batch": True, "use_clipped_value_loss": False},
])
def test_update_matches_rsl_rl_ppo(ppo_overrides):
    out = compare("cpu", updates=2, **ppo_overrides)
    ref, ours = out["rsl_rl"], out["graphed"]
    assert ours["learning_rate"] == pytest.approx(ref["learning_rate"], rel=1e-6)
    if "desired_kl" in ppo_overrides:  # the adaptive rule was exercised
        assert ref["learning_rate"] != pytest.approx(ppo_overrides["learning_rate"])
    for k in ("value", "surrogate", "entropy"):
        assert ours["losses"][k] == pytest.approx(ref["losses"][k], rel=1e-5, abs=1e-7), k
    assert ours["stats"].keys() == ref["stats"].keys()  # rsl-rl-lib 6.x: lr and policy std; 5.x: none
    for k, v in ref["stats"].items():
        assert ours["stats"][k] == pytest.approx(v, rel=1e-6), k
    assert out["max_weight_change"] > 1e-4  # the updates moved the weights
    assert out["max_weight_diff"] < 1e-5


def test_checkpoint_round_trips_through_plain_ppo():
    ours = build(True, learning_rate=0.05, desired_kl=0.001)
    fill_rollout(ours)
    ours.update()
    saved = copy.deepcopy(ours.save())
    assert isinstance(saved["optimizer_state_dict"]["param_groups"][0]["lr"], float)
    plain = build(False)
    plain.load(copy.deepcopy(saved), None, strict=True)  # rsl-rl's own PPO takes the checkpoint
    assert plain.learning_rate == pytest.approx(ours.learning_rate)
    back = build(True)
    back.load(copy.deepcopy(saved), None, strict=True)
    assert isinstance(back.optimizer.param_groups[0]["lr"], torch.Tensor)
    assert back._lr.item() == pytest.approx(ours.learning_rate)
    # both continue identically from the checkpoint
    after = continue_from_checkpoint((plain, back), fill_rollout, parameters, before_update=lambda: torch.manual_seed(5))
    for a, b in zip(*after):
        torch.testing.assert_close(b, a, rtol=1e-5, atol=1e-6)


def test_unsupported_settings_are_refused_with_what_to_do():
    with pytest.raises(ValueError, match="graphed_update=false"):
        build(True, use_mixed_precision=True)


def test_graphed_update_is_on_only_for_a_single_process_on_cuda():
    from robot_rl.training.agent_cfg import resolve_auto_flags, to_rsl_rl

    def algorithm(cfg, device, world_size=1):
        return to_rsl_rl(resolve_auto_flags(cfg, device, world_size))["algorithm"]["class_name"]

    assert algorithm(AgentCfg(), "cpu") == "rsl_rl.algorithms.PPO"
    assert algorithm(AgentCfg(), "cuda:0").endswith("GraphedPPO")
    assert algorithm(AgentCfg(), "cuda:0", world_size=2) == "rsl_rl.algorithms.PPO"
    assert algorithm(AgentCfg(graphed_update=False), "cuda:0") == "rsl_rl.algorithms.PPO"
    assert algorithm(AgentCfg(graphed_update=True), "cpu").endswith("GraphedPPO")  # explicit wins
    assert algorithm(AgentCfg(runner="distillation"), "cpu") == "rsl_rl.algorithms.Distillation"
    assert algorithm(AgentCfg(runner="distillation"), "cuda:0").endswith("GraphedDistillation")


def test_an_update_keeps_every_tensor_the_graph_reads_at_its_address():
    """The captured step reads weights, normaliser buffers and Adam state by address; rsl-rl's
    normaliser re-assigns its std buffer, which would leave a graph reading freed memory."""
    alg = build(True)

    def addresses():
        tensors = [*alg.actor.parameters(), *alg.critic.parameters(), *alg.actor.buffers(), *alg.critic.buffers(),
                   *(t for state in alg.optimizer.state.values() for t in state.values()), alg._lr]
        return [t.data_ptr() for t in tensors]

    fill_rollout(alg)
    alg.update()  # creates Adam's state
    before = addresses()
    std = alg.actor.obs_normalizer._std.clone()
    fill_rollout(alg, seed=9)
    alg.update()
    assert addresses() == before
    assert not torch.equal(alg.actor.obs_normalizer._std, std)  # the statistics did change, in place


def test_the_step_reads_nothing_back_to_the_host(monkeypatch):
    """A host read inside the step would break its CUDA-graph capture. The CPU's Adam reads its step
    counters (CUDA's capturable Adam does not), so the optimiser step is left out here."""
    from robot_rl.utils.op_count import capture_breakers

    alg = build(True)
    fill_rollout(alg)
    alg._bind()
    alg._advantages.copy_(alg.storage.advantages.flatten(0, 1))
    alg._idx.copy_(torch.randperm(alg._idx.numel()))
    alg._step()  # creates the gradients and Adam's state
    monkeypatch.setattr(alg.optimizer, "step", lambda: None)
    assert capture_breakers(alg._step) == {}
    # the detector does see rsl-rl's per-minibatch reads (its adaptive-rate `if` and `.item()`s)
    plain = build(False)
    fill_rollout(plain)
    monkeypatch.setattr(plain.optimizer, "step", lambda: None)
    assert capture_breakers(plain.update)


def test_graphed_act_matches_rsl_rls_act():
    """agent.graphed_act: the static-buffer act gives rsl-rl's values, distribution and (same seed,
    CPU) actions, call after call, and its stored log-prob belongs to its own action."""
    from robot_rl.training.graphed_ppo_check import compare_act

    out = compare_act("cpu", calls=5)
    assert out["ok"], out
    assert max(out["max_abs_diff"].values()) < 1e-5


def test_graphed_act_needs_the_graphed_learner():
    import pytest

    from robot_rl.training.agent_cfg import AgentCfg, to_rsl_rl

    with pytest.raises(ValueError, match="graphed_update"):
        to_rsl_rl(AgentCfg(graphed_update=False, graphed_act=True))
