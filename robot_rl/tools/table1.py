"""``robot-rl table1``: the paper's Table I from evaluations made at different times.

    robot-rl table1 baseline=eval_b/results.json no_momentum=... fixed_T=... proposed=eval_p/results.json \
        --out docs/table1.md

Each ``column=results.json`` is a ``robot-rl evaluate`` output (any of its columns: ``column=path:label``
picks one; by default the file's only or first one). The columns go in the paper's order (end-to-end
baseline, fixed ``u_des = 0`` = ``no_momentum``, fixed ``T = 0.4`` = ``fixed_T``, proposed), each cell
with the paper's figure beside it; a column not given reads "not trained". Under the table, one line
per column says what trained it (per stage: iterations, cards, commits, dates, from the pipeline
manifest the evaluation recorded, or the checkpoint's iteration for a plain run) and what evaluated it
(worlds per case, card, commit), and how its PPO iterations compare with the proposed column's: the
issue's "where a column got less training, say how much".

A column given several times (``proposed=seed42.json proposed=seed1.json``: policies of one recipe,
e.g. its training seeds) pools their worlds per cell, so the cell is the recipe's success rate rather
than one policy's; its provenance line lists each policy's training, evaluation and four rates. The
same evaluation given twice is refused (the same worlds counted twice), and so is one not made on
Table I's protocol (``protocol_departures``: pushes kept, changed configs, another command, time
limit, startup randomisation or difficulty), whose numbers would not compare with the paper's.

A recipe beside a column (``fixed_T/slow_noise_ramp=...``: the same ablation trained another way)
is a column of its own, printed after the one it varies, with that column's paper figures beside it
and a title that names the variant ("fixed T = 0.4, slow noise ramp"); it is pooled, noted and
budgeted like any column, so the paper's four stay as they were trained while the variant shows
what another recipe does.

A column's own story (how its run started, what else was tried) goes in ``--note COLUMN=TEXT`` or,
so the table can be built again from files in the repository, in a YAML file of ``column: text``
entries given as ``--notes`` (``docs/table1_notes.yaml`` holds the shipped table's; a ``--note``
replaces that column's entry).
"""

from __future__ import annotations

import argparse
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from robot_rl.config import ConfigError, load_yaml
from robot_rl.tools.evaluate import DEFAULT_DIFFICULTIES, EvalCase
from robot_rl.tools.results_file import PROTOCOL, conditions, read_results_column
from robot_rl.training.stage_sessions import inherited_phrase, summarize
from robot_rl.utils.files import atomic_write_text

COLUMNS = ("baseline", "no_momentum", "fixed_T", "proposed")
"""Table I's columns in the paper's order."""
COLUMN_TITLES = {"baseline": "end-to-end baseline", "no_momentum": "fixed u_des = 0",
                 "fixed_T": "fixed T = 0.4", "proposed": "proposed"}
ROWS = ("Flat (mid)", "Flat (high)", "Height-varying (mid)", "Height-varying (high)")
"""Table I's rows, as ``robot-rl evaluate`` names them."""
PAPER = {  # PLANC Table I (numbers page): success rate over 4096 envs
    "baseline": (0.929, 0.558, 0.0, 0.0),
    "no_momentum": (1.0, 0.999, 0.992, 0.941),
    "fixed_T": (1.0, 1.0, 0.999, 0.879),
    "proposed": (1.0, 1.0, 1.0, 0.972),
}
VARIANT_NAME = re.compile(r"^[a-z0-9]+(_[a-z0-9]+)*$")
"""A variant's name after ``COLUMN/``: lower-case words joined by ``_`` (its title spells them out)."""
PPO_STAGES = ("teacher", "finetune")
"""Pipeline stages trained by PPO (the distillation is behaviour cloning)."""


def split_column_name(name: str) -> tuple[str, str | None]:
    """``"fixed_T/slow_noise_ramp"`` -> ``("fixed_T", "slow_noise_ramp")``, ``"proposed"`` -> ``("proposed", None)``.

    Raises ConfigError, saying what to give, on a base that is not one of ``COLUMNS`` or a variant name
    that is not lower-case words joined by ``_``."""
    base, sep, variant = name.partition("/")
    if base not in COLUMNS:
        raise ConfigError(f"unknown column '{name}'; Table I's columns are {', '.join(COLUMNS)} "
                          "(a variant of one: COLUMN/variant_name, e.g. fixed_T/slow_noise_ramp)")
    if sep and not VARIANT_NAME.match(variant):
        raise ConfigError(f"column '{name}': name the variant in lower-case words joined by '_' "
                          "(e.g. fixed_T/slow_noise_ramp)")
    return base, (variant if sep else None)


