"""rsl-rl's training logger with its per-step bookkeeping kept on the device.

rsl-rl's ``Logger.process_env_step`` finds the finished episodes with ``nonzero()`` and copies
their returns and lengths to the host at every env step: three host syncs per step, each of
which drains the GPU queue and makes the next step's Python wait for the GPU. A training run
then collects slower than ``runner.learn`` without a log folder (which skips that bookkeeping):
0.51 s against 0.37 s per iteration on an H200 at 4096 envs (docs/benchmarks.md, fourth session).

Here a step only adds to the running sums and keeps the done mask and the sums at that step, on
the device. The finished episodes are read once per iteration, just before ``log()``, in
rsl-rl's order (step by step, env ids ascending), so ``rewbuffer`` / ``lenbuffer`` and the
logged "Mean reward" / "Mean episode length" are exactly rsl-rl's (``tests/test_logger.py``).
"""

from __future__ import annotations

import torch

from rsl_rl.utils.logger import Logger


class DeviceEpisodeLogger(Logger):
    """``rsl_rl.utils.logger.Logger`` with one host read per iteration instead of three per step."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # per env step since the last flush: (done [num_envs] bool, return sum, length), on the device
        self._pending: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = []

    def process_env_step(self, rewards: torch.Tensor, dones: torch.Tensor, extras: dict,
                         intrinsic_rewards: torch.Tensor | None = None) -> None:
        if self.writer is None:
            return
        if intrinsic_rewards is not None:  # RND's extra buffers: rsl-rl's own path
            self.flush()
            super().process_env_step(rewards, dones, extras, intrinsic_rewards)
            return
        if "episode" in extras:
            self.ep_extras.append(extras["episode"])
        elif "log" in extras:
            self.ep_extras.append(extras["log"])
        self.cur_reward_sum += rewards
        self.cur_episode_length += 1
        done = dones > 0
        self._pending.append((done, self.cur_reward_sum.clone(), self.cur_episode_length.clone()))
        self.cur_reward_sum.masked_fill_(done, 0.0)
        self.cur_episode_length.masked_fill_(done, 0.0)

    def flush(self) -> None:
        """Move the episodes finished since the last flush into rsl-rl's host buffers (one read)."""
        if not self._pending:
            return
        done = torch.stack([p[0] for p in self._pending])  # [steps, num_envs]
        returns = torch.stack([p[1] for p in self._pending])
        lengths = torch.stack([p[2] for p in self._pending])
        finished = torch.stack([returns[done], lengths[done]]).cpu()  # row-major: rsl-rl's order
        self._pending.clear()
        self.rewbuffer.extend(finished[0].tolist())
        self.lenbuffer.extend(finished[1].tolist())

    def log(self, *args, **kwargs) -> None:
        self.flush()
        super().log(*args, **kwargs)
