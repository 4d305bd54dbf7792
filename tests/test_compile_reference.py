"""The compiled planner update gives the same references as the eager one (inductor on the CPU)."""

import pytest
import torch

from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
from robot_rl.envs.tasks import task_cfg_factory


@pytest.mark.slow
def test_compiled_planner_update_matches_eager():
    outs = []
    for compiled in (False, True):
        cfg = task_cfg_factory("G1-Stones-Teacher")()
        cfg.num_envs = 4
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