def column_title(name: str) -> str:
    """The table's heading for a column or a variant of one ("fixed T = 0.4, slow noise ramp")."""
    base, variant = split_column_name(name)
    return COLUMN_TITLES[base] + (f", {variant.replace('_', ' ')}" if variant else "")


def column_order(names: Sequence[str]) -> list[str]:
    """The paper's order, each variant right after the column it varies (variants in the order given)."""
    ordered = []
    for base in COLUMNS:
        ordered += [n for n in names if n == base]
        ordered += [n for n in names if n != base and split_column_name(n)[0] == base]
    return ordered


def protocol_departures(settings: dict) -> list[str]:
    """How an evaluation's recorded settings depart from Table I's protocol (empty when they do not):
    ``results_file.PROTOCOL``'s conditions and the rows' difficulties (mid d = 0.5, high d = 1.0)."""
    out = [f"{key} {value!r} (the protocol's: {PROTOCOL[key]!r})" for key, value in conditions(settings).items()
           if value != PROTOCOL[key]]
    wanted = dict(DEFAULT_DIFFICULTIES)
    for case in settings.get("cases", []):
        c = EvalCase(**case)
        if c.row in ROWS and c.difficulty != wanted.get(c.level):
            out.append(f"'{c.row}' at d = {c.difficulty} (the protocol's: {wanted.get(c.level)})")
    return out


@dataclass
class Column:
    """One evaluated column: its success rates and where they came from."""

    name: str
    """One of ``COLUMNS``, or a variant of one (``"fixed_T/slow_noise_ramp"``)."""
    rates: dict[str, float]
    """Table I row -> success rate."""
    num_envs: dict[str, int]
    """Table I row -> worlds evaluated."""
    source: str
    """The results.json it was read from (and the label in it)."""
    trained: list[str] = field(default_factory=list)
    """One phrase per training stage (or the checkpoint for a plain run)."""
    ppo_iterations: int | None = None
    """PPO iterations behind the policy (teacher + finetune for a pipeline), when known."""
    evaluated_on: str = ""
    """Card and commit of the evaluation."""
    policies: list["Column"] = field(default_factory=list)
    """The evaluations pooled into this column, one per policy (e.g. training seeds); empty for one."""


def _stage_phrase(stage: str, entry: dict) -> str:
    summary = summarize(entry)
    unrecorded = summary["unrecorded_iterations"]
    wall = f"{summary['wall_s']:.0f} s" + (f" + {unrecorded} iterations of unrecorded time" if unrecorded else "")
    return (f"{stage} {entry.get('iterations', '?')} iterations{inherited_phrase(summary)} ({', '.join(sorted(summary['cards'])) or '?'}; "
            f"{', '.join(summary['commits']) or '?'}; {', '.join(summary['dates']) or '?'}; {wall})")


def read_column(name: str, spec: str) -> Column:
    """A column from ``results.json`` or ``results.json:label``."""
    split_column_name(name)  # a name that is no column says so before any file is read
    p, data, label = read_results_column(spec, name, first_by_default=True)
    rates = {row: float(v) for row, v in data["success_rate"][label].items() if row in ROWS}
    missing = [row for row in ROWS if row not in rates]
    if missing:
        raise ConfigError(f"{p} ({label}) lacks Table I rows {missing}: evaluate with --terrains flat height "
                          "--difficulties mid=0.5 high=1.0")
    # worlds per cell: the pooled cells of a several-seed evaluation, else the one-seed case results
    cells = data.get("pooled") or data.get("details", [])
    envs = {d["row"]: int(d["num_envs"]) for d in cells if d.get("label") == label}
    settings = data.get("settings", {})
    departures = protocol_departures(settings)
    if departures:
        raise ConfigError(f"{p} ({label}) was not evaluated on Table I's protocol: {'; '.join(departures)}. "
                          "Evaluate it again with robot-rl evaluate's defaults (--terrains flat height) "
                          "to put it in the table")
    col = Column(name=name, rates=rates, num_envs=envs, source=f"{p}:{label}")
    prov = (settings.get("provenance") or {}).get(label) or {}
    stages = prov.get("pipeline_stages")
    if stages:
        col.trained = [_stage_phrase(s, stages[s]) for s in ("teacher", "distill", "finetune") if s in stages]
        if prov.get("record_behind"):
            col.trained.append(f"warning: {prov['record_behind']}")
        col.ppo_iterations = sum(int(stages[s].get("iterations", 0)) for s in PPO_STAGES if s in stages)
    elif prov:
        col.trained = [f"checkpoint {prov.get('checkpoint', '?')} at iteration {prov.get('iteration', '?')}"]
        it = prov.get("iteration")
        col.ppo_iterations = int(it) + 1 if isinstance(it, int) and it >= 0 else None
    on = settings.get("evaluated_on") or {}
    col.evaluated_on = f"{on.get('device', settings.get('device', '?'))}, commit {on.get('commit', '?')}"
    return col


