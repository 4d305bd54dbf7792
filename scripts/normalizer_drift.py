"""What a PPO finetune's normaliser updates do to a distilled student, without training it.

    python scripts/normalizer_drift.py <distill run>/model_561.pt --iterations 100 --out /tmp/drift
    python scripts/rollout_diagnostics.py /tmp/drift/model_561.pt --noise 0 env.levels.mode=fixed

The student's input statistics (rsl-rl's ``EmpiricalNormalization``) are blended with those of its
own rollouts (``--seconds`` of ``--num-envs`` worlds, actions sampled with ``--action-std``, the
finetune's exploration), weighted as ``--iterations`` PPO iterations of ``--samples-per-iteration``
samples would weigh them (4096 worlds x 24 steps by default). The weights are untouched: the
written checkpoint differs from the input only in the normaliser, so any change in how it walks
is the normaliser's doing (``PolicyCfg.freeze_normalizer`` is the fix; docs/training.md).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import torch


def blend(mean0, var0, n0: float, mean1, var1, n1: float):
    """Mean and (population) variance of two sample sets from their own moments and sizes."""
    n = n0 + n1
    mean = (n0 * mean0 + n1 * mean1) / n
    var = (n0 * (var0 + (mean0 - mean) ** 2) + n1 * (var1 + (mean1 - mean) ** 2)) / n
    return mean, var, n


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", help="a distillation model_<it>.pt (its folder's config.yaml is used)")
    p.add_argument("--iterations", type=float, default=100)
    p.add_argument("--samples-per-iteration", type=float, default=4096 * 24)
    p.add_argument("--num-envs", type=int, default=32)
    p.add_argument("--seconds", type=float, default=6.0)
    p.add_argument("--action-std", type=float, default=0.475, help="the finetune's initial action std")
    p.add_argument("--out", required=True, help="folder for the checkpoint with the blended statistics")
    args = p.parse_args(argv)

    from robot_rl.envs.manager_based_env import ManagerBasedRLEnv
    from robot_rl.envs.vecenv import RslRlVecEnv
    from robot_rl.tools.loading import load_policy

    src = Path(args.checkpoint)
    loaded = load_policy(str(src), "cpu")
    cfg = loaded.run_cfg.env
    cfg.num_envs, cfg.levels.mode, cfg.levels.fixed_level = args.num_envs, "fixed", 0
    venv = RslRlVecEnv(ManagerBasedRLEnv(cfg, device="cpu"))
    obs, seen = venv.get_observations(), []
    with torch.inference_mode():
        for _ in range(int(args.seconds / venv.env.step_dt)):
            action = loaded.policy(obs)
            obs, _, _, _ = venv.step(action + args.action_std * torch.randn_like(action))
            seen.append(obs["policy"].clone())
    x = torch.cat(seen)

    ckpt = torch.load(src, weights_only=False, map_location="cpu")
    state = ckpt.get("student_state_dict") or ckpt.get("actor_state_dict")
    if state is None or "obs_normalizer._mean" not in state:
        raise SystemExit(f"{src}: no student/actor with an observation normaliser")
    mean0, var0 = state["obs_normalizer._mean"][0], state["obs_normalizer._var"][0]
    mean, var, n = blend(mean0, var0, float(state["obs_normalizer.count"]),
                         x.mean(0), x.var(0, unbiased=False), args.iterations * args.samples_per_iteration)
    ratio = (var0.sqrt() + 1e-2) / (var.sqrt() + 1e-2)
    print(f"input scale change per dimension (old std / new std): median {ratio.median():.2f}, "
          f"max {ratio.max():.1f} (dimension {int(ratio.argmax())})")
    state["obs_normalizer._mean"][0], state["obs_normalizer._var"][0] = mean, var
    state["obs_normalizer._std"][0] = var.sqrt()
    state["obs_normalizer.count"].fill_(n)
    out = Path(args.out)
    shutil.rmtree(out, ignore_errors=True)
    shutil.copytree(src.parent, out, ignore=shutil.ignore_patterns("*.pt", "events*"))
    torch.save(ckpt, out / src.name)
    print(out / src.name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
