"""A pipeline stage's session records (``pipeline.json``, ``stages.<stage>.sessions``) and their sum.

Each invocation that trains a stage appends one record: ``started`` (local time), ``wall_s``,
``iterations`` ([first, reached)), ``num_envs``, ``device`` (the card or ``cpu``) and ``commit``.
Iterations that a run folder holds but no record covers (an invocation killed before it could
record) get an ``unrecorded`` record with only their range. A pipeline forked from another's teacher
checkpoint (``robot_rl.training.fork``) starts its teacher's list with the parent's records up to
the checkpoint, each marked ``inherited_from`` (the parent's folder name). Kept free of torch so
that the table tools read manifests without importing the trainer.
"""

from __future__ import annotations

UNRECORDED_NOTE = "trained by an invocation that ended without recording (killed?): card, commit and wall time unknown"


def unrecorded_session(first: int, reached: int) -> dict:
    """The record of iterations ``first`` to ``reached - 1``, trained by an invocation that left no record."""
    return {"iterations": [first, reached], "unrecorded": UNRECORDED_NOTE}


def summarize(entry: dict) -> dict:
    """What a stage's sessions add up to: ``cards`` and ``commits`` (distinct, in order),
    ``dates`` (sorted ``YYYY-MM-DD``), ``wall_s`` (the recorded sessions' sum [s]) and
    ``unrecorded_iterations`` (iterations of unrecorded sessions, whose time ``wall_s`` lacks) and
    ``inherited`` (parent pipeline -> iterations trained there, for a fork; empty otherwise)."""
    sessions = entry.get("sessions") or []
    recorded = [s for s in sessions if "unrecorded" not in s]
    return {
        "cards": list(dict.fromkeys(str(s.get("device", "?")) for s in recorded)),
        "commits": list(dict.fromkeys(str(s.get("commit", "?")) for s in recorded)),
        "dates": sorted({str(s["started"])[:10] for s in recorded if s.get("started")}),
        "wall_s": sum(float(s.get("wall_s", 0.0)) for s in recorded),
        "num_envs": list(dict.fromkeys(str(s.get("num_envs", "?")) for s in recorded)),
        "unrecorded_iterations": sum(s["iterations"][1] - s["iterations"][0] for s in sessions if "unrecorded" in s),
        "inherited": _inherited(sessions),
    }


def _inherited(sessions: list[dict]) -> dict[str, int]:
    out: dict[str, int] = {}
    for s in sessions:
        if "inherited_from" in s:
            parent = str(s["inherited_from"])
            out[parent] = out.get(parent, 0) + s["iterations"][1] - s["iterations"][0]
    return out


def inherited_phrase(summary: dict) -> str:
    """``" (1647 of them trained in <parent> before the fork)"`` for a fork's stage, else ``""``."""
    parts = [f"{n} of them trained in {parent} before the fork" for parent, n in summary["inherited"].items()]
    return f" ({'; '.join(parts)})" if parts else ""
