"""Reading ``robot-rl evaluate``'s results.json by ``path`` or ``path:column``, as table1 and pool take
it, and the conditions an evaluation was made under."""

from __future__ import annotations

import json
from pathlib import Path

from robot_rl.config import ConfigError

PROTOCOL = {"lin_vel_x": 0.6, "max_time_s": 60.0, "randomization": True, "pushes": False, "overrides": []}
"""Table I's evaluation conditions (``robot-rl evaluate``'s defaults): forward command [m/s], episode
limit [s], startup randomisation kept, no pushes, the runs' configs unchanged."""


def conditions(settings: dict) -> dict:
    """An evaluation's recorded conditions (``PROTOCOL``'s keys) from its ``settings``. One an older
    results.json does not record reads as the protocol's: ``pushes`` came later, before it no
    evaluation could push."""
    return {key: settings.get(key, default) for key, default in PROTOCOL.items()}


def read_results_column(spec: str, name: str, *, first_by_default: bool) -> tuple[Path, dict, str]:
    """The file, its parsed content and the column ``spec`` names (``results.json[:column]``).

    ``name`` is what the caller calls this source, for the error messages. Without a column the
    file's only one is taken; with several, its first (``first_by_default``) or an error that asks
    for one. A path that itself contains ':' is read as a path when such a file exists."""
    path, _, column = spec.partition(":") if not Path(spec).is_file() else (spec, "", "")
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{name}={spec}: no such results.json (robot-rl evaluate --out <dir> writes one)")
    data = json.loads(p.read_text())
    columns = data.get("columns") or []
    if not columns:
        raise ConfigError(f"{p}: no columns; is it a robot-rl evaluate results.json?")
    if not column:
        if len(columns) > 1 and not first_by_default:
            raise ConfigError(f"{p} has the columns {columns}: name one, {name}={path}:<column>")
        column = columns[0]
    if column not in columns:
        raise ConfigError(f"{p}: no column '{column}'; it has {columns}")
    return p, data, column
