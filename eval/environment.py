"""What a result was computed with: Python, the platform and the versions of the packages whose
numerics or rendering decide the numbers (image features, resampling, solvers, meshes). Written into
every results.json, because the same code and seed can give other image-agent numbers under other
versions (docs/results.md: the built-in table, 2026-12-18)."""

from __future__ import annotations

import platform
import sys
from importlib import metadata

#: the distributions recorded, by their PyPI names
PACKAGES = ("numpy", "scipy", "scikit-learn", "torch", "transformers", "pillow", "moderngl", "trimesh", "embreex",
            "gymnasium", "stable-baselines3", "roomenv")


def software_environment() -> dict:
    """{"python", "platform", "packages": {name: version, or None where it is not installed}}."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {"python": sys.version.split()[0], "platform": platform.platform(), "packages": versions}
