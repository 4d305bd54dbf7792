"""Gait statistics from sole contacts: touchdowns, step times and lengths, left/right asymmetry.

The paper reports that its end-to-end baseline "converges to an asymmetric period-2 gait": one
foot's steps long (or slow), the other's short. These functions measure that from a rollout's
per-step sole contacts and midsole positions, for any policy (no planner needed):

* a **touchdown** of a foot is the first step of a contact after at least ``min_air_steps``
  control steps without one (contact chatter inside a stance does not count);
* a **step** is a touchdown that follows a touchdown of the other foot; its **time** is the time
  between the two [s], its **length** the x distance from the other foot's touchdown spot [m];
  two touchdowns of the same foot in a row count as a ``repeat`` (a shuffle or a hop);
* a world's **asymmetry** of a quantity is ``|mean over left landings - mean over right landings|``
  over the mean of the two: 0 for a symmetric gait, 0.4 for steps alternating 0.6 / 0.4 m.

Everything is per world over its valid steps (``valid`` [T, N]: before the world's first
termination, after a settling time), on the CPU; the rollout itself is ``scripts/gait_stats.py``.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass

import numpy as np


def touchdowns(contact: np.ndarray, min_air_steps: int = 5) -> np.ndarray:
    """Touchdown events ``[T, N, 2]`` bool from sole contacts ``[T, N, 2]`` bool (left, right).

    A foot that is in contact at ``t = 0`` has not touched down then (its stance began before
    the record). ``min_air_steps`` >= 1 control steps off the ground must precede a touchdown.
    """
    if contact.ndim != 3 or contact.shape[2] != 2:
        raise ValueError(f"contact must be [T, N, 2] (left, right soles), got shape {contact.shape}")
    if min_air_steps < 1:
        raise ValueError(f"min_air_steps must be >= 1, got {min_air_steps}")
    contact = contact.astype(bool)
    events = np.zeros_like(contact)
    air = np.zeros(contact.shape[1:], dtype=np.int64)  # steps off the ground so far, per foot
    for t in range(contact.shape[0]):
        c = contact[t]
        if t > 0:
            events[t] = c & (air >= min_air_steps)
        air = np.where(c, 0, air + 1)
    return events


@dataclass
class WorldGait:
    """One world's steps (``nan`` where it has none of a kind)."""

    steps: int
    """Steps counted (alternating touchdowns)."""
    repeats: int
    """Touchdowns of the foot that landed last (no step of the other foot between)."""
    step_time_left_s: float
    """Mean time of the steps that land on the left foot [s]."""
    step_time_right_s: float
    """Mean time of the steps that land on the right foot [s]."""
    step_length_left_m: float
    """Mean x advance of the left foot's landing over the right foot's last touchdown spot [m]."""
    step_length_right_m: float
    """The same for the right foot [m]."""

    @property
    def time_asymmetry(self) -> float:
        return _asymmetry(self.step_time_left_s, self.step_time_right_s)

    @property
    def length_asymmetry(self) -> float:
        return _asymmetry(self.step_length_left_m, self.step_length_right_m)


def _asymmetry(left: float, right: float) -> float:
    mean = 0.5 * (left + right)
    if not np.isfinite(mean) or mean <= 0:
        return float("nan")
    return abs(left - right) / mean


def world_gaits(events: np.ndarray, foot_x: np.ndarray, valid: np.ndarray, dt: float) -> list[WorldGait]:
    """Per-world steps from touchdowns ``[T, N, 2]``, midsole x ``[T, N, 2]`` [m] and ``valid`` ``[T, N]``.

    Only touchdowns at valid steps count; the first valid touchdown starts the sequence.
    Simultaneous touchdowns of both feet (a landing from a hop) count as a repeat of neither:
    the sequence restarts there.
    """
    if events.shape != foot_x.shape or events.shape[:2] != valid.shape:
        raise ValueError(f"shapes differ: events {events.shape}, foot_x {foot_x.shape}, valid {valid.shape}")
    out = []
    for w in range(events.shape[1]):
        times = {0: [], 1: []}
        lengths = {0: [], 1: []}
        repeats = 0
        last = None  # (foot, t, x) of the last touchdown
        for t in np.nonzero(events[:, w].any(axis=1) & valid[:, w])[0]:
            feet = np.nonzero(events[t, w])[0]
            if len(feet) == 2:
                last = None
                continue
            f = int(feet[0])
            x = float(foot_x[t, w, f])
            if last is not None:
                if last[0] == f:
                    repeats += 1
                else:
                    times[f].append((t - last[1]) * dt)
                    lengths[f].append(x - last[2])
            last = (f, t, x)
        out.append(WorldGait(
            steps=len(times[0]) + len(times[1]), repeats=repeats,
            step_time_left_s=_mean(times[0]), step_time_right_s=_mean(times[1]),
            step_length_left_m=_mean(lengths[0]), step_length_right_m=_mean(lengths[1])))
    return out


