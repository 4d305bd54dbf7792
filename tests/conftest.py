"""Shared test set-up: every test runs on warp's CPU device and torch's CPU."""

import os

os.environ.setdefault("ROBOT_RL_DEVICE", "cpu")

import pytest  # noqa: E402


@pytest.fixture(scope="session", autouse=True)
def _warp_cpu():
    import warp as wp

    wp.config.quiet = True
    wp.init()
    with wp.ScopedDevice("cpu"):
        yield
