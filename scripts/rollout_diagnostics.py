"""Roll a checkpoint in its own training env and print the planner's tracking errors over time.

    python scripts/rollout_diagnostics.py <model_N.pt or run folder> --noise policy --num-envs 32 --seconds 12
    python scripts/rollout_diagnostics.py <checkpoint> env.sim.solver_iterations=5 env.sim.ls_iterations=10


Every 2 s: the reference manager's logged |CoM x error|, |swing x error| and CLF ``V`` (as in
training's ``Reference/*`` scalars), the means of ``l_des``, the step time ``T_s``, the vertical CoM
velocity target ``u_des`` and the stance index, the episode time, the deepest contact penetration of
the window and the share of worlds whose Newton solve stopped at the iteration cap
(``env.sim.solver_iterations``; sampled at the last physics step of each control step), and the
reward the worlds earned per second of the window (the sum of their control-step rewards, what PPO
maximises, with its CLF term apart), the step time the LIP law gives the window's steps from their
start states (what the proposed planner would have chosen; a fixed-T checkpoint's steps read against
it) with the share clamped at ``t_max`` and the mean orbital energy those steps started with (the
planner's ``energy_plus``, beside its target ``E_star``), the share of world-steps whose
``u_des`` sits at its ``u_max`` clip and the footholds the stance index advanced per step (1: one
stone a step; 0.5: two steps per stone); at the end the terminations counted and the reward per second
over the whole rollout. Two behaviours of one task compare on it: which earns more per second is the
one PPO's per-step objective prefers, however long each one's episodes run. ``key=value`` arguments
override the checkpoint's run config (e.g. solver settings, to see their effect on a walking
policy's contacts). ``--noise`` adds Gaussian noise of that std to the deterministic action, as
PPO's sampling does in training (``--noise policy``: the checkpoint's own per-action std, logged as
``Policy/mean_std``, under rsl-rl-lib 6.x ``Model/mean_policy_std``). Runs on the CPU by default
(``--device``).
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


class _ClfCounter:
    """All worlds' CLF reward of the current window, ``window`` [reward], a 0-d tensor.

    The reward manager keeps per-term episode sums for logging; a step computes its rewards before
    it resets the worlds it ended, so the CLF sum's growth across ``compute`` is the term's reward of
    the step, before a reset zeroes it. Wrapping ``compute`` with tensor operations only keeps the
    step capturable as a CUDA graph on the GPU (the wrapper is captured with it). A task without a
    ``clf`` term counts 0.
    """

    def __init__(self, env):
        self.window = torch.zeros((), device=env.device)
        sums = env.reward_manager.episode_sums.get("clf")
        if sums is None:
            return
        compute = env.reward_manager.compute

        def counted(dt):
            before = sums.clone()
            out = compute(dt)
            self.window += (sums - before).sum()
            return out

        env.reward_manager.compute = counted


class _StepTimeLaw:
    """The step time the LIP law gives each step that starts, and how often ``u_des`` sits at its clip.

    The proposed planner sets ``T_s = step_time(p+, L+, eps l_des, z~)`` at each step start; under
    ``fixed_step_time`` (the fixed-T ablation) the same law, fed the planner's own start state of the
    step (``x_start``, ``v_start``, ``z_lip``, ``l_des``), says what the proposed planner would have
    asked of that step, so a fixed-T walker's steps can be read against it (for a proposed-planner
    checkpoint it reproduces ``T_s``). Steps of standing worlds and a reset's first step (``T_init``)
    are left out. Sums over the current window, 0-d tensors updated with tensor operations only:
    ``T_sum`` [s], ``E_sum`` [m^2/s^2] (the planner's orbital energy of the measured start state,
    ``energy_plus``, against its target ``E_star``), ``steps``, ``at_t_max`` (steps whose law time
    is clamped at ``t_max``), ``u_clipped`` (world-steps whose ``|u_des|`` is at ``u_max``),
    ``walking`` (world-steps of worlds that are not standing), ``stones`` (how many footholds the
    stance index advanced over the ``stone_steps`` steps whose previous step's stance index is known:
    1 a step walks one stone per step, 0.5 two steps per stone).
    """

    def __init__(self, env):
        from robot_rl.references.lip import step_time  # robot_rl is imported after argument parsing

        self._step_time = step_time
        self.planner = env.reference.planner
        # a reset's first step starts on the episode's first control step (at t = step_dt), where
        # any later step starts at least T_init or fixed_step_time after it
        self._first_step_until = 1.5 * env.step_dt
        zero = lambda: torch.zeros((), device=env.device)  # noqa: E731
        self.T_sum, self.E_sum, self.steps, self.at_t_max, self.u_clipped, self.walking = (zero() for _ in range(6))
        self.stones, self.stone_steps = zero(), zero()
        # [N] each world's stance index when its current step began, and whether that step was
        # walked (a standing world's or a new episode's steps give no advance to count)
        self._index_at_start = torch.zeros(env.num_envs, dtype=torch.long, device=env.device)
        self._index_known = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)

    def law_time(self) -> torch.Tensor:
        """[N] [s] the LIP law's step time for each world's current step, from its start state."""
        pl, cfg = self.planner, self.planner.cfg
        return self._step_time(pl.x_start, pl.v_start * cfg.z0, cfg.eps * pl.l_des, pl.z_lip, cfg.g, cfg.t_min,
                         cfg.t_max, cfg.unreachable_step_time)

    def in_first_step(self) -> torch.Tensor:
        """[N] bool, worlds on their episode's first step (begun by the reset, not by a foot switch)."""
        return self.planner.t_step_start <= self._first_step_until

    def started(self) -> torch.Tensor:
        """[N] bool, worlds whose step started on this control step, not standing, not a reset's first."""
        pl = self.planner
        return pl.foot_switch & ~pl.standing & ~self.in_first_step()

    def observe(self) -> None:
        pl, cfg = self.planner, self.planner.cfg
        T, started = self.law_time(), self.started()
        self.T_sum += torch.where(started, T, torch.zeros_like(T)).sum()
        self.E_sum += torch.where(started, pl.energy_plus, torch.zeros_like(T)).sum()
        self.steps += started.sum()
        self.at_t_max += (started & (T >= cfg.t_max - 1e-6)).sum()
        self.u_clipped += (~pl.standing & (pl.u_des.abs() >= cfg.u_max - 1e-6)).sum()
        self.walking += (~pl.standing).sum()
        counted = started & self._index_known
        advance = pl.stance_index - self._index_at_start
        self.stones += torch.where(counted, advance, torch.zeros_like(advance)).sum()
        self.stone_steps += counted.sum()
        # a new step, or an episode's first (after a reset the old episode's index means nothing)
        begins = pl.foot_switch | self.in_first_step()
        self._index_at_start = torch.where(begins, pl.stance_index, self._index_at_start)
        self._index_known = torch.where(begins, ~pl.standing, self._index_known)

    def summary(self) -> str:
        steps = max(float(self.steps), 1.0)
        clipped = 100.0 * float(self.u_clipped) / max(float(self.walking), 1.0)
        return (f"LIP-law T {float(self.T_sum) / steps:.3f} s ({100.0 * float(self.at_t_max) / steps:.0f} % at "
                f"t_max, {int(self.steps)} steps)  E+ {float(self.E_sum) / steps:.2f} "
                f"(E* {self.planner.cfg.E_star:g})  u_des at clip {clipped:.0f} %  "
                f"stones a step {float(self.stones) / max(float(self.stone_steps), 1.0):.2f}")

    def zero_(self) -> None:
        for buf in (self.T_sum, self.E_sum, self.steps, self.at_t_max, self.u_clipped, self.walking, self.stones,
                    self.stone_steps):
            buf.zero_()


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
    per_window = every * env.step_dt * env.num_envs  # [world-s] of one window
    deepest = 0.0  # [m] over the current 2 s window
    capped, sampled = 0, 0  # world-steps whose last physics step used every solver iteration, of all
    earned = torch.zeros((), device=args.device)  # [reward] all worlds' step rewards in the window
    clf = _ClfCounter(env)
    law = _StepTimeLaw(env)
    earned_all, clf_all = 0.0, 0.0
    with torch.inference_mode():
        for k in range(1, round(args.seconds / env.step_dt) + 1):
            action = loaded.policy(obs)
            obs, reward, _, _ = vec.step(action + noise * torch.randn_like(action))
            earned += reward.sum()
            law.observe()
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
                      f"solver at cap {100.0 * capped / sampled:.0f} %  "
                      f"reward/s {float(earned) / per_window:.2f} (clf {float(clf.window) / per_window:.2f})  "
                      f"{law.summary()}", flush=True)
                earned_all, clf_all = earned_all + float(earned), clf_all + float(clf.window)
                deepest, capped, sampled = 0.0, 0, 0
                earned.zero_(), clf.window.zero_(), law.zero_()
    print(f"terminations over {args.seconds:g} s of {args.num_envs} worlds: "
          + (", ".join(f"{k} {v}" for k, v in ends.items() if v) or "none"))
    windows = round(args.seconds / env.step_dt) // every
    if windows:
        print(f"reward per second over {windows * every * env.step_dt:g} s: {earned_all / (windows * per_window):.3f} "
              f"(clf {clf_all / (windows * per_window):.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