def pool_columns(name: str, policies: Sequence[Column]) -> Column:
    """One column from several policies' evaluations: per row the pooled successes over the pooled
    worlds; PPO iterations the mean of the policies' (None unless each is known)."""
    if len(policies) == 1:
        return policies[0]
    rates, envs = {}, {}
    for row in ROWS:
        counts = [c.num_envs.get(row) for c in policies]
        if None in counts:
            lacking = [c.source for c, n in zip(policies, counts) if n is None]
            raise ConfigError(f"column '{name}': {', '.join(lacking)} do not say over how many worlds '{row}' "
                              "was evaluated, so the policies cannot be pooled")
        envs[row] = sum(counts)
        rates[row] = sum(c.rates[row] * n for c, n in zip(policies, counts)) / envs[row]
    its = [c.ppo_iterations for c in policies]
    return Column(name=name, rates=rates, num_envs=envs, source=", ".join(c.source for c in policies),
                  ppo_iterations=round(sum(its) / len(its)) if None not in its else None,
                  evaluated_on="; ".join(dict.fromkeys(c.evaluated_on for c in policies)),
                  policies=list(policies))


def _same_evaluation(a: Column, b: Column) -> bool:
    """Whether two columns were read from the same results.json column (however its path was spelled)."""
    (pa, la), (pb, lb) = (c.source.rsplit(":", 1) for c in (a, b))
    return la == lb and Path(pa).resolve() == Path(pb).resolve()


def _provenance(col: Column) -> str:
    """What trained one policy and where it was evaluated."""
    envs = sorted(set(col.num_envs.values()))
    return (f"{'; '.join(col.trained) or 'training not recorded'}. Evaluated over {'/'.join(map(str, envs)) or '?'} "
            f"worlds per case on {col.evaluated_on} (`{col.source}`)")


def format_table(columns: dict[str, Column], ppo_iterations: dict[str, int] | None = None,
                 notes: dict[str, str] | None = None) -> str:
    """Markdown: the four rows, each column's rate with the paper's in brackets (a variant's: the column
    it varies), then provenance. The paper's four columns always show ("not trained" when absent);
    variants show only when given.

    ``ppo_iterations`` overrides a column's PPO iterations (e.g. a baseline trained in two plain runs
    whose first stage the evaluation does not know about); ``notes`` adds a sentence to a column's
    provenance line (what trained it where the evaluation's record does not say)."""
    ppo = {n: c.ppo_iterations for n, c in columns.items()}
    ppo.update(ppo_iterations or {})
    shown = column_order(list(COLUMNS) + [n for n in columns if n not in COLUMNS])
    head = ["terrain"] + [column_title(c) for c in shown]
    lines = ["| " + " | ".join(head) + " |", "| --- |" + " ---: |" * len(shown)]
    for i, row in enumerate(ROWS):
        cells = [row]
        for c in shown:
            paper = f"({PAPER[split_column_name(c)[0]][i]:g})"
            cells.append(f"{columns[c].rates[row]:.3f} {paper}" if c in columns else f"not trained {paper}")
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "robot_rl's success rate over the worlds below, each run until its first termination, no pushes, "
              "no observation noise, fixed difficulty (mid d = 0.5, high d = 1.0); the paper's in brackets."]
    ref = ppo.get("proposed")
    of_ref = ""
    if ref and "proposed" in columns and columns["proposed"].policies and "proposed" not in (ppo_iterations or {}):
        of_ref = f" (the mean of its {len(columns['proposed'].policies)} policies)"
    for c in shown:
        if c not in columns:
            continue
        col = columns[c]
        budget = ""
        if ref and ppo.get(c) and c != "proposed":
            budget = f" PPO iterations: {ppo[c]}, {ppo[c] / ref:.0%} of the proposed column's {ref}{of_ref}."
        note = f" {notes[c].strip()}" if notes and notes.get(c) else ""
        if col.policies:
            parts = [f"({i}) {_provenance(pol)}: " + " / ".join(f"{pol.rates[row]:.3f}" for row in ROWS) + "."
                     for i, pol in enumerate(col.policies, 1)]
            envs = "/".join(map(str, sorted(set(col.num_envs.values()))))
            lines.append(f"- **{column_title(c)}**: {len(col.policies)} policies pooled, {envs} worlds per case "
                         f"in all. {' '.join(parts)}{budget}{note}")
        else:
            lines.append(f"- **{column_title(c)}**: {_provenance(col)}.{budget}{note}")
    return "\n".join(lines) + "\n"


