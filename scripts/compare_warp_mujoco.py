"""MuJoCo-Warp against plain (C) MuJoCo on the G1 scene, control step by control step.

    python scripts/compare_warp_mujoco.py --steps 10

Both start from the default keyframe with zero action (the PD targets of the keyframe) and step the
same model; each row prints the largest ``|qpos_warp - qpos_C|`` [rad or m] and, as the yardstick,
how far plain MuJoCo moves from itself when its joint angles start 1e-6 rad apart (float32-sized):
a warp difference of that size is rounding carried by the contacts, one orders of magnitude above
it is the two engines computing different physics. With mujoco / mujoco-warp 4.0 the two columns
match (~4e-6 after ten steps); with 4.1 the first step already differs by 1.4e-2, which is why
``pyproject.toml`` holds both below 4.1.
"""

from __future__ import annotations

import argparse
import logging
from typing import Sequence

import mujoco
import numpy as np

from robot_rl.envs.manager_based_env import EnvCfg, build_scene
from robot_rl.sim import SimConfig, Simulation

log = logging.getLogger("compare_warp_mujoco")


def compare(steps: int, perturbation: float = 1e-6, num_worlds: int = 2) -> list[dict]:
    """Rows ``{"step", "warp_vs_c", "c_vs_perturbed_c", "ncon_c"}`` for ``steps`` control steps."""
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    m = build_scene(EnvCfg())
    sim = Simulation(m, num_worlds, SimConfig(), device="cpu")
    c, c_perturbed = mujoco.MjData(sim.mj_model), mujoco.MjData(sim.mj_model)
    for d in (c, c_perturbed):
        mujoco.mj_resetDataKeyframe(sim.mj_model, d, 0)
    c_perturbed.qpos[7:] += perturbation  # the joints, not the free base
    rows = []
    for k in range(steps):
        sim.step()
        for _ in range(sim.cfg.decimation):
            mujoco.mj_step(sim.mj_model, c)
            mujoco.mj_step(sim.mj_model, c_perturbed)
        q_warp = sim.data.qpos.numpy()[0]
        rows.append({"step": k, "warp_vs_c": float(np.abs(q_warp - c.qpos).max()),
                     "c_vs_perturbed_c": float(np.abs(c_perturbed.qpos - c.qpos).max()), "ncon_c": int(c.ncon)})
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=10, help="control steps (each SimConfig.decimation physics steps)")
    parser.add_argument("--perturbation", type=float, default=1e-6, help="joint-angle offset of the yardstick run [rad]")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    log.info("mujoco %s; largest |qpos| difference per control step", mujoco.__version__)
    log.info("step  warp-vs-C  C-vs-perturbed-C  contacts(C)")
    for row in compare(args.steps, args.perturbation):
        log.info("%4d  %9.2e  %16.2e  %11d", row["step"], row["warp_vs_c"], row["c_vs_perturbed_c"], row["ncon_c"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
