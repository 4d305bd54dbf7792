"""Give a checkpoint written before checkpoints kept the env state the terrain levels its run had.

    python scripts/restore_curriculum_levels.py <run>/model_<it>.pt [--num-envs 4096]

Checkpoints now keep the terrain curriculum's per-world levels (``infos["env_state"]``), and a
resume continues from them; an older checkpoint makes a resume start every world at the initial
level again (the eighth session's finetune spent ~120 iterations re-climbing). The run's
tensorboard events hold the fraction of worlds at each level at every iteration
(``Terrain/level_frac_<l>``): this writes that distribution, at the checkpoint's iteration, into the
checkpoint as per-world levels (worlds are exchangeable, so the distribution is the state that
matters; streaks start at zero). The checkpoint is rewritten atomically; one that already has an
env state is left alone unless ``--force``.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import torch

from robot_rl.training.checkpoints import atomic_torch_save, checkpoint_iteration
from robot_rl.training.curves import load_scalars
from robot_rl.training.runners import ENV_STATE_KEY

log = logging.getLogger("restore_curriculum_levels")


def _level_fractions_at(run_dir: Path, iteration: int) -> list[float]:
    """``Terrain/level_frac_<l>`` at ``iteration`` from the run's events files (a resumed run that
    logged an iteration twice: the later session's value)."""
    found: dict[int, float] = {}
    for tag, values in load_scalars(run_dir).items():
        if tag.startswith("Terrain/level_frac_"):
            at = dict(values)
            if iteration in at:
                found[int(tag.rsplit("_", 1)[1])] = at[iteration]
    if not found:
        raise SystemExit(f"no Terrain/level_frac_* at iteration {iteration} (the checkpoint's) in the events "
                         f"under {run_dir}")
    return [found.get(level, 0.0) for level in range(max(found) + 1)]


def levels_from_fractions(fractions: list[float], num_envs: int, seed: int = 0) -> torch.Tensor:
    """[num_envs] levels whose histogram is ``fractions`` [num_levels] (largest-remainder rounding),
    in a seeded random order."""
    frac = torch.tensor(fractions, dtype=torch.float64).clamp_min(0)
    if float(frac.sum()) <= 0:
        raise ValueError("the logged level fractions are all zero")
    exact = frac / frac.sum() * num_envs
    counts = exact.floor().long()
    short = num_envs - int(counts.sum())
    counts[torch.argsort(exact - counts, descending=True)[:short]] += 1
    levels = torch.repeat_interleave(torch.arange(len(fractions)), counts)
    return levels[torch.randperm(num_envs, generator=torch.Generator().manual_seed(seed))]


def restore(checkpoint: Path, num_envs: int, force: bool = False) -> torch.Tensor:
    """Write the logged levels at the checkpoint's iteration into ``checkpoint``; returns them."""
    ckpt = torch.load(checkpoint, map_location="cpu", weights_only=False)
    infos = ckpt.get("infos") or {}
    if ENV_STATE_KEY in infos and not force:
        raise SystemExit(f"{checkpoint} already keeps an env state; --force replaces it")
    it = checkpoint_iteration(checkpoint)
    fractions = _level_fractions_at(checkpoint.parent, it)
    levels = levels_from_fractions(fractions, num_envs)
    ckpt["infos"] = {**infos, ENV_STATE_KEY: {"terrain_curriculum": {
        "levels": levels, "streak": torch.zeros(num_envs, dtype=torch.long)}}}
    atomic_torch_save(ckpt, checkpoint)
    log.info("%s: levels at iteration %d from the logged fractions %s (mean %.2f)", checkpoint, it,
             [round(f, 4) for f in fractions], float(levels.float().mean()))
    return levels


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", type=Path)
    p.add_argument("--num-envs", type=int, default=4096, help="worlds of the run that resumes it")
    p.add_argument("--force", action="store_true", help="replace an env state the checkpoint has")
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    restore(args.checkpoint, args.num_envs, args.force)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
