"""robot_rl's training code refuses an rsl-rl-lib major version it does not follow, saying what to install."""

from importlib import metadata

import pytest

from robot_rl.training.rsl_rl_version import REQUIREMENT, check_rsl_rl_version


def test_the_installed_release_is_accepted():
    installed = metadata.version("rsl-rl-lib")
    assert check_rsl_rl_version() == installed
    assert installed.startswith("5.")


@pytest.mark.parametrize("version", ["5.0.0", "5.5.2", "5.10.1rc1"])
def test_any_5x_release_is_accepted(version):
    assert check_rsl_rl_version(version) == version


@pytest.mark.parametrize("version", ["6.1.0", "4.0.1", "10.0", "dev"])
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
