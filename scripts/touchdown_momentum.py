"""How each policy's CoM lands: its vertical velocity just before touchdown against the planner's target.

    python scripts/touchdown_momentum.py proposed=policies/g1_stones_student_finetuned_seed1/model_5981.pt \
        no_momentum=policies/g1_stones_no_momentum_seed1/model_4168.pt --terrain height --difficulty 1.0 \
        --num-envs 16 --seconds 12 [--pushes --override "env.events.push.interval_range_s=[2,4]"] --json td.json

PLANC's momentum shaping is one number per step: the pre-impact vertical CoM velocity ``u_des``
[m/s] that the planner predicts will bring the next step's angular momentum about the new stance
foot to the orbit's (the CoM height target ends each step at that rate; the ``no_momentum``
ablation sets it to 0). This rolls each policy's mean action in the evaluation env of ``robot-rl
evaluate`` (no noise, fixed difficulty, 0.6 m/s; ``--pushes`` keeps the run's pushes and
``--override`` changes the config, as in ``robot-rl evaluate``) and finds the touchdowns in the sole
contacts as ``scripts/gait_stats.py`` does (``robot_rl.tools.gait.touchdowns``, after ``--min-air-s``
off the ground), after ``--settle-s`` and before the world's first termination. For each it takes
the control step before the contact: the world-frame vertical velocity of the whole-body CoM, the
planner's ``u_des`` and the planner's phase in its step (``(t - t_step_start) / T_s``; the planner
switches steps by time, so a phase below 1 is a foot landing before the plan's step ended). Prints
per policy the touchdowns counted, the mean phase, the mean and mean magnitude of ``u_des`` and of
the CoM's vertical velocity, the mean |velocity - u_des| and their correlation over the touchdowns
(nan when ``u_des`` is constant). What the landing is for, it also reads at each of the planner's
step starts (foot switches, by time): the orbital energy the step starts with (the planner's
``energy_plus``, ``(L/z)^2 - (g/z) p^2`` from the CoM's position ``p`` and angular momentum ``L``
about the new stance foot [m^2/s^2]) against the orbit's ``E_star``, as its mean and mean
|E+ - E*|. It measures whether a student lands the way its planner asks and keeps its orbit,
which Table I's success rates do not.
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def rollout_touchdowns(checkpoint: str, terrain: str, difficulty: float, num_envs: int, seconds: float,
                       settle_s: float, min_air_s: float, pushes: bool, overrides: list[str], device: str) -> dict:
    """Per touchdown (numpy arrays, one entry each): the planner's ``u_des`` [m/s], the world vertical
    CoM velocity [m/s] and the planner's phase, all at the control step before the contact; per
    planner step start, its orbital energy ``energy_plus`` [m^2/s^2]; the orbit's ``E_star`` and the
    number of worlds that ended in the rollout."""
    from robot_rl.tools.gait import touchdowns
    from robot_rl.tools.loading import diagnostic_env, load_policy, mean_action_steps

    loaded = load_policy(checkpoint, device, overrides=overrides)
    env = diagnostic_env(loaded, num_envs, terrain, difficulty, seconds + 1.0, device, pushes=pushes)
    if env.reference is None:
        env.close()
        raise ValueError(f"{checkpoint}: its task ({loaded.run_cfg.task}) has no planner, so no u_des to land on")
    planner = env.reference.planner
    steps = round(seconds / env.step_dt)
    # after the worlds have all ended the arrays stay zero and not alive: no touchdown is counted there
    contact = np.zeros((steps, num_envs, 2), dtype=bool)
    u_des, com_vz, phase = (np.zeros((steps, num_envs)) for _ in range(3))
    alive_log = np.zeros((steps, num_envs), dtype=bool)
    settle = max(1, round(settle_s / env.step_dt))  # also: step 0 has no step before it
    energy = []
    for k, alive in mean_action_steps(loaded, env, steps):
        contact[k] = env.robot.contact_flags()[:, :2].cpu().numpy()
        u_des[k] = planner.output.u_des.cpu().numpy()
        com_vz[k] = env.robot.com_vel_w[:, 2].cpu().numpy()
        phase[k] = ((env.episode_time_s - planner.t_step_start) / planner.T_s).cpu().numpy()
        alive_log[k] = alive.numpy()
        started = planner.output.foot_switch.bool().cpu() & alive
        if k >= settle and started.any():  # boolean indexing copies the live buffer's values
            energy.append(planner.energy_plus.cpu().numpy()[started.numpy()])
    events = touchdowns(contact, min_air_steps=max(1, round(min_air_s / env.step_dt)))
    counted = events.any(axis=2)  # [T, N]: a touchdown of either foot
    counted[:settle] = False
    counted &= alive_log
    t, w = np.nonzero(counted)
    return {"u_des": u_des[t - 1, w], "com_vz": com_vz[t - 1, w], "phase": phase[t - 1, w],
            "energy_plus": np.concatenate(energy) if energy else np.zeros(0), "E_star": planner.cfg.E_star,
            "ended": int((~alive_log[-1]).sum()) if steps else 0}


def summarise(u_des: np.ndarray, com_vz: np.ndarray, phase: np.ndarray, energy_plus: np.ndarray,
              E_star: float) -> dict:
    """Means over the touchdowns ([m/s]; the phase unitless), the correlation of the CoM's vertical
    velocity with ``u_des``, and the step starts' orbital energy against ``E_star`` [m^2/s^2]."""
    n = len(u_des)
    orbit = ({"step_starts": len(energy_plus), "energy_plus_mean": float(energy_plus.mean()),
              "energy_error_abs_mean": float(np.abs(energy_plus - E_star).mean()), "E_star": E_star}
             if len(energy_plus) else {"step_starts": 0, "E_star": E_star})
    if n == 0:
        return {"touchdowns": 0, **orbit}
    varies = n > 1 and u_des.std() > 0 and com_vz.std() > 0
    corr = float(np.corrcoef(u_des, com_vz)[0, 1]) if varies else float("nan")
    return {"touchdowns": n, "phase_mean": float(phase.mean()), "u_des_mean": float(u_des.mean()),
            "u_des_abs_mean": float(np.abs(u_des).mean()), "com_vz_mean": float(com_vz.mean()),
            "com_vz_abs_mean": float(np.abs(com_vz).mean()), "error_abs_mean": float(np.abs(com_vz - u_des).mean()),
            "correlation": corr, **orbit}


def main(argv=None) -> int:
    from robot_rl.tools.gait import add_rollout_arguments, parse_rollout_arguments
    from robot_rl.utils.files import atomic_write_text

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_rollout_arguments(p, terrain="height", seconds=12.0, policies_help=(
        "model_<it>.pt or run folders of tasks with the planner (unlabelled: the run folder names it)"))
    p.add_argument("--pushes", action="store_true", help="keep the runs' pushes (as robot-rl evaluate --pushes)")
    p.add_argument("--override", nargs="*", default=[], metavar="KEY=VALUE", help="changes to the runs' configs")
    p.add_argument("--json", default=None, help="write the summaries here")
    a, specs = parse_rollout_arguments(p, argv)
    report = {"settings": {k: v for k, v in vars(a).items() if k not in ("policies", "json")}, "policies": {}}
    conditions = ("the runs' pushes" if a.pushes else "no pushes") + "".join(", " + o for o in a.override)
    print(f"{a.terrain} at d = {a.difficulty}, {a.num_envs} worlds, {a.seconds:g} s, mean action, {conditions}; "
          "per touchdown, the control step before the contact: the planner's phase in its step, its u_des "
          "and the CoM's vertical velocity [m/s, world]; per planner step start, the orbital energy E+ "
          "against the orbit's E* [m^2/s^2]")
    print(f"{'policy':>18} {'touchdowns':>10} {'phase':>6} {'u_des':>7} {'|u_des|':>7} {'CoM vz':>7} "
          f"{'|CoM vz|':>8} {'|err|':>6} {'corr':>6} {'E+':>6} {'|E+-E*|':>7} {'ended':>5}")
    for label, path in specs:
        try:
            r = rollout_touchdowns(path, a.terrain, a.difficulty, a.num_envs, a.seconds, a.settle_s, a.min_air_s,
                                   a.pushes, a.override, a.device)
        except ValueError as e:
            p.error(str(e))
        s = summarise(r["u_des"], r["com_vz"], r["phase"], r["energy_plus"], r["E_star"])
        report["policies"][label] = {"checkpoint": path, "summary": s, "ended": r["ended"]}
        if s["touchdowns"]:
            print(f"{label:>18} {s['touchdowns']:10d} {s['phase_mean']:6.2f} {s['u_des_mean']:+7.3f} "
                  f"{s['u_des_abs_mean']:7.3f} {s['com_vz_mean']:+7.3f} {s['com_vz_abs_mean']:8.3f} "
                  f"{s['error_abs_mean']:6.3f} {s['correlation']:6.2f} {s.get('energy_plus_mean', float('nan')):6.3f} "
                  f"{s.get('energy_error_abs_mean', float('nan')):7.3f} {r['ended']:5d}")
        else:
            print(f"{label:>18} {0:10d} (no touchdown counted) {r['ended']:5d}")
    if a.json:
        atomic_write_text(a.json, json.dumps(report, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
