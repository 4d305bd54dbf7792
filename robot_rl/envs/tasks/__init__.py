"""Task registry: names -> env config factories, also registered with gymnasium."""

from __future__ import annotations

import difflib
import importlib
from typing import Callable

import gymnasium as gym

from robot_rl.envs.manager_based_env import EnvCfg

# name -> (env config factory, agent config factory), each "module:function"
_TASKS: dict[str, tuple[str, str]] = {
    "G1-Flat-Baseline": ("robot_rl.envs.tasks.g1_velocity:g1_flat_baseline_cfg",
                         "robot_rl.envs.tasks.g1_velocity:baseline_agent_cfg"),
    "G1-Stones-Baseline": ("robot_rl.envs.tasks.g1_velocity:g1_stones_baseline_cfg",
                           "robot_rl.envs.tasks.g1_velocity:baseline_agent_cfg"),
    "G1-Stones-Teacher": ("robot_rl.envs.tasks.g1_stepping:g1_stones_teacher_cfg",
                          "robot_rl.envs.tasks.g1_stepping:teacher_agent_cfg"),
    "G1-Stones-Distill": ("robot_rl.envs.tasks.g1_stepping:g1_stones_distill_cfg",
                          "robot_rl.envs.tasks.g1_stepping:distill_agent_cfg"),
    "G1-Stones-Finetune": ("robot_rl.envs.tasks.g1_stepping:g1_stones_finetune_cfg",
                           "robot_rl.envs.tasks.g1_stepping:finetune_agent_cfg"),
}


def register_task(name: str, cfg_entry_point: str, agent_entry_point: str) -> None:
    """Add a task: each entry point is ``module:function`` returning an ``EnvCfg`` / ``AgentCfg``."""
    _TASKS[name] = (cfg_entry_point, agent_entry_point)
    if name not in gym.registry:
        gym.register(id=name, entry_point="robot_rl.envs.tasks:make_gym_env",
                     kwargs={"task": name}, disable_env_checker=True)


def task_names() -> list[str]:
    return sorted(_TASKS)


def _entry(name: str, which: int) -> Callable:
    if name not in _TASKS:
        close = difflib.get_close_matches(name, _TASKS, n=1)
        hint = f" Did you mean '{close[0]}'?" if close else ""
        raise KeyError(f"unknown task '{name}'.{hint} Tasks: {task_names()}")
    module, func = _TASKS[name][which].split(":")
    return getattr(importlib.import_module(module), func)


def task_cfg_factory(name: str) -> Callable[[], EnvCfg]:
    """The function building task ``name``'s default ``EnvCfg``."""
    return _entry(name, 0)


def agent_cfg_factory(name: str) -> Callable:
    """The function building task ``name``'s default ``AgentCfg``."""
    return _entry(name, 1)


def make_gym_env(task: str, num_envs: int | None = None, device: str | None = None, **overrides):
    """Build a task's ``ManagerBasedRLEnv`` (the gymnasium entry point; ``gym.make(task)`` lands here)."""
    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv

    cfg = task_cfg_factory(task)()
    if num_envs is not None:
        cfg.num_envs = num_envs
    for key, value in overrides.items():
        setattr(cfg, key, value)
    return ManagerBasedRLEnv(cfg, device=device)


for _name, (_env_entry, _agent_entry) in list(_TASKS.items()):
    register_task(_name, _env_entry, _agent_entry)
