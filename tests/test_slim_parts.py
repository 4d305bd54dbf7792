"""scripts/slim_parts.py on hand-made pipeline parts, packed and rejoined with tar, gzip, split and cat
as scripts/device_run.sh packs and unpacks them."""

from __future__ import annotations

import json
import logging
import random
import shutil
import subprocess
from pathlib import Path

import pytest

PIPE = "2026-12-22_00-00-00_fixed_T_seed1"

pytestmark = pytest.mark.skipif(not all(shutil.which(t) for t in ("bash", "tar", "gzip", "split")),
                                reason="needs bash, tar, gzip and split")


def _pipeline(root: Path, statuses: dict[str, str]) -> dict[str, bytes]:
    """A pipeline folder under ``root``: pipeline.json with the given stage statuses, and per stage
    a run with a checkpoint, a log and two event files of incompressible bytes; returns the files."""
    rng = random.Random(0)
    files = {f"{PIPE}/pipeline.json": json.dumps({"stages": {s: {"status": st} for s, st in statuses.items()},
                                                  "variant": "fixed_T", "seed": 1}).encode()}
    for stage in statuses:
        run = f"{PIPE}/{stage}/2026-12-22_00-00-0{len(files)}"
        files[f"{run}/model_10.pt"] = rng.randbytes(3000)
        files[f"{run}/train.log"] = f"{stage} log\n".encode()
        for k in range(2):
            files[f"{run}/events.out.tfevents.179789{k}.vm.{k}.0"] = rng.randbytes(20000)
    for name, data in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_bytes(data)
    return files


def _pack(root: Path, out: Path, part_bytes: int) -> list[Path]:
    """device_run.sh's pack(): tar of the listed files, gzip -6, split into parts."""
    out.mkdir()
    subprocess.run(f"find {PIPE} -type f | tar -cf - -T - | gzip -6 | split -b {part_bytes} - {out}/pipeline.tar.part.",
                   shell=True, cwd=root, check=True)
    return sorted(out.glob("pipeline.tar.part.*"))


def _unpack(parts: Path, dest: Path) -> dict[str, bytes]:
    """device_run.sh's unpack_parts(): cat the parts into tar -xz; returns the files unpacked."""
    dest.mkdir()
    subprocess.run(f"cat {parts}/pipeline.tar.part.* | tar -xzf - -C {dest}", shell=True, check=True)
    return {str(p.relative_to(dest)): p.read_bytes() for p in dest.rglob("*") if p.is_file()}


def test_drops_only_the_closed_stages_events(tmp_path, monkeypatch, load_script):
    files = _pipeline(tmp_path / "src", {"teacher": "done", "distill": "stopped"})
    parts = _pack(tmp_path / "src", tmp_path / "parts", part_bytes=30000)
    assert len(parts) >= 3  # the slimmed archive is read back from several parts, in order
    mod = load_script("slim_parts")
    monkeypatch.setattr(mod, "PART_BYTES", 20000)  # and written into several
    assert mod.main([str(tmp_path / "parts"), str(tmp_path / "slim")]) == 0
    written = sorted(p.name for p in (tmp_path / "slim").iterdir())
    assert written == [f"pipeline.tar.part.a{c}" for c in "abcdefghijklmnopqrstuvwxyz"[:len(written)]]
    assert len(written) >= 2
    back = _unpack(tmp_path / "slim", tmp_path / "back")
    dropped = {n for n in files if "/teacher/" in n and "tfevents" in n}
    assert len(dropped) == 2
    assert back == {n: d for n, d in files.items() if n not in dropped}  # the rest byte for byte
    assert sum((tmp_path / "slim" / n).stat().st_size for n in written) < sum(p.stat().st_size for p in parts) - 30000


def test_open_stages_keep_their_events_and_nothing_is_written(tmp_path, caplog, load_script):
    caplog.set_level(logging.INFO)
    _pipeline(tmp_path / "src", {"teacher": "stopped"})  # the completion gate reads them when it closes
    _pack(tmp_path / "src", tmp_path / "parts", part_bytes=15 * 2**20)
    assert load_script("slim_parts").main([str(tmp_path / "parts"), str(tmp_path / "slim")]) == 0
    assert not (tmp_path / "slim").exists() or not any((tmp_path / "slim").iterdir())
    assert "nothing to drop" in caplog.text


def test_refuses_what_would_lose_or_mix_parts(tmp_path, caplog, load_script):
    mod = load_script("slim_parts")
    _pipeline(tmp_path / "src", {"teacher": "done"})
    _pack(tmp_path / "src", tmp_path / "parts", part_bytes=15 * 2**20)
    with pytest.raises(SystemExit):  # in place: the full parts are the only copy of the curves
        mod.main([str(tmp_path / "parts"), str(tmp_path / "parts")])
    with pytest.raises(SystemExit):  # also through another path to the same folder
        mod.main([str(tmp_path / "parts"), str(tmp_path / "src" / ".." / "parts")])
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "pipeline.tar.part.aa").write_bytes(b"other")
    with pytest.raises(SystemExit):  # into a folder that holds other parts: cat would join both
        mod.main([str(tmp_path / "parts"), str(tmp_path / "taken")])
    assert (tmp_path / "taken" / "pipeline.tar.part.aa").read_bytes() == b"other"
    (tmp_path / "empty").mkdir()
    assert mod.main([str(tmp_path / "empty"), str(tmp_path / "x")]) == 2
    assert "no pipeline.tar.part.*" in caplog.text
    train = tmp_path / "train"  # a train call's parts: a run, no pipeline.json
    (train / "finetune" / "r").mkdir(parents=True)
    (train / "finetune" / "r" / "model_1.pt").write_bytes(b"x")
    train_parts = tmp_path / "train_parts"
    train_parts.mkdir()
    subprocess.run(f"tar -czf {train_parts}/pipeline.tar.part.aa finetune", shell=True, cwd=train, check=True)
    assert mod.main([str(train_parts), str(tmp_path / "y")]) == 2
    assert "no <pipeline folder>/pipeline.json" in caplog.text
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "pipeline.tar.part.aa").write_bytes(b"\x1f\x8b not a gzip stream")
    assert mod.main([str(tmp_path / "broken"), str(tmp_path / "z")]) == 2
    whole = (tmp_path / "parts" / "pipeline.tar.part.aa").read_bytes()  # a part missing: cut short
    (tmp_path / "cut").mkdir()
    (tmp_path / "cut" / "pipeline.tar.part.aa").write_bytes(whole[: len(whole) // 2])
    assert mod.main([str(tmp_path / "cut"), str(tmp_path / "w")]) == 2
    assert "missing or broken" in caplog.text
    assert not any(p.exists() for p in (tmp_path / "x", tmp_path / "y", tmp_path / "z", tmp_path / "w"))
