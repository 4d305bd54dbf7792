"""rsl-rl runners with atomic checkpoint writes and a logger that does not sync every env step."""

from __future__ import annotations

from rsl_rl.runners import DistillationRunner, OnPolicyRunner

from robot_rl.training.checkpoints import atomic_torch_save
from robot_rl.training.logger import DeviceEpisodeLogger

ENV_STATE_KEY = "env_state"
"""Where a checkpoint's ``infos`` keep the env's state."""


class _RobotRlRunner:
    def __init__(self, env, train_cfg: dict, log_dir: str | None = None, device: str = "cpu") -> None:
        super().__init__(env, train_cfg, log_dir=log_dir, device=device)
        # the same logger, with its per-step episode bookkeeping on the device (robot_rl.training.logger)
        self.logger = DeviceEpisodeLogger(
            log_dir=log_dir, cfg=self.cfg, env_cfg=self.env.cfg, num_envs=self.env.num_envs,
            is_distributed=self.is_distributed, gpu_world_size=self.gpu_world_size,
            gpu_global_rank=self.gpu_global_rank, device=self.device)

    def save(self, path: str, infos: dict | None = None) -> None:
        """rsl-rl's checkpoint, written atomically, with the env's state (the terrain curriculum's
        levels) under ``infos["env_state"]``: what ``load`` returns and a resume hands back to the
        env (``robot_rl.training.train``)."""
        saved = self.alg.save()
        saved["iter"] = self.current_learning_iteration
        saved["infos"] = {**(infos or {}), ENV_STATE_KEY: self.env.state_dict()}
        atomic_torch_save(saved, path)
        self.logger.save_model(path, self.current_learning_iteration)


class PPORunner(_RobotRlRunner, OnPolicyRunner):
    """OnPolicyRunner: checkpoints written atomically, episode bookkeeping on the device."""


class BCRunner(_RobotRlRunner, DistillationRunner):
    """DistillationRunner: checkpoints written atomically, episode bookkeeping on the device."""
