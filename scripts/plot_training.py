"""Training curves from a run's tensorboard events: a PNG and a CSV of the chosen scalars.

    python scripts/plot_training.py logs/G1-Stones-Teacher/<run> --out docs/figures/teacher.png \\
        --tags Train/mean_reward Train/mean_episode_length Episode_Reward/clf Episode/distance_m

A tag that names a series exactly selects that series alone (a tag rsl-rl-lib 6.x renamed, such as
``Train/mean_reward`` -> ``Training/mean_reward``, also selects it under the other name, so one tag
list serves runs of either version); otherwise it selects every series it is a substring of. With
none given a default set is plotted. ``--csv-all`` writes every scalar to the CSV. ``--smooth N``
draws each series as its mean over N logged iterations, episode means weighted by episodes, so the
dip after a resume (every world starting at once; few, early endings per iteration) does not show
as a fall of the policy.
``--label`` names the run and ``--also LABEL=RUN_DIR`` (repeatable) draws other runs' series of the
same tags into the same panels, e.g. an ablation's teacher against the proposed one; the CSV then
has one row per iteration and a ``<label>:<tag>`` column per run and series. ``--also LABEL=FILE.csv``
reads run LABEL's series back from such a CSV, or all of a one-run figure's CSV (tag,step,value), for a
run whose events are gone (e.g. its parts deleted).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from robot_rl.training.curves import load_curve_csv, load_scalars, resolve_tag, rolling_mean

DEFAULT_TAGS = ("Train/mean_reward", "Train/mean_episode_length", "Episode_Reward/clf", "Episode/distance_m",
                "Episode/success_rate", "Reference/V")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir")
    p.add_argument("--out", required=True, help="PNG path; a CSV of the same scalars is written beside it")
    p.add_argument("--tags", nargs="*", default=list(DEFAULT_TAGS))
    p.add_argument("--title", default="")
    p.add_argument("--csv-all", action="store_true", help="every scalar in the CSV, not only the plotted ones")
    p.add_argument("--smooth", type=int, default=1, metavar="N",
                   help="draw each series as its mean over N logged iterations, episode means weighted by "
                        "the episodes that ended in each (robot_rl.training.curves.rolling_mean); the CSV stays raw")
    p.add_argument("--label", default="", help="the run's name in the legend (with --also)")
    p.add_argument("--also", nargs="*", default=[], metavar="LABEL=RUN_DIR", help="other runs drawn in the same panels (RUN_DIR or a CSV this script wrote)")
    args = p.parse_args(argv)
    if args.smooth < 1:
        p.error(f"--smooth must be >= 1, got {args.smooth}")
    others = []
    for item in args.also:
        label, eq, run_dir = item.rpartition("=")  # the last "=": a label may hold one ("fixed T = 0.4")
        if not eq or not label or not run_dir:
            p.error(f"--also takes LABEL=RUN_DIR, got '{item}'")
        try:
            others.append((label, load_curve_csv(run_dir, label) if run_dir.endswith(".csv") else load_scalars(run_dir)))
        except (FileNotFoundError, ValueError) as e:
            p.error(str(e))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = load_scalars(args.run_dir)
    runs = [(args.label or Path(args.run_dir).name, series), *others]
    runs_by_label = dict(runs)
    if len(runs_by_label) < len(runs):
        p.error("every run needs its own label (--label for the first)")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    chosen = []
    for want in args.tags:
        # a full tag selects its series, under the name this run's rsl-rl version gave it
        # (resolve_tag); any other tag every series it is a substring of
        exact = resolve_tag(series, want)
        chosen += [exact] if exact else [t for t in sorted(series) if want in t]
    chosen = list(dict.fromkeys(chosen))
    if not chosen:
        print(f"none of {args.tags} found; available: {sorted(series)}", file=sys.stderr)
        return 1
    with open(out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.writer(f)
        if others:  # one row per iteration, one column per run and tag (a long table repeats both names)
            columns = [(label, tag) for label, run in runs
                       for tag in (sorted(run) if args.csv_all else [t for t in chosen if resolve_tag(run, t)])]
            at = {col: dict(runs_by_label[col[0]][resolve_tag(runs_by_label[col[0]], col[1])]) for col in columns}
            w.writerow(["step", *(f"{label}:{tag}" for label, tag in columns)])
            for step in sorted({s for col in columns for s in at[col]}):
                w.writerow([step, *(f"{at[col][step]:.6g}" if step in at[col] else "" for col in columns)])
        else:
            w.writerow(["tag", "step", "value"])
            for tag in sorted(series) if args.csv_all else chosen:
                w.writerows((tag, s, v) for s, v in series[tag])
    cols = min(3, len(chosen))
    rows = (len(chosen) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.0 * rows), squeeze=False)
    for ax, tag in zip(axes.flat, chosen):
        for i, (label, run) in enumerate(runs):
            key = resolve_tag(run, tag)
            points = [] if key is None else run[key] if args.smooth == 1 else rolling_mean(run, key, args.smooth)
            if points:
                steps, values = zip(*points)
                # the run the figure is about on top: the others are its background
                ax.plot(steps, values, lw=1.2, label=label if others else None, zorder=3 if i == 0 else 2)
        ax.set_title(tag if args.smooth == 1 else f"{tag} (mean of {args.smooth})", fontsize=9)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
        if others:
            ax.legend(fontsize=7)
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
