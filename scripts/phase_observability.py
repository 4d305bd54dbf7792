"""How well the student's observations determine the planner's step phase along a teacher's gait.

    python scripts/phase_observability.py <teacher model_N.pt> [more checkpoints] --num-envs 64 --seconds 10

The teacher sees sin and cos of the step phase ``s = t / T_s`` (privileged); the student (the
``policy`` group: proprioception and height scan) does not, and must read it from the body's state.
Under the LIP law the step time follows from the state at the step's start, so the state along a
step carries its phase; under a fixed step time (the fixed-T ablation) the step ends on a clock the
state need not follow. This rolls each checkpoint's mean action in its own env, records the
student's observation and the phase features at every control step, and fits two maps from the one to the
other on half of the worlds. Kept are the samples of each world's second and later episodes, past
their first ``--skip-s`` seconds (where ``T_init`` holds): every world starts its first episode at
once, and under a fixed step time all of them then share one phase at every instant, which any
observation that drifts with time would give away; their first episodes end at different times.
The maps: ridge regression (closed form, standardised inputs) and an MLP of the
student's shape trained for ``--mlp-steps`` Adam steps. Printed for the other half of the worlds
(held out, so a map that memorised trajectories does not score): R^2 of sin and cos, and the phase
error in cycles, ``|wrap(atan2 prediction - atan2 truth)| / 2 pi`` (0.25 is a quarter step off;
guessing scores ~0.25 on average), its median and 90th percentile.
"""

from __future__ import annotations

import argparse
import math
import sys

import torch


def record(checkpoint: str, num_envs: int, seconds: float, skip_s: float, device: str, seed: int):
    """Roll ``checkpoint``'s mean action; returns the student's observations ``[T, N, D]``, the phase
    features ``[T, N, 2]`` and a mask ``[T, N]`` of the samples kept (a world's second or later
    episode, past ``skip_s`` into it)."""
    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
    from robot_rl.envs.vecenv import RslRlVecEnv
    from robot_rl.tools.loading import load_policy

    torch.manual_seed(seed)
    loaded = load_policy(checkpoint, device, overrides=[f"env.num_envs={num_envs}", "env.compile_reference=false"])
    env = ManagerBasedRLEnv(loaded.run_cfg.env, device=device)
    if env.reference is None:
        raise SystemExit(f"{checkpoint}: its task has no planner, so no step phase")
    vec = RslRlVecEnv(env)
    obs = vec.get_observations()
    if "policy" not in obs.keys():
        raise SystemExit(f"{checkpoint}: its env has no 'policy' (student) observation group")
    xs, ys, keep = [], [], []
    ended = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)  # the world's first episode is over
    with torch.inference_mode():
        for _ in range(round(seconds / env.step_dt)):
            # the observation the policy acts on and the phase of the same step, before it moves on
            xs.append(obs["policy"].clone())
            ys.append(env.reference.phase_features().clone())
            keep.append(ended & (env.episode_time_s >= skip_s))
            obs, _, done, _ = vec.step(loaded.policy(obs))
            ended |= done.bool()
    return torch.stack(xs), torch.stack(ys), torch.stack(keep)


def split_by_world(x: torch.Tensor, y: torch.Tensor, keep: torch.Tensor):
    """Fit on the even worlds, test on the odd ones: ``(x_fit, y_fit, x_test, y_test)``, samples flat."""
    parts = []
    for worlds in (slice(0, None, 2), slice(1, None, 2)):
        m = keep[:, worlds]
        parts += [x[:, worlds][m], y[:, worlds][m]]
    return tuple(parts)


def standardiser(x_fit: torch.Tensor, min_std: float = 1e-4):
    """``x -> (x - mean) / std`` with the fit samples' statistics; an input (near) constant over them
    (a height-scan ray over level-0 flat ground) maps to 0, so a test sample where it varies cannot
    blow up to ``offset / 1e-6``."""
    mean, std = x_fit.mean(0), x_fit.std(0)
    varies = std > min_std
    std = torch.where(varies, std, torch.ones_like(std))
    return lambda x: torch.where(varies, (x - mean) / std, torch.zeros_like(x))


def ridge(x_fit, y_fit, x_test, l2: float = 1e-3) -> torch.Tensor:
    """Least squares from standardised inputs with an intercept and an ``l2`` penalty; predicts ``x_test``."""
    standardise = standardiser(x_fit)

    def design(x):
        return torch.cat((torch.ones(len(x), 1, dtype=x.dtype), standardise(x)), dim=1)

    a = design(x_fit).double()
    w = torch.linalg.solve(a.T @ a + l2 * len(a) * torch.eye(a.shape[1], dtype=a.dtype), a.T @ y_fit.double())
    return (design(x_test).double() @ w).to(x_test.dtype)


def mlp(x_fit, y_fit, x_test, steps: int, seed: int, hidden=(512, 256, 128)) -> torch.Tensor:
    """An MLP of the student's hidden sizes (ELU) fitted by Adam on minibatches; predicts ``x_test``."""
    torch.manual_seed(seed)
    standardise = standardiser(x_fit)
    layers, width = [], x_fit.shape[1]
    for h in hidden:
        layers += [torch.nn.Linear(width, h), torch.nn.ELU()]
        width = h
    net = torch.nn.Sequential(*layers, torch.nn.Linear(width, y_fit.shape[1]))
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    xf = standardise(x_fit)
    for _ in range(steps):
        idx = torch.randint(len(xf), (min(1024, len(xf)),))
        loss = torch.nn.functional.mse_loss(net(xf[idx]), y_fit[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        return net(standardise(x_test))


def scores(pred: torch.Tensor, truth: torch.Tensor) -> dict[str, float]:
    """R^2 of sin and cos and the phase error in cycles (median, 90th percentile)."""
    r2 = 1.0 - ((pred - truth) ** 2).sum(0) / ((truth - truth.mean(0)) ** 2).sum(0).clamp(min=1e-12)
    angle = torch.atan2(pred[:, 0], pred[:, 1]) - torch.atan2(truth[:, 0], truth[:, 1])
    cycles = torch.remainder(angle + math.pi, 2 * math.pi).sub(math.pi).abs() / (2 * math.pi)
    return {"r2_sin": float(r2[0]), "r2_cos": float(r2[1]), "err_median": float(cycles.median()),
            "err_p90": float(torch.quantile(cycles, 0.9))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoints", nargs="+", help="[label=]model_N.pt of runs with a planner and a 'policy' group")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--skip-s", type=float, default=1.0, help="seconds after a reset left out")
    p.add_argument("--mlp-steps", type=int, default=2000)
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    if args.num_envs < 2:
        raise SystemExit("--num-envs must be at least 2: half the worlds fit, the other half test")
    for item in args.checkpoints:
        label, _, path = item.rpartition("=")
        x, y, keep = record(path, args.num_envs, args.seconds, args.skip_s, args.device, args.seed)
        x_fit, y_fit, x_test, y_test = split_by_world(x.cpu(), y.cpu(), keep.cpu())
        if len(x_fit) < 10 or len(x_test) < 10:
            raise SystemExit(f"{path}: too few samples from second episodes ({len(x_fit)} fit / {len(x_test)} "
                             "test); roll longer (--seconds) or with more worlds")
        for name, pred in (("ridge", ridge(x_fit, y_fit, x_test)),
                           ("mlp", mlp(x_fit, y_fit, x_test, args.mlp_steps, args.seed))):
            s = scores(pred, y_test)
            print(f"{label or path}  {name:5s}  R2 sin {s['r2_sin']:.3f} cos {s['r2_cos']:.3f}  phase error "
                  f"median {s['err_median']:.3f} p90 {s['err_p90']:.3f} cycles  "
                  f"({len(x_fit)} fit / {len(x_test)} test samples)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
