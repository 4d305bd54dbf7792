"""scripts/device_stage.sh and scripts/device_install.sh, end to end on stand-in wheels.

The staging side packs wheels (warp's in pieces, as the shared stage script leaves it) into an xz
archive split for two bootstrap calls; the device side joins, checks and unpacks it. Here the
wheels are tiny zip files with the modules' names, in a throwaway git repository.
"""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(shutil.which("xz") is None or shutil.which("git") is None,
                                reason="needs xz and git")


def _wheel(path: Path, module: str, version: str = "0.1", data_folder: bool = False) -> None:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr(f"{module}/__init__.py", f"__version__ = '{version}'\n")
        z.writestr(f"{module}-{version}.dist-info/METADATA", f"Name: {module}\n")
        if data_folder:
            z.writestr(f"{module}-{version}.data/scripts/tool", "#!/bin/sh\n")


def _repo(tmp_path: Path) -> Path:
    repo = tmp_path / "repo"
    (repo / "scripts").mkdir(parents=True)
    for name in ("device_stage.sh", "device_install.sh"):
        shutil.copy(ROOT / "scripts" / name, repo / "scripts" / name)
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    (repo / ".gitignore").write_text(".device/\n")
    w1, w2 = repo / ".device" / "w1", repo / ".device" / "w2"
    w1.mkdir(parents=True), w2.mkdir(parents=True)
    warp = tmp_path / "warp.whl"
    _wheel(warp, "warp", "9.9")
    blob = warp.read_bytes()
    (w1 / "warp.part.00").write_bytes(blob[:100])  # the pieces live in different folders
    (w2 / "warp.part.01").write_bytes(blob[100:])
    for module, folder in (("mujoco", w1), ("mujoco_warp", w1), ("rsl_rl", w2), ("tensordict", w2),
                           ("gymnasium", w2)):
        _wheel(folder / f"{module}-0.1-py3-none-any.whl", module)
    _wheel(w1 / "gymnasium-0.1-py3-none-any.whl", "gymnasium")  # staged twice (the shared script does)
    (w1 / "site" / "g1_assets").mkdir(parents=True)
    (w1 / "site" / "g1_assets" / "__init__.py").write_text("")
    return repo


def _run(script: str, cwd: Path, **env) -> subprocess.CompletedProcess:
    import os

    return subprocess.run(["bash", script], cwd=cwd, capture_output=True, text=True,
                          env={**os.environ, **env}, timeout=300)


def test_staged_parts_unpack_into_the_site_the_wheels_make(tmp_path):
    repo = _repo(tmp_path)
    staged = _run("scripts/device_stage.sh", repo)
    assert staged.returncode == 0, staged.stderr
    part0 = repo / ".device" / "s1" / "site.part.00"
    part1 = repo / ".device" / "s2" / "site.part.01"
    assert part0.is_file() and part1.is_file() and (repo / ".device" / "s3" / "site.sha256").is_file()
    parts, site = tmp_path / "parts", tmp_path / "site"
    parts.mkdir()
    shutil.copy(part0, parts), shutil.copy(part1, parts)
    installed = _run("scripts/device_install.sh", repo, PARTS=str(parts), SITE=str(site))
    assert installed.returncode == 0, installed.stderr
    assert "device stack ready: warp 9.9" in installed.stdout
    assert (site / "warp" / "__init__.py").is_file() and (site / "g1_assets" / "__init__.py").is_file()
    assert (site / "gymnasium-0.1.dist-info" / "METADATA").is_file()
    again = _run("scripts/device_install.sh", repo, PARTS=str(parts), SITE=str(site))
    assert again.returncode == 0 and "already" in again.stdout  # a warm machine skips the unpacking


