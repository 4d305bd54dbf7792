"""rsl-rl runners with atomic checkpoint writes."""

from __future__ import annotations

from rsl_rl.runners import DistillationRunner, OnPolicyRunner

from robot_rl.training.checkpoints import atomic_torch_save


class _AtomicSave:
    def save(self, path: str, infos: dict | None = None) -> None:
        saved = self.alg.save()
        saved["iter"] = self.current_learning_iteration
        saved["infos"] = infos
        atomic_torch_save(saved, path)
        self.logger.save_model(path, self.current_learning_iteration)


class PPORunner(_AtomicSave, OnPolicyRunner):
    """OnPolicyRunner whose checkpoints are written atomically."""


class BCRunner(_AtomicSave, DistillationRunner):
    """DistillationRunner whose checkpoints are written atomically."""
