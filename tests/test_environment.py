"""The recorded software environment and the lock file scripts/setup.sh installs with."""

import tomllib
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from eval.environment import LOCK_FILE, lock_differences, normalised, read_lock, software_environment

ROOT = Path(__file__).resolve().parents[1]


def test_the_lock_pins_every_dependency_within_pyproject_s_ranges():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = [Requirement(r) for r in project["dependencies"]]
    wanted += [Requirement(r) for extra in project["optional-dependencies"].values() for r in extra]
    locked = read_lock(LOCK_FILE)
    assert len(wanted) > 20
    for requirement in wanted:
        name = normalised(requirement.name)
        assert name in locked, f"requirements.lock does not pin {requirement.name}"
        assert requirement.specifier.contains(locked[name], prereleases=True), \
            f"requirements.lock pins {name}=={locked[name]}, outside pyproject's {requirement}"
    assert "roomenv" not in locked                      # the project itself is installed editable


def test_lock_differences_name_what_is_not_the_locked_version(tmp_path):
    numpy = metadata.version("numpy")
    lock = tmp_path / "requirements.lock"
    lock.write_text(f"# a comment\nnumpy=={numpy}+cpu\nScikit_Learn==0.0.1\nno-such-package==1.0\n")
    assert lock_differences(lock) == {
        "scikit-learn": {"installed": metadata.version("scikit-learn"), "locked": "0.0.1"},
        "no-such-package": {"installed": None, "locked": "1.0"}}
    recorded = software_environment(lock)
    assert sorted(recorded["differs_from_lock"]) == ["no-such-package", "scikit-learn"]
    assert recorded["packages"]["numpy"] == numpy
    assert software_environment(None)["differs_from_lock"] is None
    assert software_environment(tmp_path / "absent.lock")["differs_from_lock"] is None
    lock.write_text("numpy>=2\n")
    with pytest.raises(ValueError, match=r"requirements.lock:1: expected 'name==version', got 'numpy>=2'"):
        lock_differences(lock)