def test_a_damaged_or_missing_part_is_refused(tmp_path):
    repo = _repo(tmp_path)
    assert _run("scripts/device_stage.sh", repo).returncode == 0
    parts = tmp_path / "parts"
    parts.mkdir()
    shutil.copy(repo / ".device" / "s1" / "site.part.00", parts)
    missing = _run("scripts/device_install.sh", repo, PARTS=str(parts), SITE=str(tmp_path / "site"))
    assert missing.returncode == 3 and "site.part.01" in missing.stderr
    damaged = bytearray((repo / ".device" / "s2" / "site.part.01").read_bytes())
    damaged[len(damaged) // 2] ^= 0xFF
    (parts / "site.part.01").write_bytes(bytes(damaged))
    refused = _run("scripts/device_install.sh", repo, PARTS=str(parts), SITE=str(tmp_path / "site"))
    assert refused.returncode == 3 and "sha256" in refused.stderr
    assert not (tmp_path / "site" / "warp").exists()
    shutil.copy(repo / ".device" / "s2" / "site.part.01", parts)  # whole again, but no checksum carried
    (repo / ".device" / "s3" / "site.sha256").unlink()
    unchecked = _run("scripts/device_install.sh", repo, PARTS=str(parts), SITE=str(tmp_path / "site"))
    assert unchecked.returncode == 3 and ".device/s3" in unchecked.stderr


def test_staging_counts_the_tree_on_disk_and_checks_its_margin(tmp_path):
    """A tracked folder moved aside for the bootstrap calls (policies/) does not stop the staging,
    and the margin left for the tree to grow must be a whole number of MB."""
    repo = _repo(tmp_path)
    (repo / "policies").mkdir()
    (repo / "policies" / "model.pt").write_bytes(b"x" * 1000)
    subprocess.run(["git", "add", "policies/model.pt"], cwd=repo, check=True)
    shutil.move(repo / "policies", tmp_path / "aside")
    staged = _run("scripts/device_stage.sh", repo, TREE_MARGIN_MB="3")
    assert staged.returncode == 0, staged.stderr
    assert (repo / ".device" / "s1" / "site.part.00").is_file()
    refused = _run("scripts/device_stage.sh", repo, TREE_MARGIN_MB="3.5")
    assert refused.returncode == 2 and "TREE_MARGIN_MB" in refused.stderr


def test_a_wheel_that_needs_pip_is_not_unpacked(tmp_path):
    repo = _repo(tmp_path)
    _wheel(repo / ".device" / "w2" / "needs_pip-0.1-py3-none-any.whl", "needs_pip", data_folder=True)
    staged = _run("scripts/device_stage.sh", repo)
    assert staged.returncode != 0 and ".data folder" in staged.stderr


def _carry_repo(tmp_path):
    """A git checkout with device_carry.sh and .device/ ignored, as the real one."""
    repo = tmp_path / "carry"
    (repo / "scripts").mkdir(parents=True)
    shutil.copy(ROOT / "scripts" / "device_carry.sh", repo / "scripts" / "device_carry.sh")
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    (repo / ".gitignore").write_text(".device/\n")
    return repo


def test_the_carry_check_counts_the_tree_on_disk_and_each_calls_paths(tmp_path):
    repo = _carry_repo(tmp_path)
    for folder in ("s1", "s2", "s3"):
        (repo / ".device" / folder).mkdir(parents=True)
    mib = 1024 * 1024
    # sparse files: the sizes are what a call carries, without writing megabytes
    for path, size in (("policies/model.pt", 6 * mib), (".device/s1/site.part.00", 60 * mib),
                       (".device/s2/site.part.01", 50 * mib), (".device/s3/site.sha256", 65)):
        (repo / path).parent.mkdir(parents=True, exist_ok=True)
        with open(repo / path, "wb") as f:
            f.truncate(size)
    subprocess.run(["git", "-C", str(repo), "add", "-A"], check=True)
    over = _run("scripts/device_carry.sh", repo)
    lines = over.stdout.splitlines()
    assert over.returncode == 1
    assert "OVER by" in lines[0] and lines[0].startswith("call 1")  # 6 + 60 MiB > 64 MiB
    assert lines[1].endswith(": ok") and lines[2].endswith(": ok")
    # and it names what to move aside, the largest folder first (6 MiB + 1 kB of packing)
    assert lines[3].startswith("largest top-level folders") and lines[4].split() == ["6.3", "policies"]
    shutil.move(repo / "policies", tmp_path / "aside")  # a tracked folder moved aside is not carried
    assert _run("scripts/device_carry.sh", repo).returncode == 0
    one = subprocess.run(["bash", "scripts/device_carry.sh", ".device/s1", ".device/s2"], cwd=repo,
                         capture_output=True, text=True)
    assert one.returncode == 1 and one.stdout.startswith("call ")


def test_the_carry_check_counts_each_files_packing_overhead(tmp_path):
    repo = _carry_repo(tmp_path)
    (repo / ".device" / "run").mkdir(parents=True)
    with open(repo / ".device" / "run" / "part", "wb") as f:
        f.truncate(63 * 1024 * 1024)
    many = repo / ".device" / "run" / "many"
    many.mkdir()
    for i in range(1100):  # 1100 empty files: no bytes, but ~1.1 MB packed
        (many / f"f{i}").touch()
    out = subprocess.run(["bash", "scripts/device_carry.sh", ".device/run"], cwd=repo, capture_output=True, text=True)
    assert out.returncode == 1 and "OVER by" in out.stdout  # 63 MiB of content alone would fit
    shutil.rmtree(many)
    out = subprocess.run(["bash", "scripts/device_carry.sh", ".device/run"], cwd=repo, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout
