"""A run's training curves, read back from its tensorboard events.

One reader for the plotting script, the curriculum repair script and the pipeline's stage gate
(:func:`recent_mean`): rsl-rl's runners write every logged scalar there, one events file per
training session, so a run resumed over several sessions has several files.
"""

from __future__ import annotations

from pathlib import Path

COURSE_COMPLETED_TAG = "Episode_Termination/course_completed"
"""Share of the episodes ended in an iteration that ended by finishing their course (0..1)."""
EPISODE_COUNT_TAG = "Episode/count"
"""Number of episodes that ended in an iteration (logged with every episode mean)."""


def is_episode_mean(tag: str) -> bool:
    """Whether ``tag`` is a mean over the episodes that ended in an iteration (``Episode_*`` and
    ``Episode/*`` series, the count itself excepted), so that windows of it weigh by episodes."""
    return tag.startswith(("Episode_", "Episode/")) and tag != EPISODE_COUNT_TAG


def _episode_weights(series: dict[str, list[tuple[int, float]]], tag: str,
                     points: list[tuple[int, float]]) -> list[float] | None:
    """Each point's ``Episode/count`` when ``tag`` is an episode mean and every point has a count;
    None (weigh the points equally) otherwise."""
    if not is_episode_mean(tag):
        return None
    counts = dict(series.get(EPISODE_COUNT_TAG, []))
    if not points or not all(i in counts for i, _ in points):
        return None
    return [counts[i] for i, _ in points]


def window_mean(series: dict[str, list[tuple[int, float]]], tag: str, first: int, last: int) -> float | None:
    """Mean of ``series[tag]`` over its logged iterations ``first..last`` (inclusive); None if none.

    An episode mean (:func:`is_episode_mean`) is weighted by the episodes that ended in each
    iteration (``Episode/count``), giving the mean over every episode of the window. Unweighted, an
    iteration in which one episode ended counts as much as one in which 1600 did: after a resume
    every world starts together, the first endings are the early failures, and the unweighted
    course completion of the next few hundred iterations dips with no change in the policy (the
    thirty-sixth session's fixed-T teacher, resumed at 3438: 0.73 unweighted over 3400-3499, 0.985
    weighted). Without a count for every iteration of the window (runs logged before it existed)
    the mean is unweighted.
    """
    key = resolve_tag(series, tag)
    points = [(i, v) for i, v in series.get(key, []) if first <= i <= last] if key is not None else []
    if not points:
        return None
    weights = _episode_weights(series, tag, points)
    if weights is not None and sum(weights) > 0:
        return sum(w * v for w, (_, v) in zip(weights, points)) / sum(weights)
    return sum(v for _, v in points) / len(points)


def resolve_tag(series: dict, tag: str) -> str | None:
    """The key of ``series`` that holds ``tag``: ``tag`` itself, or, for a tag rsl-rl-lib 6.x renamed
    (``Train/mean_reward`` <-> ``Training/mean_reward``, ...; ``rsl_rl_version.TAG_RENAMES``), its
    name under the other major version, so that one tag list reads runs of either. None if absent."""
    from robot_rl.training.rsl_rl_version import TAG_RENAMES

    if tag in series:
        return tag
    partner = TAG_RENAMES.get(tag) or next((old for old, new in TAG_RENAMES.items() if new == tag), None)
    return partner if partner in series else None


def _session_order(path: Path) -> tuple[int, str]:
    # events.out.tfevents.<unix time>.<host>.<pid>.<n>: the writer's start time orders the sessions
    # (file times do not survive every copy)
    field = path.name.split(".")[3] if path.name.count(".") >= 3 else ""
    return (int(field) if field.isdigit() else 0, str(path))


