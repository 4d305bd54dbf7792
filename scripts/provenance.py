"""Provenance of a pipeline's policies, as a markdown table, from its ``pipeline.json``.

    python scripts/provenance.py logs/pipeline/<date-time>_proposed [--out provenance.md]

One row per stage: iterations reached, wall time summed over the invocations that trained it,
the cards and commits they ran on, first and last date, worlds. This is the provenance that
Table I and a shipped policy carry (issue 7: commit, card, date, iterations, wall time).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from robot_rl.training.pipeline import STAGES
from robot_rl.training.stage_sessions import inherited_phrase, summarize


def table(manifest: dict) -> str:
    rows = ["| stage | status | iterations | wall [s] | cards | commits | dates | worlds |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for stage in STAGES:
        entry = manifest["stages"].get(stage)
        if entry is None:
            continue
        summary = summarize(entry)
        dates = summary["dates"]
        date = (dates[0] if dates[0] == dates[-1] else f"{dates[0]} .. {dates[-1]}") if dates else "-"
        wall = f"{summary['wall_s']:.0f}"
        if summary["unrecorded_iterations"]:  # a killed call's iterations: their time is not known
            wall += f" + unrecorded ({summary['unrecorded_iterations']} iterations)"
        rows.append(f"| {stage} | {entry['status']} | {entry.get('iterations', 0)}{inherited_phrase(summary)} | {wall} | "
                    f"{', '.join(summary['cards']) or '-'} | {', '.join(summary['commits']) or '-'} | {date} | "
                    f"{', '.join(summary['num_envs']) or '-'} |")
    return "\n".join(rows) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("pipeline", help="a pipeline folder (with pipeline.json)")
    p.add_argument("--out", default=None, help="also write the table to this file")
    args = p.parse_args(argv)
    path = Path(args.pipeline) / "pipeline.json"
    if not path.is_file():
        print(f"{args.pipeline} is not a pipeline folder (no pipeline.json)", file=sys.stderr)
        return 2
    manifest = json.loads(path.read_text())
    text = f"Variant `{manifest.get('variant')}`, from `{path}`:\n\n" + table(manifest)
    print(text, end="")
    if args.out:
        Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
