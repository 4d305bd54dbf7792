"""MuJoCo-Warp against plain (C) MuJoCo on the G1 scene, control step by control step.

    python scripts/compare_warp_mujoco.py --steps 10
    python scripts/compare_warp_mujoco.py --at-origin --iterations 20   # the old start, solver converged

Both start from the default keyframe stood on the start platform's spawn foothold (as the
environment spawns it) with zero action (the PD targets of the keyframe) and step the same model;
each row prints the largest ``|qpos_warp - qpos_C|`` [rad or m] and, as the yardstick, how far plain
MuJoCo moves from itself when its joint angles start 1e-6 rad apart (float32-sized): a warp
difference of that size is rounding carried by the contacts, one orders of magnitude above it is the
two engines computing different physics. The last column is the most Newton iterations a physics
step of C MuJoCo took in that control step: at ``--iterations`` the solve was cut short, and the two
engines' unconverged iterates differ (with 4.0 as with 4.1) by far more than rounding.

``--at-origin`` keeps the keyframe at the origin, as this script did before: there the robot stands
half inside the 1 m start platform (thigh capsules 15 cm deep), and MuJoCo 4.1's capsule-box collider,
which handles a centerline inside the box, gives 37 contacts at the first ``mj_forward`` where 4.0
gave 25 (MuJoCo-Warp 4.1 gives the same 37). The Newton solve then needs 6 iterations, one more than
``SimConfig.solver_iterations``: that truncation, not the engines, was the 1.4e-2 difference at the
first step that 4.1 showed (with ``--iterations 6`` or more: 5e-7, like 4.0).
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


def compare(steps: int, perturbation: float = 1e-6, num_worlds: int = 2, at_origin: bool = False,
            iterations: int | None = None) -> list[dict]:
    """Rows ``{"step", "warp_vs_c", "c_vs_perturbed_c", "ncon_c", "niter_c"}`` for ``steps`` control
    steps (``niter_c``: the most solver iterations of C MuJoCo's physics steps in that control step).

    ``at_origin``: start at the origin, half inside the start platform, instead of on its spawn
    foothold. ``iterations``: Newton iterations per physics step (default ``SimConfig``'s)."""
    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    m = build_scene(EnvCfg(), keyframe_on_spawn=not at_origin)
    cfg = SimConfig() if iterations is None else SimConfig(solver_iterations=iterations)
    sim = Simulation(m, num_worlds, cfg, device="cpu")
    c, c_perturbed = mujoco.MjData(sim.mj_model), mujoco.MjData(sim.mj_model)
    for d in (c, c_perturbed):
        mujoco.mj_resetDataKeyframe(sim.mj_model, d, 0)
    c_perturbed.qpos[7:] += perturbation  # the joints, not the free base
    rows = []
    for k in range(steps):
        sim.step()
        niter = 0
        for _ in range(sim.cfg.decimation):
            mujoco.mj_step(sim.mj_model, c)
            mujoco.mj_step(sim.mj_model, c_perturbed)
            niter = max(niter, int(c.solver_niter[0]))
        q_warp = sim.data.qpos.numpy()[0]
        rows.append({"step": k, "warp_vs_c": float(np.abs(q_warp - c.qpos).max()),
                     "c_vs_perturbed_c": float(np.abs(c_perturbed.qpos - c.qpos).max()), "ncon_c": int(c.ncon),
                     "niter_c": niter})
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=10, help="control steps (each SimConfig.decimation physics steps)")
    parser.add_argument("--perturbation", type=float, default=1e-6, help="joint-angle offset of the yardstick run [rad]")
    parser.add_argument("--at-origin", action="store_true",
                        help="start at the origin, half inside the start platform (this script's old start)")
    parser.add_argument("--iterations", type=int, default=None,
                        help=f"Newton iterations per physics step (default {SimConfig().solver_iterations})")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    iterations = SimConfig().solver_iterations if args.iterations is None else args.iterations
    log.info("mujoco %s; largest |qpos| difference per control step (solver iterations %d, start %s)",
             mujoco.__version__, iterations, "at the origin" if args.at_origin else "on the spawn foothold")
    log.info("step  warp-vs-C  C-vs-perturbed-C  contacts(C)  max-iterations(C)")
    for row in compare(args.steps, args.perturbation, at_origin=args.at_origin, iterations=args.iterations):
        log.info("%4d  %9.2e  %16.2e  %11d  %17d", row["step"], row["warp_vs_c"], row["c_vs_perturbed_c"],
                 row["ncon_c"], row["niter_c"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
