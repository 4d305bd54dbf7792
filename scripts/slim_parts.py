"""Repack a pipeline's returned parts without the tensorboard events of its closed stages.

What a device call carries in is capped at 64 MiB, and the install call carries the second half of the
staged libraries beside the pipeline's parts with ~0.5 MB to spare. A closed stage's events are
the largest part of what the parts hold (a 4948-iteration teacher: 3.6 of 10.1 MB gzip) and nothing
on the device reads them once the stage is closed: the pipeline reads a stage's events only to
check its course completion when its budget closes it (``pipeline.completion_gate``). So the
events of every stage that ``pipeline.json`` marks ``done`` can stay behind on this machine.

    python scripts/slim_parts.py .device/run_x .device/run_x_slim

reads ``.device/run_x/pipeline.tar.part.*`` and writes the same parts (gzip tar, 15 MB each, as
``scripts/device_run.sh`` packs them) to the new folder, which the next call carries. Keep the
full parts: the parts that later calls return lack the dropped events, so the whole curves are
the old parts and the new unpacked into one folder, old first
(``cat old/pipeline.tar.part.* | tar xz -C x && cat new/pipeline.tar.part.* | tar xz -C x``).
A stage that is not closed keeps its events: a reopened stage (``REOPEN=<stage>``) is open again
and its next close reads them.
"""

from __future__ import annotations

import argparse
import io
import json
import logging
import sys
import tarfile
from pathlib import Path, PurePosixPath

from robot_rl.utils.files import atomic_write

log = logging.getLogger("slim_parts")

PART_BYTES = 15 * 1024 * 1024  # split -b 15M in device_run.sh's pack(): a returned file is at most 16 MiB
EVENTS_PREFIX = "events.out.tfevents."


def read_parts(folder: Path) -> bytes:
    """The rejoined archive of ``folder/pipeline.tar.part.*`` (in name order, as ``cat`` joins them)."""
    parts = sorted(folder.glob("pipeline.tar.part.*"))
    if not parts:
        raise FileNotFoundError(f"no pipeline.tar.part.* in {folder} (give the folder a call returned them in)")
    return b"".join(p.read_bytes() for p in parts)


def closed_stages(archive: tarfile.TarFile) -> dict[str, set[str]]:
    """``{pipeline folder: {stage, ...}}``: the stages each ``pipeline.json`` in the archive marks done."""
    closed: dict[str, set[str]] = {}
    for member in archive.getmembers():
        path = PurePosixPath(member.name)
        if member.isfile() and path.name == "pipeline.json" and len(path.parts) == 2:
            manifest = json.load(archive.extractfile(member))
            closed[path.parts[0]] = {name for name, entry in manifest.get("stages", {}).items()
                                     if entry.get("status") == "done"}
    if not closed:
        raise ValueError("the parts hold no <pipeline folder>/pipeline.json: they are not a pipeline's "
                         "(a train call's parts have no stages to close)")
    return closed


def is_dropped(name: str, closed: dict[str, set[str]]) -> bool:
    """Whether the member ``name`` is a tensorboard events file of a closed stage's run
    (``<pipeline>/<stage>/<run>/events.out.tfevents.*``)."""
    path = PurePosixPath(name)
    return (len(path.parts) >= 4 and path.name.startswith(EVENTS_PREFIX)
            and path.parts[1] in closed.get(path.parts[0], set()))


def slim(archive_bytes: bytes) -> tuple[bytes, list[tuple[str, int]]]:
    """The archive again (gzip tar, members in their order) without the closed stages' events;
    also the dropped members as ``(name, bytes)``."""
    dropped: list[tuple[str, int]] = []
    out = io.BytesIO()
    # mode "r:*" reads the gzip parts and the plain-tar parts of the sessions before the ninth alike
    with tarfile.open(fileobj=io.BytesIO(archive_bytes), mode="r:*") as src, \
            tarfile.open(fileobj=out, mode="w:gz", compresslevel=6) as dst:
        closed = closed_stages(src)
        for member in src.getmembers():
            if is_dropped(member.name, closed):
                dropped.append((member.name, member.size))
                continue
            dst.addfile(member, src.extractfile(member) if member.isfile() else None)
    return out.getvalue(), dropped


def part_names(count: int) -> list[str]:
    """``split``'s default suffixes: aa, ab, ..., az, ba, ... (two letters: 676 parts of 15 MB)."""
    letters = "abcdefghijklmnopqrstuvwxyz"
    if count > len(letters) ** 2:
        raise ValueError(f"{count} parts exceed split's two-letter suffixes")
    return [f"pipeline.tar.part.{letters[i // 26]}{letters[i % 26]}" for i in range(count)]


def write_parts(data: bytes, folder: Path) -> list[Path]:
    """``data`` in 15 MB parts under ``folder``, each written atomically (``atomic_write``), so an
    interrupted run leaves no truncated part behind."""
    chunks = [data[i:i + PART_BYTES] for i in range(0, len(data), PART_BYTES)] or [b""]
    return [atomic_write(folder / name, lambda f, c=chunk: f.write(c))
            for name, chunk in zip(part_names(len(chunks)), chunks)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("parts", type=Path, help="folder with the returned pipeline.tar.part.*")
    parser.add_argument("out", type=Path, help="new folder for the slimmed parts (carry this one)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.out.resolve() == args.parts.resolve():
        parser.error("out must be another folder: the full parts are the only copy of the dropped curves")
    if any(args.out.glob("pipeline.tar.part.*")):
        parser.error(f"{args.out} already holds pipeline.tar.part.*; give an empty or new folder")
    try:
        archive = read_parts(args.parts)
        slimmed, dropped = slim(archive)
    except (FileNotFoundError, ValueError) as err:
        log.error("%s", err)
        return 2
    except (tarfile.TarError, EOFError, OSError) as err:  # zlib and gzip errors are OSError or EOFError
        log.error("could not read the parts in %s: %s (a part missing or broken? carry all that the call "
                  "returned)", args.parts, err)
        return 2
    if not dropped:
        log.info("no closed stage has events in %s: nothing to drop, nothing written", args.parts)
        return 0
    for name, size in dropped:
        log.info("dropped %s (%.1f MB)", name, size / 1e6)
    written = write_parts(slimmed, args.out)
    log.info("%d part(s) in %s: %.2f MB, was %.2f MB", len(written), args.out, len(slimmed) / 1e6,
             len(archive) / 1e6)
    return 0


if __name__ == "__main__":
    sys.exit(main())
