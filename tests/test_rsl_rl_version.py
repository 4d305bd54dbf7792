"""robot_rl follows rsl-rl-lib 5.x and 6.x, refuses any other major version saying what to install,
and bridges the two where they differ (resume numbering, update results, tags)."""

from importlib import metadata
from types import SimpleNamespace

import pytest

from robot_rl.training import rsl_rl_version
from robot_rl.training.rsl_rl_version import (REQUIREMENT, TAG_RENAMES, check_rsl_rl_version, rsl_rl_major,
                                              set_next_iteration, update_result)


def test_the_installed_release_is_accepted():
    installed = metadata.version("rsl-rl-lib")
    assert check_rsl_rl_version() == installed
    assert rsl_rl_major() == int(installed.split(".")[0]) in (5, 6)


@pytest.mark.parametrize("version", ["5.0.0", "5.5.2", "5.10.1rc1", "6.0.0", "6.1.0"])
def test_5x_and_6x_releases_are_accepted(version):
    assert check_rsl_rl_version(version) == version


@pytest.mark.parametrize("version", ["7.0.0", "4.0.1", "10.0", "dev"])
def test_another_major_version_is_refused_with_what_to_install(version):
    with pytest.raises(ImportError) as err:
        check_rsl_rl_version(version)
    assert version in str(err.value)
    assert f"pip install '{REQUIREMENT}'" in str(err.value)


def test_missing_metadata_is_not_guessed_at(monkeypatch):
    def not_found(name):
        raise metadata.PackageNotFoundError(name)

    monkeypatch.setattr(metadata, "version", not_found)
    assert check_rsl_rl_version() is None


def test_without_metadata_the_major_version_is_read_from_the_logger_api(monkeypatch):
    """A source checkout on PYTHONPATH: the installed Logger's signature tells 5.x from 6.x."""
    import inspect

    from rsl_rl.utils.logger import Logger

    expected = 6 if "step_dict" in inspect.signature(Logger.process_env_step).parameters else 5
    monkeypatch.setattr(rsl_rl_version, "check_rsl_rl_version", lambda: None)
    rsl_rl_major.cache_clear()
    try:
        assert rsl_rl_major() == expected == int(metadata.version("rsl-rl-lib").split(".")[0])
    finally:
        rsl_rl_major.cache_clear()


@pytest.mark.parametrize("major", [5, 6])
def test_the_next_iteration_is_where_each_version_starts_learning(monkeypatch, major):
    """5.x's ``learn`` starts at ``current_learning_iteration``; 6.x's one after it, at 0 for None."""
    monkeypatch.setattr(rsl_rl_version, "rsl_rl_major", lambda: major)
    for nxt in (0, 1, 1805):
        runner = SimpleNamespace(current_learning_iteration=123)
        set_next_iteration(runner, nxt)
        cur = runner.current_learning_iteration
        first = cur if major == 5 else (0 if cur is None else cur + 1)
        assert first == nxt


@pytest.mark.parametrize("major", [5, 6])
def test_update_results_follow_the_version(monkeypatch, major):
    monkeypatch.setattr(rsl_rl_version, "rsl_rl_major", lambda: major)
    losses, stats = {"value": 1.0}, {"Optimizer/learning_rate": 1e-3}
    assert update_result(losses, stats) == (losses if major == 5 else (losses, stats))


def test_the_renamed_tags_are_the_ones_the_installed_rsl_rl_writes():
    """Read rsl-rl's logger and PPO source for the tags they write: the table's side of the installed
    major version must be among them (a tag renamed again would otherwise go unnoticed)."""
    import inspect

    from rsl_rl.algorithms import ppo
    from rsl_rl.utils import logger

    source = inspect.getsource(logger) + inspect.getsource(ppo)
    side = list(TAG_RENAMES.values()) if rsl_rl_major() >= 6 else list(TAG_RENAMES)
    assert [t for t in side if f'"{t}"' not in source] == []
