"""Roll a checkpoint in its own training env and print the planner's tracking errors over time.

    python scripts/rollout_diagnostics.py <model_N.pt or run folder> --noise policy --num-envs 32 --seconds 12
    python scripts/rollout_diagnostics.py <checkpoint> env.sim.solver_iterations=5 env.sim.ls_iterations=10


Every 2 s: the reference manager's logged |CoM x error|, |swing x error| and CLF ``V`` (as in
training's ``Reference/*`` scalars), the means of ``l_des``, the step time ``T_s``, the vertical CoM
velocity target ``u_des`` and the stance index, the episode time, the deepest contact penetration
of the window and the share of worlds whose Newton solve stopped at the iteration cap
(``env.sim.solver_iterations``; sampled at the last physics step of each control step); at the end
the terminations counted. ``key=value`` arguments
override the checkpoint's run config (e.g. solver settings, to see their effect on a walking
policy's contacts). ``--noise`` adds
Gaussian noise of that std to the deterministic action, as PPO's sampling does in training
(``--noise policy``: the checkpoint's own per-action std, logged as ``Policy/mean_std``, under rsl-rl-lib 6.x ``Model/mean_policy_std``). Runs on the CPU by default (``--device``).
"""

from __future__ import annotations

import argparse
import sys

import torch


def _policy_std(loaded) -> torch.Tensor:
    """[num_actions] the std the checkpoint's actor samples with (its Gaussian's parameter)."""
    dist = getattr(loaded.policy, "distribution", None)
    if dist is None:
        raise SystemExit(f"{loaded.checkpoint}: the policy has no Gaussian distribution; give --noise a number")
    if getattr(dist, "std_type", "scalar") == "log":
        return torch.exp(dist.log_std_param.detach())
    return dist.std_param.detach().clone()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint")
    p.add_argument("--noise", default="0", help="std of Gaussian noise added to each action, or 'policy': "
                   "the checkpoint's own per-action std (what PPO samples with in training)")
    p.add_argument("--num-envs", type=int, default=32)
    p.add_argument("--seconds", type=float, default=12.0)
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("overrides", nargs="*", help="key=value changes to the checkpoint's run config")
    args = p.parse_intermixed_args(argv)  # key=value overrides may follow the options
    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
    from robot_rl.envs.vecenv import RslRlVecEnv
    from robot_rl.tools.loading import load_policy

    torch.manual_seed(args.seed)
    loaded = load_policy(args.checkpoint, args.device,
                         overrides=[f"env.num_envs={args.num_envs}", "env.compile_reference=false", *args.overrides])
    env = ManagerBasedRLEnv(loaded.run_cfg.env, device=args.device)
    if env.reference is None:
        print(f"{loaded.run_cfg.task} has no planner: nothing to diagnose", file=sys.stderr)
        return 2
    if args.noise == "policy":
        noise = _policy_std(loaded)
    else:
        noise = torch.tensor(float(args.noise))
    noise = noise.to(args.device)
    print(f"action noise std: mean {float(noise.mean()):.3f}", flush=True)
    vec = RslRlVecEnv(env)
    obs = vec.get_observations()
    ends = {name: 0 for name in env.termination_manager.values}
    every = max(1, round(2.0 / env.step_dt))
    deepest = 0.0  # [m] over the current 2 s window
    capped, sampled = 0, 0  # world-steps whose last physics step used every solver iteration, of all
    with torch.inference_mode():
        for k in range(1, round(args.seconds / env.step_dt) + 1):
            action = loaded.policy(obs)
            obs, _, _, _ = vec.step(action + noise * torch.randn_like(action))
            for name, hit in env.termination_manager.values.items():
                ends[name] += int(hit.sum())
            deepest = max(deepest, env.sim.max_penetration())
            capped += int((env.sim.solver_iterations_used() >= env.sim.cfg.solver_iterations).sum())
            sampled += env.num_envs
            if k % every == 0:
                ref = env.reference
                logged = ref.log()  # the training log's Reference/* figures of this step
                print(f"t={k * env.step_dt:5.1f} s  |com_x err| {logged['Reference/com_x_error']:.3f} m  "
                      f"|swing_x err| {logged['Reference/swing_x_error']:.3f} m  "
                      f"l_des {ref.output.l_des.mean():.3f} m  T_s {ref.output.T_s.mean():.3f} s  "
                      f"u_des {ref.output.u_des.mean():+.3f} m/s  V {logged['Reference/V']:.1f}  "
                      f"stance index {ref.output.stance_index.float().mean():.2f}  "
                      f"episode {env.episode_time_s.mean():.1f} s  penetration {1e3 * deepest:.1f} mm  "
                      f"solver at cap {100.0 * capped / sampled:.0f} %", flush=True)
                deepest, capped, sampled = 0.0, 0, 0
    print(f"terminations over {args.seconds:g} s of {args.num_envs} worlds: "
          + (", ".join(f"{k} {v}" for k, v in ends.items() if v) or "none"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
