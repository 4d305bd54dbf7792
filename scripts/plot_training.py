"""Training curves from a run's tensorboard events: a PNG and a CSV of the chosen scalars.

    python scripts/plot_training.py logs/G1-Stones-Teacher/<run> --out docs/figures/teacher.png \\
        --tags Train/mean_reward Train/mean_episode_length Episode_Reward/clf Episode/distance_m

A tag that names a series exactly selects that series alone; otherwise it selects every series it is
a substring of. With none given a default set is plotted. ``--csv-all`` writes every scalar to the CSV.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

DEFAULT_TAGS = ("Train/mean_reward", "Train/mean_episode_length", "Episode_Reward/clf", "Episode/distance_m",
                "Episode/success_rate", "Reference/V")


def load_scalars(run_dir: str | Path) -> dict[str, list[tuple[int, float]]]:
    """All scalar series of the events files under ``run_dir``: tag -> [(step, value)]."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    files = sorted(Path(run_dir).rglob("events.out.tfevents.*"))
    if not files:
        raise FileNotFoundError(f"no tensorboard events file under {run_dir}")
    series: dict[str, list[tuple[int, float]]] = {}
    for f in files:
        acc = EventAccumulator(str(f), size_guidance={"scalars": 0})
        acc.Reload()
        for tag in acc.Tags()["scalars"]:
            series.setdefault(tag, []).extend((e.step, e.value) for e in acc.Scalars(tag))
    return {k: sorted(v) for k, v in series.items()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir")
    p.add_argument("--out", required=True, help="PNG path; a CSV of the same scalars is written beside it")
    p.add_argument("--tags", nargs="*", default=list(DEFAULT_TAGS))
    p.add_argument("--title", default="")
    p.add_argument("--csv-all", action="store_true", help="every scalar in the CSV, not only the plotted ones")
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = load_scalars(args.run_dir)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    chosen = [t for want in args.tags for t in ([want] if want in series else sorted(series)) if want in t]
    chosen = list(dict.fromkeys(chosen))
    if not chosen:
        print(f"none of {args.tags} found; available: {sorted(series)}", file=sys.stderr)
        return 1
    with open(out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["tag", "step", "value"])
        for tag in sorted(series) if args.csv_all else chosen:
            w.writerows((tag, s, v) for s, v in series[tag])
    cols = min(3, len(chosen))
    rows = (len(chosen) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax, tag in zip(axes.flat, chosen):
        steps, values = zip(*series[tag])
        ax.plot(steps, values, lw=1.2)
        ax.set_title(tag, fontsize=9)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(chosen):]:
        ax.axis("off")
    if args.title:
        fig.suptitle(args.title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out} and {out.with_suffix('.csv')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
