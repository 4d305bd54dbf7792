"""rsl-rl's training logger with its per-step bookkeeping kept on the device.

rsl-rl-lib 5.x's ``Logger.process_env_step`` finds the finished episodes with ``nonzero()`` and copies
their returns and lengths to the host at every env step: three host syncs per step, each of
which drains the GPU queue and makes the next step's Python wait for the GPU. A training run
then collects slower than ``runner.learn`` without a log folder (which skips that bookkeeping):
0.51 s against 0.37 s per iteration on an H200 at 4096 envs (docs/benchmarks.md, fourth session).

Here a step only adds to the running sums and keeps the done mask and the sums at that step, on
the device. The finished episodes are read once per iteration, just before ``log()``, in
rsl-rl's order (step by step, env ids ascending), so ``rewbuffer`` / ``lenbuffer`` and the
logged "Mean reward" / "Mean episode length" are exactly rsl-rl's (``tests/test_logger.py``).
rsl-rl-lib 6.x keeps that bookkeeping on the device itself (the same scheme: per-step sums and done
masks, read once per log), so under 6.x only the extras below are changed.

The episode extras (reward terms, terrain levels, curriculum values: ~40 keys, one dict per env
step) are reduced the same way. rsl-rl's ``log`` builds each key's mean on the device from one
``torch.cat`` per step (24 per key) and reads it back on its own (``add_scalar`` and the console
line): ~1000 small kernels and ~80 host syncs per iteration. Here each key is one ``cat`` and one
``mean``, all means are read in one copy, and rsl-rl's loop then runs on those host values (the
same means, the same tags and console lines).
"""

from __future__ import annotations

import torch

from rsl_rl.utils.logger import Logger
from robot_rl.training.curves import EPISODE_COUNT_TAG, is_episode_mean
from robot_rl.training.rsl_rl_version import rsl_rl_major

# rsl-rl-lib 5.x or 6.x; another major version fails here, saying what to install
RSL_RL_MAJOR = rsl_rl_major()


class DeviceEpisodeLogger(Logger):
    """``rsl_rl.utils.logger.Logger`` with one host read per iteration instead of three per step (5.x)
    and the episode extras reduced in one read per iteration instead of one per key (5.x and 6.x)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # per env step since the last flush: (done [num_envs] bool, return sum, length), on the device
        self._pending: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = []

    def process_env_step(self, *args, **kwargs) -> None:
        """rsl-rl's signature of the installed major version: ``(rewards, dones, extras,
        intrinsic_rewards=None)`` under 5.x, ``(dones, extras, step_dict)`` under 6.x (whose own
        bookkeeping is already on the device)."""
        if RSL_RL_MAJOR >= 6:
            super().process_env_step(*args, **kwargs)
        else:
            self._process_env_step_5x(*args, **kwargs)

    def _process_env_step_5x(self, rewards: torch.Tensor, dones: torch.Tensor, extras: dict,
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

    def reduce_extras(self) -> None:
        """Replace the per-step extras by one dict of their means, read from the device at once.

        A key's mean is over all its values in all steps, as rsl-rl's (a step without the key
        adds nothing; a Python number counts as one float32 value). Except where the env read out
        its episode statistics more than once in the iteration (the indexed-reset path logs every
        step with an ending; a rollout longer than ``env.episode_log_every``): there an episode
        mean is weighted by each read-out's ``Episode/count``, and the count is summed, so the
        iteration logs the mean over its episodes and how many ended, not a mean of read-outs."""
        if not self.ep_extras:
            return
        keys = list(dict.fromkeys(k for step in self.ep_extras for k in step))
        # the read-outs' episode counts, stacked once for every key weighted by them
        counted = [i for i, step in enumerate(self.ep_extras) if EPISODE_COUNT_TAG in step]
        counts = (torch.stack([torch.as_tensor(self.ep_extras[i][EPISODE_COUNT_TAG], device=self.device)
                               .float().reshape(()) for i in counted]) if len(counted) > 1 else None)
        position = {i: j for j, i in enumerate(counted)}
        means = []
        for k in keys:
            with_key = [i for i, step in enumerate(self.ep_extras) if k in step]
            if (counts is not None and len(with_key) > 1 and all(i in position for i in with_key)
                    and (k == EPISODE_COUNT_TAG or is_episode_mean(k))):
                # (an episode key comes with every count, so this is all the counts but for odd extras)
                key_counts = counts if with_key == counted else counts[[position[i] for i in with_key]]
                if k == EPISODE_COUNT_TAG:
                    means.append(key_counts.sum())
                    continue
                if all(torch.as_tensor(self.ep_extras[i][k]).numel() == 1 for i in with_key):
                    values = torch.stack([torch.as_tensor(self.ep_extras[i][k], device=self.device).float().reshape(())
                                          for i in with_key])
                    means.append((values * key_counts).sum() / key_counts.sum().clamp_min(1.0))
                    continue
            given = [self.ep_extras[i][k] for i in with_key]
            parts = [v.to(self.device).reshape(-1) for v in given if isinstance(v, torch.Tensor)]
            numbers = [float(v) for v in given if not isinstance(v, torch.Tensor)]
            if numbers:  # one small tensor for all of a key's Python numbers
                parts.append(torch.tensor(numbers, dtype=torch.float32, device=self.device))
            means.append(torch.cat(parts).float().mean())  # cat promotes int and bool parts
        values = torch.stack(means).cpu()  # the one host read of the extras
        self.ep_extras = [{k: values[i:i + 1] for i, k in enumerate(keys)}]

    def log(self, *args, **kwargs) -> None:
        self.flush()
        self.reduce_extras()
        # rsl-rl's log moves each extra to ``self.device`` before its mean: on the host values that
        # would be one copy and one read per key again, so it runs with the host as its device
        # (it uses the device for nothing else)
        device, self.device = self.device, "cpu"
        try:
            super().log(*args, **kwargs)
        finally:
            self.device = device
