"""Multi-GPU runs through ``torchrun``, as rsl-rl expects.

``torchrun --nproc_per_node=N -m robot_rl train ...`` starts N processes with ``WORLD_SIZE``,
``RANK`` and ``LOCAL_RANK`` set. Each rank simulates its own ``env.num_envs`` worlds on
``cuda:<LOCAL_RANK>`` with seed ``seed + RANK`` (different courses and noise per rank); rsl-rl
averages gradients over ranks (NCCL). Only rank 0 creates the run folder, writes the config,
logs to tensorboard and saves checkpoints.
"""

from __future__ import annotations

import os
from dataclasses import dataclass


@dataclass(frozen=True)
class RankInfo:
    """Where this process sits in a torchrun job (world_size 1 when not distributed)."""

    world_size: int = 1
    rank: int = 0
    local_rank: int = 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def rank_info() -> RankInfo:
    """Read torchrun's environment variables; errors name the inconsistent one."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local = int(os.environ.get("LOCAL_RANK", "0"))
    if not 0 <= rank < world or not 0 <= local < world:
        raise ValueError(f"inconsistent torchrun environment: WORLD_SIZE={world} RANK={rank} LOCAL_RANK={local}")
    return RankInfo(world, rank, local)


def configure_for_rank(cfg, info: RankInfo | None = None):
    """Per-rank device and seed on a ``TrainCfg`` (in place); returns the ``RankInfo``."""
    info = info or rank_info()
    if info.distributed:
        cfg.device = f"cuda:{info.local_rank}"
        cfg.seed = cfg.seed + info.rank
    return info
