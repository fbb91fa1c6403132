"""Output files of the CLI: directories checked before any work, files written atomically.

``prepare_dir`` runs before hours of rendering or training, so a path that is a file, a directory
that cannot be created or written, fails at once. ``atomic_write`` writes to a temporary file in
the same directory and renames it over the target, so an interrupted run never leaves a
complete-looking ``results.json``.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from roomenv.errors import RoomenvError


class OutputPathError(RoomenvError, OSError):
    """An output path that cannot be written."""


def prepare_dir(path: str | Path, what: str = "--out") -> Path:
    """Create ``path`` (and its parents) and check that files can be written in it."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"{what} {path} exists and is not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".roomenv-probe-"):
            pass
    except OSError as error:
        raise OutputPathError(f"{what} {path}: cannot write there ({error.strerror or error})") from None
    return path


def prepare_file(path: str | Path, what: str = "--out") -> Path:
    """Check that the file ``path`` can be (re)written: its directory is made and writable."""
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(f"{what} {path} is a directory; give a file name")
    prepare_dir(path.parent if str(path.parent) else Path("."), what=f"{what} {path}: directory")
    return path


@contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path``; on success it replaces ``path`` in one rename."""
    path = Path(path)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(handle)
    try:
        yield Path(temporary)
        os.chmod(temporary, 0o666 & ~_umask())   # mkstemp makes 0600 files
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, data: str | bytes) -> Path:
    with atomic_path(path) as temporary:
        if isinstance(data, str):
            temporary.write_text(data, encoding="utf-8")
        else:
            temporary.write_bytes(data)
    return Path(path)
