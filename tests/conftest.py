"""Shared test set-up: every test runs on warp's CPU device and torch's CPU."""

import importlib.util
import os
import sys
from pathlib import Path

os.environ.setdefault("ROBOT_RL_DEVICE", "cpu")

import pytest  # noqa: E402


@pytest.fixture(scope="session", autouse=True)
def _warp_cpu():
    import warp as wp

    wp.config.quiet = True
    wp.init()
    with wp.ScopedDevice("cpu"):
        yield


@pytest.fixture(scope="session")
def load_script():
    """``load_script(name)``: ``scripts/<name>.py`` loaded as a module (and registered in
    ``sys.modules``, which a script's dataclasses need), e.g. ``load_script("gait_stats").main([...])``."""
    scripts = Path(__file__).resolve().parents[1] / "scripts"

    def load(name: str):
        spec = importlib.util.spec_from_file_location(name, scripts / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = mod
        spec.loader.exec_module(mod)
        return mod

    return load
