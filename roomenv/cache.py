"""Where roomenv keeps generated data: ``$ROOMENV_CACHE`` or ``~/.cache/roomenv``.

Processes may share the cache (pytest workers, Ray workers, two shells), so what is written there
is written beside its place first and renamed into it: a reader sees all of it or none."""

import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path


def cache_dir(*parts: str) -> Path:
    root = Path(os.environ.get("ROOMENV_CACHE", Path.home() / ".cache" / "roomenv"))
    path = root.joinpath(*parts)
    path.mkdir(parents=True, exist_ok=True)
    return path


@contextmanager
def staging_dir(target: Path) -> Iterator[Path]:
    """A fresh directory beside ``target`` to write into before :func:`publish_directory`; removed
    on leaving, whatever happened."""
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}-", dir=target.parent))
    try:
        yield staging
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def publish_directory(written: Path, target: Path, complete: Callable[[Path], bool]) -> None:
    """Rename the finished directory ``written`` to ``target``, unless another process put a
    ``complete`` one there first; an incomplete one (a crash's, an older version's) is replaced."""
    if complete(target):
        return
    shutil.rmtree(target, ignore_errors=True)
    try:
        os.rename(written, target)
    except OSError:
        if not complete(target):
            raise


def write_file_atomically(path: Path, write: Callable[[object], None]) -> None:
    """``write(handle)`` (a binary file) into a temporary file beside ``path``, then rename it to ``path``."""
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=path.suffix)
    try:
        with os.fdopen(handle, "wb") as out:
            write(out)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
