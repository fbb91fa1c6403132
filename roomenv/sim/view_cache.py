"""A file cache of rendered views, so a second run (or a second agent, or another worker on a
shared file system) renders nothing.

One compressed ``.npz`` per view under ``root/<scene key>/``; the key of a view is a hash of the
scene's files (``.house``, ``.glb``, ``_semantic.ply``), the pose and pitch, the resolution, field of
view, backend, renderer version and the image keys stored. Files are written to a temporary name
and renamed, so readers never see a partial file and concurrent writers are safe.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from roomenv.cache import write_file_atomically

#: bump when the renderer's images change, so old cached views are not reused
RENDERER_VERSION = "1"


def file_digest(paths) -> str:
    digest = hashlib.sha1()
    for path in paths:
        if path is not None and Path(path).is_file():
            digest.update(Path(path).name.encode())
            with open(path, "rb") as handle:
                for block in iter(lambda: handle.read(1 << 20), b""):
                    digest.update(block)
    return digest.hexdigest()[:16]


class ViewCache:
    """Views of one scene at one camera configuration."""

    def __init__(self, root: str | Path, scene_files, width: int, height: int, hfov_deg: float,
                 backend: str, keys=("rgb", "depth", "semantic"), samples: int = 0):
        self.keys = tuple(sorted(keys))
        config = f"{width}x{height}|{hfov_deg:.6g}|{backend}|{RENDERER_VERSION}|{','.join(self.keys)}" + \
            (f"|{samples}x" if samples else "")
        self.directory = Path(root) / f"{file_digest(scene_files)}-{hashlib.sha1(config.encode()).hexdigest()[:10]}"
        self.hits = self.misses = 0

    def _path(self, pose, pitch: float) -> Path:
        name = f"{pose.x:.6f},{pose.y:.6f},{pose.z:.6f},{pose.yaw:.9f},{pitch:.9f}"
        return self.directory / f"{hashlib.sha1(name.encode()).hexdigest()[:20]}.npz"

    def get(self, pose, pitch: float, render) -> dict[str, np.ndarray]:
        """The cached view, or ``render()``'s, stored for next time."""
        path = self._path(pose, pitch)
        if path.is_file():
            try:
                with np.load(path, allow_pickle=False) as data:
                    view = {k: data[k] for k in self.keys}
                self.hits += 1
                return view
            except (OSError, ValueError, KeyError, EOFError):
                pass   # a damaged file is rendered again and replaced
        view = render()
        self.misses += 1
        self._store(path, {k: view[k] for k in self.keys if k in view})
        return view

    def _store(self, path: Path, arrays: dict):
        path.parent.mkdir(parents=True, exist_ok=True)
        write_file_atomically(path, lambda out: np.savez_compressed(out, **arrays))
