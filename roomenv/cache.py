"""Where roomenv keeps generated data: ``$ROOMENV_CACHE`` or ``~/.cache/roomenv``."""

import os
from pathlib import Path


def cache_dir(*parts: str) -> Path:
    root = Path(os.environ.get("ROOMENV_CACHE", Path.home() / ".cache" / "roomenv"))
    path = root.joinpath(*parts)
    path.mkdir(parents=True, exist_ok=True)
    return path