def load_scalars(run_dir: str | Path) -> dict[str, list[tuple[int, float]]]:
    """Every scalar series under ``run_dir``: tag -> [(iteration, value)] sorted by iteration.

    A resumed session logs again from its checkpoint's iteration, so two sessions can hold the same
    iteration: the later session's value is kept (it is the one the run went on from).
    """
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    files = sorted(Path(run_dir).rglob("events.out.tfevents.*"), key=_session_order)
    if not files:
        raise FileNotFoundError(f"no tensorboard events file under {run_dir}")
    series: dict[str, dict[int, float]] = {}
    for f in files:
        acc = EventAccumulator(str(f), size_guidance={"scalars": 0})
        acc.Reload()
        for tag in acc.Tags()["scalars"]:
            series.setdefault(tag, {}).update((e.step, e.value) for e in acc.Scalars(tag))
    return {tag: sorted(values.items()) for tag, values in series.items()}


def load_curve_csv(path: str | Path, label: str) -> dict[str, list[tuple[int, float]]]:
    """One run's series from a CSV that ``scripts/plot_training.py`` wrote.

    A figure of several runs (``--also``) writes a wide CSV: a ``step`` column and one
    ``<label>:<tag>`` column per run and series; ``label`` picks the run. A figure of one run writes
    a long CSV (``tag,step,value``), which is that run whatever ``label`` is. Either way a figure can
    be redrawn against a run whose events are no longer at hand (its parts deleted). Returns
    tag -> [(iteration, value)] like :func:`load_scalars`; empty cells are skipped.
    """
    import csv

    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        if header == ["tag", "step", "value"]:  # one run's figure
            long: dict[str, list[tuple[int, float]]] = {}
            for row in reader:
                if row["value"] != "":
                    long.setdefault(row["tag"], []).append((int(row["step"]), float(row["value"])))
            return long
        if "step" not in header:
            raise ValueError(f"{path} has no 'step' column: not a CSV written by plot_training.py --also")
        prefix = f"{label}:"
        columns = {name: name[len(prefix):] for name in header if name.startswith(prefix)}
        if not columns:
            labels = sorted({name.rsplit(":", 1)[0] for name in header if ":" in name})
            raise ValueError(f"{path} has no columns of run '{label}'; its runs: {labels}")
        series: dict[str, list[tuple[int, float]]] = {tag: [] for tag in columns.values()}
        for row in reader:
            for name, tag in columns.items():
                if row[name] != "":
                    series[tag].append((int(row["step"]), float(row[name])))
    return series


def rolling_mean(series: dict[str, list[tuple[int, float]]], tag: str, window: int) -> list[tuple[int, float]]:
    """``series[tag]`` smoothed: at each logged iteration the mean over it and the ``window - 1``
    logged iterations before it, weighted as :func:`window_mean` weighs (an episode mean by
    ``Episode/count`` where every point has a count, else unweighted). ``[]`` if not logged."""
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    key = resolve_tag(series, tag)
    points = series.get(key, []) if key is not None else []
    weights = _episode_weights(series, tag, points) or [1.0] * len(points)
    out, sum_wv, sum_w = [], 0.0, 0.0
    for k, (i, v) in enumerate(points):
        sum_wv += weights[k] * v
        sum_w += weights[k]
        if k >= window:  # the point that left the window
            sum_wv -= weights[k - window] * points[k - window][1]
            sum_w -= weights[k - window]
        if sum_w > 0:
            out.append((i, sum_wv / sum_w))
    return out


def recent_mean(run_dir: str | Path, tag: str, window: int) -> float | None:
    """Mean of ``tag`` (or its renamed partner, :func:`resolve_tag`) over the last ``window`` logged
    iterations of the run, an episode mean weighted by episodes (:func:`window_mean`); None when
    never logged."""
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    try:
        series = load_scalars(run_dir)
    except FileNotFoundError:
        return None
    key = resolve_tag(series, tag)
    values = series[key] if key is not None else None
    if not values:
        return None
    last = values[-window:]
    return window_mean(series, tag, last[0][0], last[-1][0])
