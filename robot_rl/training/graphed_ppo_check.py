"""GraphedPPO against rsl-rl's PPO on one synthetic rollout: the CPU test and the GPU check share it.

Both algorithms start from the same weights, fill their storage through rsl-rl's own ``act`` /
``process_env_step`` from the same random observations, rewards and dones, and run one update
from the same seed. On the CPU the results agree to float rounding; on CUDA the graphed run
replays its captured step for every minibatch after the warm-up, so agreement there also shows
that each replay read its own minibatch and the current weights.
"""

from __future__ import annotations

from types import SimpleNamespace

import torch
from tensordict import TensorDict

from rsl_rl.algorithms import PPO

from robot_rl.training.agent_cfg import AgentCfg, to_rsl_rl
from robot_rl.training.graphed_ppo import GraphedPPO


def synthetic_obs(num_envs: int, gen: torch.Generator, device: str) -> TensorDict:
    """Random observation groups: 'policy' [num_envs, 7], 'critic' [num_envs, 9]."""
    return TensorDict({"policy": torch.randn(num_envs, 7, generator=gen).to(device),
                       "critic": torch.randn(num_envs, 9, generator=gen).to(device)}, batch_size=[num_envs])


def build(graphed: bool, device: str = "cpu", num_envs: int = 16, steps: int = 6, num_actions: int = 5,
          graphed_act: bool = False, **ppo_overrides):
    """A PPO (rsl-rl's, or GraphedPPO, optionally with ``graphed_act``) for a synthetic task; the
    same weights for both (seed 0)."""
    agent = AgentCfg(num_steps_per_env=steps, graphed_update=graphed, graphed_act=graphed_act)
    agent.actor.hidden_dims = (32, 16)
    agent.critic.hidden_dims = (32, 16)
    agent.obs_groups = {"actor": ["policy"], "critic": ["policy", "critic"]}
    for k, v in ppo_overrides.items():
        setattr(agent.ppo, k, v)
    return construct(GraphedPPO if graphed else PPO, agent, num_envs, num_actions, device)


def construct(alg_class, agent: AgentCfg, num_envs: int, num_actions: int, device: str):
    """``alg_class`` built by rsl-rl's own ``construct_algorithm`` from ``agent`` for a synthetic
    task (observations of ``synthetic_obs``); model weights from seed 0, so both learners match."""
    cfg = to_rsl_rl(agent)
    cfg["multi_gpu"] = None
    env = SimpleNamespace(num_envs=num_envs, num_actions=num_actions)
    torch.manual_seed(0)
    return alg_class.construct_algorithm(synthetic_obs(num_envs, torch.Generator().manual_seed(1), device), env, cfg, device)


def fill_rollout(alg, seed: int = 2) -> None:
    """The same rollout for any algorithm built by ``build`` with the same sizes."""
    st, device = alg.storage, alg.device
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed + 1)  # the actions sampled in act()
    for _ in range(st.num_transitions_per_env):
        alg.act(synthetic_obs(st.num_envs, gen, device))
        rewards = torch.randn(st.num_envs, generator=gen).to(device)
        dones = (torch.rand(st.num_envs, generator=gen) < 0.1).float().to(device)
        alg.process_env_step(synthetic_obs(st.num_envs, gen, device), rewards, dones,
                             {"time_outs": torch.zeros(st.num_envs, device=device)})
    alg.compute_returns(synthetic_obs(st.num_envs, gen, device))


def parameters(alg) -> list[torch.Tensor]:
    return [p.detach().clone() for p in list(alg.actor.parameters()) + list(alg.critic.parameters())]


def compare_learners(build, fill_rollout, parameters, device: str = "cpu", updates: int = 1,
                     before_update=None, report=None, **build_kwargs) -> dict:
    """rsl-rl's learner and its graphed twin (``build(graphed, device, **build_kwargs)``), each
    given the same ``updates`` rollouts and updated; their losses, capture state and weights.
    ``before_update(u)`` runs before update ``u`` of each; ``report(alg)`` adds per-learner figures.
    The last update's losses and (rsl-rl-lib 6.x) stats are kept per learner."""
    algs = {name: build(name == "graphed", device, **build_kwargs) for name in ("rsl_rl", "graphed")}
    start = parameters(algs["rsl_rl"])
    out = {"device": device, "updates": updates}
    for name, alg in algs.items():
        for u in range(updates):
            fill_rollout(alg, seed=2 + 10 * u)
            if before_update is not None:
                before_update(u)
            losses, stats = split_update_result(alg.update())
        out[name] = {"losses": losses, "stats": stats, "captured": getattr(alg, "_graph", None) is not None,
                     "capture_error": getattr(alg, "capture_error", None), **(report(alg) if report else {})}
    out.update(weight_differences(start, parameters(algs["rsl_rl"]), parameters(algs["graphed"])))
    out["algorithms"] = algs
    return out


