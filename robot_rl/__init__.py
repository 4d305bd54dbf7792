"""robot_rl: physics-guided humanoid RL (PLANC) on MuJoCo-Warp, trained with rsl-rl."""

__version__ = "0.1.0"