def read_notes(path: str, columns: Sequence[str]) -> dict[str, str]:
    """The ``column: text`` entries of a YAML notes file, checked against the columns given.

    Raises ConfigError, saying what to change, on a missing or unreadable file, a file that is not
    a mapping (both from ``robot_rl.config.load_yaml``), a column that is not among ``columns`` (a
    note that would silently go nowhere), or an entry that is not non-empty text."""
    try:
        data = load_yaml(path)
    except ConfigError as e:
        raise ConfigError(f"--notes: {e}") from None
    notes = {}
    for name, text in data.items():
        if name not in columns:
            raise ConfigError(f"--notes {path}: '{name}' is not a column given ({', '.join(columns)})")
        if not isinstance(text, str) or not text.strip():
            raise ConfigError(f"--notes {path}: the note of '{name}' must be non-empty text")
        notes[name] = " ".join(text.split())  # one line, as the table prints each column's provenance
    return notes


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="robot-rl table1", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("columns", nargs="+", metavar="COLUMN=RESULTS_JSON[:LABEL]",
                   help=f"columns: {', '.join(COLUMNS)}, or a variant of one (COLUMN/variant_name); a column "
                        "given several times pools its policies")
    p.add_argument("--ppo-iterations", nargs="*", default=[], metavar="COLUMN=N",
                   help="a column's PPO iterations when its evaluation does not record them all")
    p.add_argument("--note", nargs="*", default=[], metavar="COLUMN=TEXT",
                   help="a sentence added to a column's provenance line (e.g. the stage its run started from)")
    p.add_argument("--notes", default=None, metavar="YAML",
                   help="a YAML file of 'column: text' notes (a --note replaces its column's entry)")
    p.add_argument("--out", default=None, help="markdown file to write (default: print only)")
    a = p.parse_args(argv)
    given: dict[str, list[Column]] = {}
    for item in a.columns:
        name, sep, spec = item.partition("=")
        if not sep:
            p.error(f"'{item}': give COLUMN=RESULTS_JSON")
        col = read_column(name, spec)
        if any(_same_evaluation(other, col) for other in given.get(name, [])):
            p.error(f"column '{name}' is given {col.source} twice: pool only evaluations of different policies")
        given.setdefault(name, []).append(col)
    try:
        columns = {name: pool_columns(name, cols) for name, cols in given.items()}
    except ConfigError as e:
        p.error(str(e))
    overrides = {}
    for item in a.ppo_iterations:
        name, sep, n = item.partition("=")
        if not sep or not n.isdigit() or name not in columns:
            p.error(f"--ppo-iterations '{item}': give COLUMN=N for a column given ({', '.join(columns)})")
        overrides[name] = int(n)
    try:
        notes = read_notes(a.notes, list(columns)) if a.notes else {}
    except ConfigError as e:
        p.error(str(e))
    for item in a.note:
        name, sep, text = item.partition("=")
        if not sep or not text.strip() or name not in columns:
            p.error(f"--note '{item}': give COLUMN=TEXT for a column given ({', '.join(columns)})")
        notes[name] = text
    text = format_table(columns, overrides, notes)
    print(text, end="")
    if a.out:
        atomic_write_text(a.out, text)
    return 0
