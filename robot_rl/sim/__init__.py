"""Batched MuJoCo-Warp simulation with torch views."""

from robot_rl.sim.simulation import SimConfig, Simulation, name_to_ids, resolve_device

__all__ = ["SimConfig", "Simulation", "name_to_ids", "resolve_device"]
