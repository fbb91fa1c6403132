"""The built-in house set: a fixed, versioned set of procedural houses, split by house.

``builtin-v7`` is 40 houses from seeds 0..39; houses 0-23 are train, 24-31 val, 32-39 test.
Houses are generated (furnished, and their light baked) on first use into the cache
(``$ROOMENV_CACHE/builtin-v7``), not shipped. A cache of an older set version is left alone and a
line says that the set is generated anew.
"""

from __future__ import annotations

import json
import os
import sys
import warnings
from pathlib import Path

from tqdm.auto import tqdm

from roomenv.cache import cache_dir, publish_directory, staging_dir, write_file_atomically
from roomenv.errors import RoomenvError
from roomenv.scene.light_bake import bake_enabled
from roomenv.scene.mp3d import write_generated
from roomenv.scene.procedural import GENERATOR_VERSION, generate_house

VERSION = "v7"
N_HOUSES = 40
SPLITS = {"train": range(0, 24), "val": range(24, 32), "test": range(32, 40)}
SPLIT_NAMES = (*SPLITS, "all")


class UnknownSplitError(RoomenvError, ValueError):
    pass


def split_seeds(split: str) -> list[int]:
    if split == "all":
        return list(range(N_HOUSES))
    if not isinstance(split, str) or split not in SPLITS:
        raise UnknownSplitError(f"unknown split {split!r}; expected one of {list(SPLIT_NAMES)}")
    return list(SPLITS[split])


def builtin_dir() -> Path:
    """The set's cache folder; houses generated without baked light (``ROOMENV_BAKE_LIGHT=0``) live
    apart, so that a run with light never reads them."""
    return cache_dir(f"builtin-{VERSION}" + ("" if bake_enabled() else "-unlit"))


def house_dir(seed: int, root: Path | None = None) -> Path:
    return (root or builtin_dir()) / f"procedural_{seed:06d}"


def _complete(directory: Path) -> bool:
    marker = directory / "COMPLETE"
    return marker.is_file() and marker.read_text().strip() == GENERATOR_VERSION


def ensure_house(seed: int, root: Path | None = None) -> Path:
    """The directory of a generated house, generating it first when the cache lacks it."""
    directory = house_dir(seed, root)
    if _complete(directory):
        return directory
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        house = generate_house(seed)
    with staging_dir(directory) as staging:
        written = write_generated(house, staging)
        (written / "COMPLETE").write_text(GENERATOR_VERSION + "\n")
        publish_directory(written, directory, _complete)
    return directory


def ensure_split(split: str = "all", progress: bool = True) -> list[Path]:
    """Directories of every house in a split, generating missing ones with a progress bar."""
    seeds = split_seeds(split)
    missing = [s for s in seeds if not _complete(house_dir(s))]
    if missing:   # processes generating at once (test workers) start at different houses
        start = os.getpid() % len(missing)
        missing = missing[start:] + missing[:start]
    older = sorted(p.name for p in builtin_dir().parent.glob("builtin-v*")
                   if p.name != builtin_dir().name and not p.name.startswith(f"builtin-{VERSION}"))
    if missing and older and progress:
        print(f"roomenv: the built-in house set is now {VERSION} (furnished as homes are, light baked, floors and walls textured at their real size from miniworld's photographs); "
              f"generating it anew (the cache also holds {', '.join(older)}, which this roomenv no longer reads)",
              file=sys.stderr)
    if missing:
        for seed in tqdm(missing, desc=f"generating built-in houses ({split})", disable=not progress):
            ensure_house(seed)
        manifest = {"version": VERSION, "generator": GENERATOR_VERSION,
                    "splits": {k: list(v) for k, v in SPLITS.items()}}
        write_file_atomically(builtin_dir() / "manifest.json", lambda out: out.write(json.dumps(manifest, indent=1).encode()))
    return [house_dir(s) for s in seeds]
