"""Room records from every data source: built-in houses, a Matterport3D habitat-layout directory,
or a room->object JSONL file (language-only: no mesh, no positions).

A :class:`RoomRecord` holds what episodes and agents need of one room: its label, its objects'
labels in each label space and, where the source has geometry, positions and the room's size.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from roomenv import labels
from roomenv.scene.builtin import ensure_split, split_seeds
from roomenv.scene.model import Scene
from roomenv.scene.mp3d import find_scenes, load_scene
from roomenv.errors import RoomenvError

SOURCES = ("builtin", "mp3d", "rooms-jsonl")
#: room-level split of scenes from a Matterport3D directory (the paper's vision protocol: 40/20/40)
MP3D_ROOM_SPLIT = {"train": (0.0, 0.4), "val": (0.4, 0.6), "test": (0.6, 1.0), "all": (0.0, 1.0)}


class DataSourceError(RoomenvError, ValueError):
    pass


@dataclass
class RoomRecord:
    scene_id: str
    room_id: int
    label: str
    #: per label space: one label per object instance (rejected labels dropped), sorted
    object_labels: dict[str, list[str]]
    #: per label space: (N, 3) positions relative to the room centre, aligned with object_labels
    object_positions: dict[str, np.ndarray] | None = None
    room_size: np.ndarray | None = None
    scene_path: Path | None = None
    extra: dict = field(default_factory=dict)

    @property
    def has_mesh(self) -> bool:
        """Views can be rendered (the scene has a mesh)."""
        return self.scene_path is not None

    @property
    def has_positions(self) -> bool:
        """Object positions and the room's size are known (``.house`` scenes, not object lists)."""
        return self.object_positions is not None and self.room_size is not None

    def distinct_objects(self, label_space: str) -> list[str]:
        return sorted(set(self.object_labels[label_space]))


def records_from_scene(scene: Scene, scene_path: Path | None) -> list[RoomRecord]:
    """One record per room with one of the paper's labels; positions relative to the room centre.
    ``scene_path`` is kept only where the scene has a mesh to render."""
    if scene.mesh_path is None and scene.semantic_mesh_path is None:
        scene_path = None
    records = []
    for room in scene.labelled_rooms():
        center = room.box.center
        object_labels, positions = {}, {}
        for space in labels.LABEL_SPACES:
            items = sorted((o.label(space), tuple(np.round(o.position - center, 3)))
                           for o in scene.objects_in(room.id) if o.label(space) is not None)
            object_labels[space] = [label for label, _ in items]
            positions[space] = np.array([p for _, p in items], dtype=np.float32).reshape(-1, 3)
        records.append(RoomRecord(scene.id, room.id, room.label, object_labels, positions,
                                  room.box.size.astype(np.float32), scene_path))
    return records


def builtin_records(split: str, progress: bool = True) -> list[RoomRecord]:
    split_seeds(split)  # validates the split name before any generation
    records = []
    for directory in ensure_split(split, progress=progress):
        records.extend(records_from_scene(load_scene(directory), directory))
    return records


def mp3d_records(path: str | Path, split: str) -> list[RoomRecord]:
    if split not in MP3D_ROOM_SPLIT:
        raise DataSourceError(f"unknown split {split!r}; expected one of {list(MP3D_ROOM_SPLIT)}")
    records, without_mesh = [], []
    directories = find_scenes(path)
    for directory in directories:
        scene = load_scene(directory)
        if scene.mesh_path is None and scene.semantic_mesh_path is None:
            without_mesh.append(scene.id)
        records.extend(records_from_scene(scene, directory))
    if 0 < len(without_mesh) < len(directories):   # some scenes have meshes, some do not
        warnings.warn(f"{path}: {len(without_mesh)} scene(s) have no mesh ({', '.join(without_mesh[:5])}"
                      f"{', ...' if len(without_mesh) > 5 else ''}): episodes are language-only", stacklevel=2)
    if not records:
        raise DataSourceError(f"{path}: no room with one of the room labels in any scene")
    order = np.random.default_rng(0).permutation(len(records))
    lo, hi = MP3D_ROOM_SPLIT[split]
    chosen = sorted(order[int(round(lo * len(records))):int(round(hi * len(records)))])
    return [records[i] for i in chosen]


def jsonl_records(path: str | Path, label_space: str) -> list[RoomRecord]:
    """``{"id": ..., "room": <room label>, "objects": [<labels>]}`` per line, in ``label_space``."""
    path = Path(path)
    if not path.is_file():
        raise DataSourceError(f"room-object file not found: {path}")
    labels.check_label_space(label_space)
    vocab = set(labels.vocabulary(label_space))
    records, ids = [], {}
    for number, raw in enumerate(path.read_bytes().splitlines(), start=1):
        where = f"{path}:{number}"
        try:
            line = raw.decode("utf-8")
        except UnicodeDecodeError as error:
            raise DataSourceError(f"{where}: not UTF-8 text (byte {error.start + 1}: {raw[error.start:error.start + 1]!r})") from None
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except (json.JSONDecodeError, RecursionError) as error:
            raise DataSourceError(f"{where}: not valid JSON ({getattr(error, 'msg', 'nested too deeply')})") from None
        if not isinstance(row, dict) or "room" not in row or "objects" not in row:
            raise DataSourceError(f"{where}: expected an object with 'room' and 'objects' fields")
        room = row["room"]
        if room not in labels.ROOM_LABELS:
            raise DataSourceError(f"{where}: field 'room' has unknown room label {room!r}")
        if not isinstance(row["objects"], list):
            raise DataSourceError(f"{where}: field 'objects' must be a list of labels")
        if not all(isinstance(o, str) for o in row["objects"]):
            raise DataSourceError(f"{where}: field 'objects' must be a list of label strings, got {row['objects']!r:.80}")
        if "id" in row and not isinstance(row["id"], (str, int)):
            raise DataSourceError(f"{where}: field 'id' must be a string or an integer, got {row['id']!r:.80}")
        objects = [labels.normalize_object_label(o, label_space) for o in row["objects"]]
        unknown = sorted(set(objects) - vocab)
        if unknown:
            raise DataSourceError(f"{where}: field 'objects' has labels outside {label_space}: {unknown}")
        room_id = str(row.get("id", f"{path.stem}-{number}"))
        ids.setdefault(room_id, []).append(number)
        records.append(RoomRecord(room_id, number - 1, room, {label_space: sorted(objects)}))
    if not records:
        raise DataSourceError(f"{path}: no rooms")
    repeated = {i: lines for i, lines in ids.items() if len(lines) > 1}
    if repeated:
        shown = "; ".join(f"{i!r} on lines {', '.join(map(str, lines))}" for i, lines in list(repeated.items())[:5])
        warnings.warn(f"{path}: {len(repeated)} room id(s) appear more than once and each copy is a room of its own: "
                      f"{shown}{' ...' if len(repeated) > 5 else ''}", stacklevel=2)
    return records


def load_records(source: str, data_path: str | Path | None = None, split: str = "train",
                 label_space: str = "nyuClass", progress: bool = True) -> list[RoomRecord]:
    if source == "builtin":
        return builtin_records(split, progress)
    if source == "mp3d":
        if data_path is None:
            raise DataSourceError("source 'mp3d' needs data_path: a directory of <scene>/<scene>.house")
        return mp3d_records(data_path, split)
    if source == "rooms-jsonl":
        if data_path is None:
            raise DataSourceError("source 'rooms-jsonl' needs data_path: a room->object JSONL file")
        return jsonl_records(data_path, label_space)
    raise DataSourceError(f"unknown data source {source!r}; expected one of {list(SOURCES)}")
