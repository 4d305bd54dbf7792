"""rsl-rl ``VecEnv`` adapter: observation groups as a ``TensorDict``, time-outs and logs in ``extras``."""

from __future__ import annotations

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from robot_rl.envs.manager_based_env import ManagerBasedRLEnv


class RslRlVecEnv(VecEnv):
    """Wraps a ``ManagerBasedRLEnv`` for rsl-rl's runners; tensors stay on the device.

    The env writes its observations into static buffers (CUDA-graph outputs) that the next step
    overwrites. rsl-rl holds on to the observation an action was sampled from across ``env.step``
    (``PPO.act`` keeps a reference, the rollout storage copies it only after the step), so this
    adapter hands out a copy of every observation group: without it the storage would pair each
    action with the *next* observation, the PPO ratio and KL would be wrong from the first
    minibatch and the adaptive learning rate would collapse to its floor.
    """

    def __init__(self, env: ManagerBasedRLEnv, clip_actions: float | None = None):
        self.env = env
        self.num_envs = env.num_envs
        self.num_actions = env.num_actions
        self.max_episode_length = env.max_episode_length
        self.device = env.device
        self.cfg = env.cfg
        self.clip_actions = clip_actions

    @property
    def episode_length_buf(self) -> torch.Tensor:
        return self.env.episode_length_buf

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        # rsl-rl randomises episode lengths at start-up (init_at_random_ep_len)
        self.env.episode_length_buf.copy_(value)

    def _wrap(self, obs: dict[str, torch.Tensor]) -> TensorDict:
        """A copy of the env's observation buffers (about 2.8 kB per world for the teacher task)."""
        return TensorDict({k: v.clone() for k, v in obs.items()}, batch_size=[self.num_envs], device=self.device)

    def get_observations(self) -> TensorDict:
        return self._wrap(self.env.get_observations())

    def step(self, actions: torch.Tensor):
        if self.clip_actions is not None:
            actions = actions.clamp(-self.clip_actions, self.clip_actions)
        obs, rew, done, extras = self.env.step(actions)
        return self._wrap(obs), rew, done.to(torch.long), extras

    def reset(self):
        obs, extras = self.env.reset()
        return self._wrap(obs), extras

    def state_dict(self) -> dict:
        """The wrapped env's checkpointed state (``ManagerBasedRLEnv.state_dict``)."""
        return self.env.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.env.load_state_dict(state)

    def close(self) -> None:
        self.env.close()
