"""What a result was computed with: Python, the platform and the versions of the packages whose
numerics or rendering decide the numbers (image features, resampling, solvers, meshes). Written into
every results.json, because the same code and seed can give other image-agent numbers under other
versions (docs/results.md: the built-in table, 2026-12-18). ``differs_from_lock`` names every
package whose installed version is not the one of ``requirements.lock``, the environment
docs/results.md's numbers were measured in (``scripts/setup.sh`` installs it)."""

from __future__ import annotations

import platform
import re
import sys
from importlib import metadata
from pathlib import Path

#: the distributions recorded, by their PyPI names
PACKAGES = ("numpy", "scipy", "scikit-learn", "torch", "transformers", "pillow", "moderngl", "trimesh", "embreex",
            "gymnasium", "stable-baselines3", "roomenv")
#: the repository's lock file (absent where roomenv was installed from a wheel)
LOCK_FILE = Path(__file__).resolve().parents[1] / "requirements.lock"


def software_environment(lock_file: Path | None = LOCK_FILE) -> dict:
    """{"python", "platform", "packages": {name: version, or None where it is not installed},
    "differs_from_lock": {name: {"installed", "locked"}} (None where there is no lock file)}."""
    versions = {name: installed_version(name) for name in PACKAGES}
    differs = None if lock_file is None or not Path(lock_file).is_file() else lock_differences(lock_file)
    return {"python": sys.version.split()[0], "platform": platform.platform(), "packages": versions,
            "differs_from_lock": differs}


def installed_version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def read_lock(path: Path) -> dict[str, str]:
    """{normalised name: version} of a lock file's ``name==version`` lines (comments skipped)."""
    locked = {}
    for number, line in enumerate(Path(path).read_text().splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        name, sep, version = line.partition("==")
        if not sep or not name.strip() or not version.strip():
            raise ValueError(f"{path}:{number}: expected 'name==version', got {line!r}")
        locked[normalised(name)] = version.strip()
    return locked


def lock_differences(path: Path) -> dict[str, dict]:
    """The locked packages whose installed version differs (a local label such as ``+cpu`` ignored,
    as pip's ``==`` ignores it), or that are not installed."""
    differs = {}
    for name, locked in read_lock(path).items():
        installed = installed_version(name)
        if installed is None or installed.split("+", 1)[0] != locked.split("+", 1)[0]:
            differs[name] = {"installed": installed, "locked": locked}
    return differs


def normalised(name: str) -> str:
    """A distribution name as PEP 503 compares them (``Jinja2`` = ``jinja2``, ``sb3_contrib`` = ``sb3-contrib``)."""
    return re.sub(r"[-_.]+", "-", name.strip()).lower()
