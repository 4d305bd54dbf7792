"""``robot-rl pool``: one table from evaluations made in separate calls, their worlds pooled per cell.

    robot-rl pool seed_42=eval_a/results.json:m1359 seed_42=eval_b/results.json:m1359 \
        seed_1=eval_c/results.json seed_1=eval_d/results.json --spread --out docs/device/pooled

Each ``LABEL=results.json[:COLUMN]`` takes one column of a ``robot-rl evaluate`` output (by default
the file's only one) into the table column ``LABEL``. Sources given the same label pool their worlds
cell by cell, which is what ``robot-rl evaluate --seed 0 1 2`` does within one call: the same
checkpoint evaluated on other course seeds, say once at seed 0 with the rest of Table I and later at
seeds 1 and 2; or several checkpoints of one recipe (its training seeds), so the cell is the recipe's
rate, as ``robot-rl table1`` pools a column. A checkpoint's (row, course seed) given twice under one
label is refused, since counting the same worlds twice would narrow the interval without new
evidence (a source whose checkpoint is not recorded counts as the same checkpoint as any other such
source). ``--spread`` adds a column with the mean and range of the labels' pooled rates per row: with
one label per training seed of a recipe, that is the spread a reader should expect from retraining
it.
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import fields
from pathlib import Path
from typing import Sequence

from robot_rl.config import ConfigError
from robot_rl.tools.evaluate import CaseResult, PooledResult, pool_results, write_tables
from robot_rl.tools.results_file import conditions, read_results_column

log = logging.getLogger(__name__)


def read_case_results(spec: str, label: str) -> tuple[list[CaseResult], dict]:
    """One column of a results.json (``path`` or ``path:column``) as case results labelled ``label``,
    each with the course seed it ran on; also a record of where they came from."""
    p, data, column = read_results_column(spec, label, first_by_default=False)
    if "details" not in data:
        raise ConfigError(f"{p}: no case details; is it a robot-rl evaluate results.json?")
    settings = data.get("settings", {})
    known = {f.name for f in fields(CaseResult)} - {"trace"}
    results = []
    for d in data["details"]:
        if d.get("label") != column:
            continue
        entry = {k: v for k, v in d.items() if k in known}
        # evaluations written before per-case seeds were recorded ran every case on settings.seed
        entry["seed"] = int(d.get("seed", settings.get("seed", 0)))
        entry["label"] = label
        results.append(CaseResult(**entry))
    prov = (settings.get("provenance") or {}).get(column) or {}
    source = {"label": label, "results": str(p), "column": column,
              "seeds": sorted({r.seed for r in results}), "checkpoint": prov.get("checkpoint"),
              "iteration": prov.get("iteration"), "evaluated_on": settings.get("evaluated_on"),
              "num_envs": settings.get("num_envs"), "conditions": conditions(settings)}
    return results, source


def pool_sources(items: Sequence[tuple[str, str]]) -> tuple[list[CaseResult], list[dict]]:
    """The case results of every ``(label, spec)``, ordered by label (first given), row (first seen)
    and course seed, and one source record per item.

    Raises ``ConfigError`` when a (label, checkpoint, row, course seed) occurs twice, or when the sources were
    evaluated under different conditions (``results_file.conditions``: pushes, overrides, command,
    time limit, randomisation), which one table and its one footnote cannot hold."""
    results, sources, seen = [], [], set()
    for label, spec in items:
        rs, source = read_case_results(spec, label)
        if not rs:
            raise ConfigError(f"{label}={spec}: the column has no case results")
        for r in rs:
            # several checkpoints (training seeds) may share courses; one checkpoint's courses count once
            key = (r.label, source["checkpoint"], r.row, r.seed)
            if key in seen:
                which = (f"checkpoint {source['checkpoint']}" if source["checkpoint"] is not None
                         else "a checkpoint the file does not record")
                raise ConfigError(f"{label}: '{r.row}' at course seed {r.seed} of {which} is given twice "
                                  f"({spec} again); pool only evaluations on different course seeds "
                                  "(robot-rl evaluate --seed) or of different checkpoints")
            seen.add(key)
        results += rs
        sources.append(source)
        first = sources[0]
        differ = [k for k, v in source["conditions"].items() if v != first["conditions"][k]]
        if differ:
            raise ConfigError(f"{label}={spec} was evaluated with " + ", ".join(
                f"{k} {source['conditions'][k]!r}" for k in differ) + f" where {first['results']} had " +
                ", ".join(f"{k} {first['conditions'][k]!r}" for k in differ) + "; pool evaluations made alike")
    labels = list(dict.fromkeys(label for label, _ in items))
    for label in labels:  # a label mixing training budgets is rarely meant: say so
        iterations = {s["iteration"] for s in sources if s["label"] == label and s["iteration"] is not None}
        if len(iterations) > 1:
            log.warning("%s pools checkpoints of different iterations %s: one policy's stages, or policies "
                        "trained for different budgets", label, sorted(iterations))
    rows = list(dict.fromkeys(r.row for r in results))
    results.sort(key=lambda r: (labels.index(r.label), rows.index(r.row), r.seed))
    return results, sources


def spread_rows(pooled: list[PooledResult], rows: list[str], labels: list[str]) -> list[str]:
    """Markdown lines: per row, the mean and range of the labels' pooled rates (rows every label has)."""
    lines = ["| Terrain | mean of the columns | min | max |", "| --- | ---: | ---: | ---: |"]
    by = {(c.row, c.label): c.success_rate for c in pooled}
    for row in rows:
        rates = [by[(row, lab)] for lab in labels if (row, lab) in by]
        if len(rates) == len(labels):
            lines.append(f"| {row} | {sum(rates) / len(rates):.3f} | {min(rates):.3f} | {max(rates):.3f} |")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="robot-rl pool", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sources", nargs="+", metavar="LABEL=RESULTS_JSON[:COLUMN]",
                   help="a column of a robot-rl evaluate results.json; the same LABEL pools its sources")
    p.add_argument("--spread", action="store_true",
                   help="add the mean, min and max of the labels' pooled rates per row (e.g. training seeds)")
    p.add_argument("--out", required=True, help="folder for table.md, table.csv and results.json")
    a = p.parse_args(argv)
    items = []
    for item in a.sources:
        label, sep, spec = item.partition("=")
        if not sep or not label or not spec:
            p.error(f"'{item}': give LABEL=RESULTS_JSON[:COLUMN]")
        items.append((label, spec))
    results, sources = pool_sources(items)
    labels = list(dict.fromkeys(label for label, _ in items))
    rows = list(dict.fromkeys(r.row for r in results))
    pooled = pool_results(results)
    spread = (["", "Across the columns (each column's pooled rate):", ""] + spread_rows(pooled, rows, labels)
              if a.spread and len(labels) > 1 else [])
    # the sources' shared conditions, so the footnote says whether they were pushed and what was overridden
    settings = dict(sources[0]["conditions"], pooled_from=sources)
    paths = write_tables(results, pooled, rows, labels, Path(a.out), settings, extra_md=spread)
    print(paths["md"].read_text(), end="")
    return 0