def split_update_result(result) -> tuple[dict[str, float], dict[str, float]]:
    """(losses, stats) of an ``update``: rsl-rl-lib 6.x returns both, 5.x the losses only."""
    return result if isinstance(result, tuple) else (result, {})


def continue_from_checkpoint(algs, fill_rollout, parameters, before_update=None) -> list[list[torch.Tensor]]:
    """Each learner of ``algs`` (loaded from one checkpoint) given the same fresh rollout (seed 7)
    and updated once; their weights after, for the caller to compare."""
    after = []
    for alg in algs:
        fill_rollout(alg, seed=7)
        if before_update is not None:
            before_update()
        alg.update()
        after.append(parameters(alg))
    return after


def compare(device: str = "cpu", updates: int = 1, **build_kwargs) -> dict:
    """GraphedPPO vs rsl-rl's PPO (``compare_learners``), the same minibatch permutation for both."""
    return compare_learners(build, fill_rollout, parameters, device, updates,
                            before_update=lambda u: torch.manual_seed(4 + u),
                            report=lambda alg: {"learning_rate": float(alg.learning_rate)}, **build_kwargs)


def weight_differences(start: list[torch.Tensor], ref: list[torch.Tensor], ours: list[torch.Tensor]) -> dict:
    """How far rsl-rl's updates moved the weights, and how far the graphed learner's ended from them."""
    return {"max_weight_change": max((a - b).abs().max().item() for a, b in zip(ref, start)),
            "max_weight_diff": max((a - b).abs().max().item() for a, b in zip(ref, ours))}


def compare_act(device: str = "cpu", calls: int = 6, num_envs: int = 16) -> dict:
    """GraphedPPO's graphed ``act`` against rsl-rl's on the same weights and observations, call by
    call (on CUDA the calls after the warm-up are graph replays). The sample differs by design
    once replays draw from the graph's generator offsets, so what must agree is what does not
    depend on it: values and distribution parameters exactly (up to float rounding), and the
    log-probability the graph stored for its own action under rsl-rl's distribution. On the CPU
    both draw from the same seed and the actions must agree too. Each replay must draw anew."""
    graphed = build(True, device, num_envs, steps=calls, graphed_act=True)
    ref = build(False, device, num_envs, steps=calls)
    gen = torch.Generator().manual_seed(3)
    worst = {"values": 0.0, "params": 0.0, "log_prob": 0.0, "actions": 0.0}
    previous = None
    varies = True
    with torch.inference_mode():
        for call in range(calls):
            obs = synthetic_obs(num_envs, gen, device)
            torch.manual_seed(10 + call)
            a = graphed.act(obs).clone()
            g = graphed.transition
            torch.manual_seed(10 + call)
            b = ref.act(obs)
            r = ref.transition
            worst["values"] = max(worst["values"], float((g.values - r.values).abs().max()))
            worst["params"] = max(worst["params"], max(float((x - y).abs().max())
                                                       for x, y in zip(g.distribution_params, r.distribution_params)))
            worst["log_prob"] = max(worst["log_prob"], float(
                (g.actions_log_prob - ref.actor.get_output_log_prob(a)).abs().max()))
            worst["actions"] = max(worst["actions"], float((a - b).abs().max()))
            if previous is not None and torch.equal(previous, a):
                varies = False
            previous = a
            for alg in (graphed, ref):
                alg.process_env_step(obs, torch.zeros(num_envs, device=device), torch.zeros(num_envs, device=device),
                                     {"time_outs": torch.zeros(num_envs, device=device)})
    captured = graphed._captured_act.graph is not None
    tol = 1e-4
    ok = (worst["values"] < tol and worst["params"] < tol and worst["log_prob"] < tol and varies
          and (worst["actions"] < tol if device == "cpu" else captured))
    return {"device": device, "calls": calls, "max_abs_diff": worst, "samples_vary": varies,
            "captured": captured, "capture_error": graphed._captured_act.error, "ok": ok}
