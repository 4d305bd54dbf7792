"""Term functions and classes (observations, rewards, terminations, events) registered by name."""

from robot_rl.envs.mdp import events, observations, rewards, terminations  # noqa: F401
