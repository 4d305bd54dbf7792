"""GraphedDistillation against rsl-rl's Distillation on one synthetic rollout (CPU test and GPU check).

Both start from the same student and teacher weights, fill their storage through rsl-rl's own
``act`` / ``process_env_step`` from the same random observations and dones, and run the same
updates. On the CPU the results agree to float rounding; on CUDA every gradient step after the
warm-up is a graph replay, so agreement also shows that each replay read its own time steps and
the current weights.
"""

from __future__ import annotations

import torch

from rsl_rl.algorithms import Distillation

from robot_rl.training.agent_cfg import AgentCfg
from robot_rl.training.graphed_distillation import GraphedDistillation
from robot_rl.training.graphed_ppo_check import compare_learners, construct, synthetic_obs


def build(graphed: bool, device: str = "cpu", num_envs: int = 16, steps: int = 6, num_actions: int = 5,
          **distillation_overrides):
    """A distillation (rsl-rl's, or GraphedDistillation) with a loaded teacher; the same weights
    for both (seed 0). The teacher reads the 'critic' group, the student the 'policy' one."""
    agent = AgentCfg(runner="distillation", num_steps_per_env=steps, graphed_update=graphed,
                     obs_groups={"student": ["policy"], "teacher": ["policy", "critic"]})
    agent.actor.hidden_dims = (32, 16)
    agent.actor.init_std = 0.1
    agent.critic.hidden_dims = (32, 16)
    agent.critic.init_std = 1.0
    for k, v in distillation_overrides.items():
        setattr(agent.distillation, k, v)
    alg = construct(GraphedDistillation if graphed else Distillation, agent, num_envs, num_actions, device)
    alg.teacher_loaded = True  # the teacher's random weights are as good a target as any here
    return alg


def fill_rollout(alg, seed: int = 2) -> None:
    """The same rollout for any algorithm built by ``build`` with the same sizes."""
    st, device = alg.storage, alg.device
    gen = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed + 1)  # the student's sampled actions in act()
    for _ in range(st.num_transitions_per_env):
        alg.act(synthetic_obs(st.num_envs, gen, device))
        dones = (torch.rand(st.num_envs, generator=gen) < 0.1).float().to(device)
        alg.process_env_step(synthetic_obs(st.num_envs, gen, device), torch.zeros(st.num_envs, device=device),
                             dones, {"time_outs": torch.zeros(st.num_envs, device=device)})


def parameters(alg) -> list[torch.Tensor]:
    return [p.detach().clone() for p in alg.student.parameters()]


def compare(device: str = "cpu", updates: int = 1, **build_kwargs) -> dict:
    """GraphedDistillation vs rsl-rl's Distillation (``compare_learners``)."""
    return compare_learners(build, fill_rollout, parameters, device, updates, **build_kwargs)
