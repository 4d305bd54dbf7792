"""A run's training curves as a markdown table of window means, one row per window of iterations.

    python scripts/curve_windows.py logs/G1-Stones-Teacher/<run> --window 100 \\
        --tags Episode_Termination/course_completed Episode_Termination/stalled Policy/mean_std

Episode means (``Episode_*``, ``Episode/*``) are weighted by the episodes that ended in each
iteration (``Episode/count``), so each cell is the mean over every episode of the window; the
other series (losses, ``Policy/mean_std``, rsl-rl's rolling ``Train/mean_reward``) are plain means
over the window's iterations (``robot_rl.training.curves.window_mean``). Why the weighting matters:
after a resume every world starts its episode at once, and for a few hundred iterations most
iterations see one or two early endings; unweighted, a teacher finishing 98 % of its courses reads
0.73 there. ``--from``/``--to`` limit the iterations, ``--rows`` keeps only windows starting at the
given iterations.
"""

from __future__ import annotations

import argparse
import sys

from robot_rl.training.curves import load_scalars, resolve_tag, window_mean

DEFAULT_TAGS = ("Episode_Termination/course_completed", "Episode_Termination/stalled", "Policy/mean_std",
                "Episode/distance_m", "Train/mean_reward", "Episode/count")


def window_rows(series: dict, tags: list[str], window: int, first: int, last: int) -> list[tuple[int, int, list]]:
    """``[(start, end, [mean per tag or None])]`` for consecutive windows of ``window`` iterations
    from ``first`` to ``last`` (inclusive; the last window may be shorter). Windows with no value of
    any tag are left out."""
    rows = []
    for start in range(first, last + 1, window):
        end = min(start + window - 1, last)
        means = [window_mean(series, tag, start, end) for tag in tags]
        if any(m is not None for m in means):
            rows.append((start, end, means))
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", help="a run folder with tensorboard events (its sessions' files are merged)")
    p.add_argument("--tags", nargs="+", default=list(DEFAULT_TAGS))
    p.add_argument("--window", type=int, default=100, help="iterations per row")
    p.add_argument("--from", dest="first", type=int, default=None, help="first iteration (default: the run's first)")
    p.add_argument("--to", dest="last", type=int, default=None, help="last iteration (default: the run's last)")
    p.add_argument("--rows", type=int, nargs="*", default=None, metavar="START",
                   help="print only the windows starting at these iterations")
    args = p.parse_args(argv)
    if args.window < 1:
        p.error(f"--window must be >= 1, got {args.window}")
    try:
        series = load_scalars(args.run_dir)
    except FileNotFoundError as e:
        p.error(str(e))
    missing = [t for t in args.tags if resolve_tag(series, t) is None]
    if missing:
        p.error(f"no series {missing} in {args.run_dir}; available: {sorted(series)}")
    logged = sorted({i for t in args.tags for i, _ in series[resolve_tag(series, t)]})
    first = logged[0] if args.first is None else args.first
    last = logged[-1] if args.last is None else args.last
    rows = window_rows(series, args.tags, args.window, first, last)
    if args.rows is not None:
        wanted = set(args.rows)
        rows = [r for r in rows if r[0] in wanted]
        absent = sorted(wanted - {r[0] for r in rows})
        if absent:
            print(f"no window starts at {absent} (windows start at {first} + k * {args.window})", file=sys.stderr)
    print("| iterations | " + " | ".join(args.tags) + " |")
    print("| --- | " + " | ".join("---:" for _ in args.tags) + " |")
    for start, end, means in rows:
        cells = ["" if m is None else f"{m:.3f}" if abs(m) < 10 else f"{m:.0f}" for m in means]
        print(f"| {start}-{end} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