def _mean(v: list[float]) -> float:
    return float(np.mean(v)) if v else float("nan")


@dataclass
class GaitSummary:
    """Over the worlds with at least ``min_steps`` steps."""

    worlds: int
    """Worlds summarised."""
    steps: int
    """Steps in all of them."""
    repeats_per_100_steps: float
    """Same-foot touchdowns per 100 steps."""
    step_time_s: float
    """Mean step time [s]."""
    step_length_m: float
    """Mean step length [m]."""
    time_asymmetry_median: float
    """Median over worlds of the step-time asymmetry (0 symmetric)."""
    length_asymmetry_median: float
    """Median over worlds of the step-length asymmetry (0 symmetric)."""
    length_asymmetry_p90: float
    """Its 90th percentile over worlds."""
    asymmetric_worlds: float
    """Fraction of worlds whose step-length asymmetry exceeds ``asymmetric_above``."""
    asymmetric_above: float
    """The threshold of ``asymmetric_worlds``."""

    def as_dict(self) -> dict:
        return asdict(self)


def summarise(gaits: list[WorldGait], min_steps: int = 6, asymmetric_above: float = 0.2) -> GaitSummary:
    """Pool the worlds' gaits (those with ``min_steps`` or more steps)."""
    used = [g for g in gaits if g.steps >= min_steps
            and np.isfinite(g.step_length_left_m) and np.isfinite(g.step_length_right_m)]
    if not used:
        nan = float("nan")
        return GaitSummary(0, 0, nan, nan, nan, nan, nan, nan, nan, asymmetric_above)
    steps = sum(g.steps for g in used)
    la = np.array([g.length_asymmetry for g in used])
    ta = np.array([g.time_asymmetry for g in used])
    w_time = [0.5 * (g.step_time_left_s + g.step_time_right_s) for g in used]
    w_len = [0.5 * (g.step_length_left_m + g.step_length_right_m) for g in used]
    return GaitSummary(
        worlds=len(used), steps=steps, repeats_per_100_steps=100.0 * sum(g.repeats for g in used) / steps,
        step_time_s=float(np.mean(w_time)), step_length_m=float(np.mean(w_len)),
        time_asymmetry_median=float(np.nanmedian(ta)), length_asymmetry_median=float(np.nanmedian(la)),
        length_asymmetry_p90=float(np.nanpercentile(la, 90)),
        asymmetric_worlds=float(np.mean(la > asymmetric_above)), asymmetric_above=asymmetric_above)


def add_rollout_arguments(p: argparse.ArgumentParser, terrain: str, seconds: float, policies_help: str) -> None:
    """The command-line arguments the touchdown-reading scripts share (``scripts/gait_stats.py``,
    ``scripts/touchdown_momentum.py``): the policies, one evaluation course type and difficulty, the
    rollout's worlds and length, the settling time and the air time before a touchdown counts."""
    p.add_argument("policies", nargs="+", metavar="[LABEL=]CHECKPOINT", help=policies_help)
    p.add_argument("--terrain", default=terrain, help="flat, height, up_stairs, down_stairs, flat_ground")
    p.add_argument("--difficulty", type=float, default=1.0)
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--seconds", type=float, default=seconds, help="rollout length (each world stops at its first ending)")
    p.add_argument("--settle-s", type=float, default=1.0, help="touchdowns before this are not counted [s]")
    p.add_argument("--min-air-s", type=float, default=0.1, help="off the ground this long before a touchdown counts [s]")
    p.add_argument("--device", default="cpu")


def parse_rollout_arguments(p: argparse.ArgumentParser, argv) -> tuple[argparse.Namespace, list[tuple[str, str]]]:
    """Parse ``argv`` with a parser made by :func:`add_rollout_arguments`; also the policies as
    ``[(label, path)]``, checked to exist (``loading.existing_checkpoints``; a bad one exits with
    the parser's usage error before any env is built)."""
    from robot_rl.config import ConfigError
    from robot_rl.tools.loading import existing_checkpoints

    a = p.parse_args(argv)
    try:
        return a, existing_checkpoints(a.policies)  # a bare path is labelled by its run folder
    except ConfigError as e:
        p.error(str(e))
