"""torchrun wiring that needs no NCCL: per-rank device and seed, rank-0-only logging."""

import pytest

from robot_rl.training.distributed import RankInfo, configure_for_rank, rank_info
from robot_rl.training.train import resolve_train_cfg


def test_single_process_is_not_distributed(monkeypatch):
    for k in ("WORLD_SIZE", "RANK", "LOCAL_RANK"):
        monkeypatch.delenv(k, raising=False)
    info = rank_info()
    assert info == RankInfo(1, 0, 0) and not info.distributed and info.is_main


def test_rank_gets_its_own_device_and_seed(monkeypatch):
    monkeypatch.setenv("WORLD_SIZE", "4")
    monkeypatch.setenv("RANK", "3")
    monkeypatch.setenv("LOCAL_RANK", "1")
    cfg = resolve_train_cfg([], ["device=cpu", "seed=10"])
    info = configure_for_rank(cfg)
    assert info.distributed and not info.is_main
    assert cfg.device == "cuda:1" and cfg.seed == 13


def test_inconsistent_environment_is_an_error(monkeypatch):
    monkeypatch.setenv("WORLD_SIZE", "2")
    monkeypatch.setenv("RANK", "2")
    with pytest.raises(ValueError, match="inconsistent torchrun"):
        rank_info()
