"""The rsl-rl-sensitive tests again under the other followed rsl-rl-lib major version.

robot_rl follows rsl-rl-lib 5.x and 6.x (``robot_rl/training/rsl_rl_version.py``), but an install
gets one of them. This test downloads a release of the other major version (a pure-Python wheel),
unpacks it into a temporary folder put first on ``PYTHONPATH`` and runs the test files that touch
rsl-rl's internals in a subprocess: the logger, both graphed learners against rsl-rl's own, the
version bridge, training and resuming through the runners, the pipeline's stages and the curve
tags. So one CI run covers both versions. Skipped, saying why, where no package index answers.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from robot_rl.training.rsl_rl_version import SUPPORTED_MAJORS, rsl_rl_major

REPO = Path(__file__).resolve().parents[1]
SENSITIVE_TESTS = ("test_logger.py", "test_graphed_ppo.py", "test_graphed_distillation.py", "test_rsl_rl_version.py",
                   "test_train.py", "test_pipeline.py", "test_analysis_scripts.py")
"""The test files that exercise robot_rl's subclasses of rsl-rl and the 5.x / 6.x differences."""
INNER = "ROBOT_RL_OTHER_RSL_RL"  # set in the subprocess: it must not start another one


def _other_major() -> int:
    return next(m for m in SUPPORTED_MAJORS if m != rsl_rl_major())


def _download(major: int, into: Path) -> Path:
    """A wheel of rsl-rl-lib ``major``.x from the package index pip uses (no dependencies: the two
    majors share them); skips the test when pip cannot get one."""
    cmd = [sys.executable, "-m", "pip", "download", "--no-deps", "--only-binary=:all:", "-q",
           "-d", str(into), f"rsl-rl-lib>={major}.0,<{major + 1}"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    wheels = sorted(into.glob("rsl_rl_lib-*.whl"))
    if done.returncode != 0 or not wheels:
        pytest.skip(f"no rsl-rl-lib {major}.x wheel from the package index ({done.stderr.strip()[-300:]})")
    return wheels[-1]


@pytest.mark.skipif(os.environ.get(INNER) == "1", reason="already the other major version's run")
def test_sensitive_tests_pass_under_the_other_major_version(tmp_path):
    major = _other_major()
    wheel = _download(major, tmp_path / "wheel")
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    env = {**os.environ, INNER: "1",
           "PYTHONPATH": os.pathsep.join([str(site), *filter(None, [os.environ.get("PYTHONPATH")])])}
    probe = subprocess.run([sys.executable, "-c", "from robot_rl.training.rsl_rl_version import rsl_rl_major; "
                            "print(rsl_rl_major())"], env=env, capture_output=True, text=True, timeout=120)
    assert probe.stdout.strip() == str(major), probe.stderr  # the unpacked release is the one imported
    tests = [str(REPO / "tests" / name) for name in SENSITIVE_TESTS]
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-m", "not slow", "-p", "no:cacheprovider", *tests],
                         cwd=REPO, env=env, capture_output=True, text=True, timeout=1800)
    assert run.returncode == 0, f"under rsl-rl-lib {wheel.name}:\n{run.stdout[-4000:]}\n{run.stderr[-2000:]}"
