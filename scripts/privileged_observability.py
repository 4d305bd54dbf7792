"""How much of a teacher's privileged inputs, and of its action, the student's observations give.

    python scripts/privileged_observability.py <teacher model_N.pt> [more] --num-envs 48 --seconds 30

The teacher's actor sees the student's observations (the ``policy`` group: proprioception and
height scan) plus two privileged terms: sin and cos of the planner's step phase ``s = t / T_s`` and
the two stone deltas (next minus current and after-next minus next foothold, xyz). Distillation
asks the student to produce the teacher's action without them. This rolls each checkpoint's mean
action in its own env and records, at every control step, the student's observation, the two
privileged terms and the action, then fits maps on half of the worlds and scores them on the other
half (held out, so a map that memorised trajectories does not score):

* the phase from the student's observation, by ridge regression (closed form, standardised inputs)
  and by an MLP of the student's hidden sizes: R^2 of sin and cos, and the phase error in cycles,
  ``|wrap(atan2 prediction - atan2 truth)| / 2 pi`` (0.25: a quarter step off), median and 90th
  percentile. Under the LIP law the step time follows from the state at the step's start; under a
  fixed step time (the fixed-T ablation) the step ends on a clock the state need not follow;
* the stone deltas from the student's observation (MLP; R^2, the mean over those of the six values
  that vary over the test samples);
* the action from the student's observation alone, with the phase, with the stone deltas, and with
  both (the teacher's own inputs, a ceiling): MLP R^2 (mean over the actions) and mean squared
  error, the quantity behaviour cloning minimises.

Kept are the samples of each world's second and later episodes, past their first ``--skip-s``
seconds (where ``T_init`` holds): every world starts its first episode at once, and under a fixed
step time all of them then share one phase at every instant, which any observation that drifts with
time would give away; their first episodes end at different times. The teacher's mean action on its
own courses is not the distillation's data (the student's rollouts on random levels), so the action
fits say what the inputs can explain, not what the distillation reached.
"""

from __future__ import annotations

import argparse
import math
import sys

import torch

SERIES = ("student", "phase", "stones", "action")
"""What ``record`` keeps per control step: the student's observation [D], the phase features [2],
the stone deltas [6] and the checkpoint's mean action [A]."""


def record(checkpoint: str, num_envs: int, seconds: float, skip_s: float, device: str, seed: int):
    """Roll ``checkpoint``'s mean action; returns ``{name: [T, N, ...]}`` for each of ``SERIES`` and
    ``keep`` ``[T, N]``, the samples of a world's second or later episode past ``skip_s`` into it."""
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
    rows = {name: [] for name in (*SERIES, "keep")}
    ended = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)  # the world's first episode is over
    with torch.inference_mode():
        for _ in range(round(seconds / env.step_dt)):
            # what the policy acts on, the privileged terms and the action of the same step
            action = loaded.policy(obs)
            rows["student"].append(obs["policy"].clone())
            rows["phase"].append(env.reference.phase_features().clone())
            rows["stones"].append(env.reference.stone_deltas().clone())
            rows["action"].append(action.clone())
            rows["keep"].append(ended & (env.episode_time_s >= skip_s))
            obs, _, done, _ = vec.step(action)
            ended |= done.bool()
    return {name: torch.stack(r).cpu() for name, r in rows.items()}


def split_by_world(data: dict[str, torch.Tensor]) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
    """The kept samples of the even worlds (fit) and of the odd ones (test), flat: ``{name: [S, ...]}``."""
    halves = []
    for worlds in (slice(0, None, 2), slice(1, None, 2)):
        m = data["keep"][:, worlds]
        halves.append({name: v[:, worlds][m] for name, v in data.items() if name != "keep"})
    return halves[0], halves[1]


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


def r2(pred: torch.Tensor, truth: torch.Tensor) -> torch.Tensor:
    """``[D]`` coefficient of determination of each column."""
    return 1.0 - ((pred - truth) ** 2).sum(0) / ((truth - truth.mean(0)) ** 2).sum(0).clamp(min=1e-12)


def r2_varying(pred: torch.Tensor, truth: torch.Tensor, min_var: float = 1e-6) -> tuple[float, int]:
    """Mean R^2 over the columns that vary over the test samples, and how many do: a column constant
    there (a stone delta's z on flat stones) has no variance to explain."""
    varies = truth.var(0) > min_var
    if not varies.any():
        return float("nan"), 0
    return float(r2(pred, truth)[varies].mean()), int(varies.sum())


def phase_scores(pred: torch.Tensor, truth: torch.Tensor) -> dict[str, float]:
    """R^2 of sin and cos and the phase error in cycles (median, 90th percentile)."""
    r = r2(pred, truth)
    angle = torch.atan2(pred[:, 0], pred[:, 1]) - torch.atan2(truth[:, 0], truth[:, 1])
    cycles = torch.remainder(angle + math.pi, 2 * math.pi).sub(math.pi).abs() / (2 * math.pi)
    return {"r2_sin": float(r[0]), "r2_cos": float(r[1]), "err_median": float(cycles.median()),
            "err_p90": float(torch.quantile(cycles, 0.9))}


ACTION_INPUTS = (("student", ("student",)), ("student+phase", ("student", "phase")),
                 ("student+stones", ("student", "stones")), ("teacher's", ("student", "phase", "stones")))
"""The inputs the action is fitted from: the student's alone, with each privileged term, with both."""


def report(label: str, fit: dict, test: dict, mlp_steps: int, seed: int, hidden=(512, 256, 128)) -> list[str]:
    """The printed lines of one checkpoint's fits (``hidden``: the MLPs' layer sizes)."""
    lines = []
    for name, pred in (("ridge", ridge(fit["student"], fit["phase"], test["student"])),
                       ("mlp", mlp(fit["student"], fit["phase"], test["student"], mlp_steps, seed, hidden))):
        s = phase_scores(pred, test["phase"])
        lines.append(f"{label}  phase from student, {name:5s}  R2 sin {s['r2_sin']:.3f} cos {s['r2_cos']:.3f}  "
                     f"phase error median {s['err_median']:.3f} p90 {s['err_p90']:.3f} cycles")
    stones = mlp(fit["student"], fit["stones"], test["student"], mlp_steps, seed, hidden)
    r, varying = r2_varying(stones, test["stones"])
    lines.append(f"{label}  stones from student, mlp  R2 {r:.3f} (the {varying} of {test['stones'].shape[1]} "
                 "values that vary)")
    for name, inputs in ACTION_INPUTS:
        x_fit = torch.cat([fit[term] for term in inputs], dim=1)
        x_test = torch.cat([test[term] for term in inputs], dim=1)
        pred = mlp(x_fit, fit["action"], x_test, mlp_steps, seed, hidden)
        mse = float(((pred - test["action"]) ** 2).mean())
        r, varying = r2_varying(pred, test["action"])
        lines.append(f"{label}  action from {name:14s} mlp  R2 {r:.3f} ({varying} actions)  MSE {mse:.4f}")
    lines.append(f"{label}  ({len(fit['student'])} fit / {len(test['student'])} test samples)")
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoints", nargs="+", help="[label=]model_N.pt of runs with a planner and a 'policy' group")
    p.add_argument("--num-envs", type=int, default=48)
    p.add_argument("--seconds", type=float, default=30.0)
    p.add_argument("--skip-s", type=float, default=1.0, help="seconds after a reset left out")
    p.add_argument("--mlp-steps", type=int, default=2000)
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    if args.num_envs < 2:
        raise SystemExit("--num-envs must be at least 2: half the worlds fit, the other half test")
    for item in args.checkpoints:
        label, _, path = item.rpartition("=")
        fit, test = split_by_world(record(path, args.num_envs, args.seconds, args.skip_s, args.device, args.seed))
        if len(fit["student"]) < 10 or len(test["student"]) < 10:
            raise SystemExit(f"{path}: too few samples from second episodes ({len(fit['student'])} fit / "
                             f"{len(test['student'])} test); roll longer (--seconds) or with more worlds")
        for line in report(label or path, fit, test, args.mlp_steps, args.seed):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
