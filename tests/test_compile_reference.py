"""The compiled planner update gives the same references as the eager one (inductor on the CPU)."""

import pytest
import torch

from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.envs.tasks import task_cfg_factory


@pytest.mark.slow
@pytest.mark.parametrize("stance_index_rule", ["nearest", "advance"])
def test_compiled_planner_update_matches_eager(stance_index_rule):
    outs = []
    for compiled in (False, True):
        cfg = task_cfg_factory("G1-Stones-Teacher")()
        cfg.num_envs = 4
        cfg.reference.stance_index_rule = stance_index_rule
        cfg.compile_reference = compiled
        cfg.events = {}
        torch.manual_seed(0)
        env = ManagerBasedRLEnv(cfg, device="cpu")
        ys = []
        for k in range(30):
            env.step(0.2 * torch.sin(torch.arange(21.0) + 0.3 * k).expand(4, -1))
            ys.append(torch.cat((env.reference.output.y_des, env.reference.V[:, None]), -1).clone())
        outs.append(torch.stack(ys))
    torch.testing.assert_close(outs[1], outs[0], rtol=1e-4, atol=1e-4)


@pytest.mark.slow
def test_compiled_course_build_matches_eager(monkeypatch):
    """(On the GPU inductor emits triton; its C++ vectoriser for the CPU miscompiles this function's
    masked selects, so the CPU check runs it scalar.)"""
    import torch._inductor.config as inductor_config

    from robot_rl.terrains.config import TerrainConfig
    from robot_rl.terrains.courses import CourseTable

    monkeypatch.setattr(inductor_config.cpp, "simdlen", 1)

    cfg = TerrainConfig()
    tables = [CourseTable(cfg, 32, compile_build=c) for c in (False, True)]
    levels = torch.randint(0, cfg.num_levels, (32,), generator=torch.Generator().manual_seed(1))
    for difficulty in (None, 0.8):
        for t in tables:
            t.generate(None, levels, generator=torch.Generator().manual_seed(2), difficulty=difficulty)
        for name in ("box_center_w", "box_half_size", "footholds_w", "goal_x", "difficulty"):
            torch.testing.assert_close(getattr(tables[1], name), getattr(tables[0], name), rtol=1e-6, atol=1e-6)
        assert torch.equal(tables[1].terrain_type, tables[0].terrain_type)
