"""Term functions and classes (observations, rewards, terminations, events, curriculum) registered by name."""

from robot_rl.envs.mdp import curriculums, events, observations, rewards, terminations  # noqa: F401
from robot_rl.rewards import terms as _clf_terms  # noqa: F401  (CLF and holonomic reward terms)
