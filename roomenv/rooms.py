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
from roomenv.name_mapping import NameMapper, NameReport
from roomenv.scene.builtin import ensure_split, split_seeds
from roomenv.scene.model import Scene
from roomenv.scene.dsg import GRAPH_SUFFIXES, is_scene_graph, read_scene_graph
from roomenv.scene.mp3d import find_scenes, load_scene
from roomenv.errors import RoomenvError

SOURCES = ("builtin", "mp3d", "rooms-jsonl", "dsg")
#: how a rooms-jsonl file names objects: vocabulary labels, or free text mapped by roomenv.name_mapping
OBJECT_NAMES = ("labels", "free")
#: room-level split of scenes from a Matterport3D directory (the paper's vision protocol: 40/20/40)
MP3D_ROOM_SPLIT = {"train": (0.0, 0.4), "val": (0.4, 0.6), "test": (0.6, 1.0), "all": (0.0, 1.0)}


class DataSourceError(RoomenvError, ValueError):
    pass


class LabelsOutsideSpaceError(DataSourceError):
    """A room-object file names object labels its label space does not have."""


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
    #: other right answers besides ``label`` (scene-graph rooms may carry several ground truths)
    extra_labels: tuple[str, ...] = ()

    @property
    def labels(self) -> tuple[str, ...]:
        return (self.label, *self.extra_labels)

    @property
    def has_mesh(self) -> bool:
        """Views can be rendered (the scene has a mesh)."""
        return self.scene_path is not None

    @property
    def has_positions(self) -> bool:
        """Object positions and the room's size are known (``.house`` scenes, not object lists)."""
        return self.object_positions is not None and self.room_size is not None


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
                                  room.box.size.astype(np.float32), scene_path,
                                  extra_labels=tuple(room.extra_labels)))
    return records


def builtin_records(split: str, progress: bool = True) -> list[RoomRecord]:
    split_seeds(split)  # validates the split name before any generation
    records = []
    for directory in ensure_split(split, progress=progress):
        records.extend(records_from_scene(load_scene(directory), directory))
    return records


def mp3d_records(path: str | Path, split: str) -> list[RoomRecord]:
    if not isinstance(split, str) or split not in MP3D_ROOM_SPLIT:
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


def graph_paths(data_path) -> list[Path]:
    """Scene-graph files from a path, a comma-separated string of paths, or a list; a directory
    stands for the graph files in it."""
    items = data_path.split(",") if isinstance(data_path, str) else list(data_path)
    paths = []
    for item in (str(i).strip() for i in items):
        if not item:
            continue
        path = Path(item)
        if path.is_dir():
            found = sorted(p for p in path.iterdir() if is_scene_graph(p))
            if not found:
                raise DataSourceError(f"no scene-graph files ({', '.join(GRAPH_SUFFIXES)}) in {path}")
            paths += found
        elif not path.is_file():
            raise DataSourceError(f"scene graph file not found: {path}")
        else:
            paths.append(path)
    if not paths:
        raise DataSourceError(f"source 'dsg' needs one or more scene-graph files, got {data_path!r}")
    return paths


def dsg_records(data_path, label_space: str, report: NameReport | None = None,
                embedding: bool = True) -> list[RoomRecord]:
    """Every labelled room of one or more spark-dsg graphs (object positions, room sizes, no mesh)."""
    mappers = {space: NameMapper(space, embedding) for space in labels.LABEL_SPACES}
    records = []
    paths = graph_paths(data_path)
    resolved = [Path(path).resolve() for path in paths]
    twice = next((path for path, key in zip(paths, resolved) if resolved.count(key) > 1), None)
    if twice is not None:
        raise DataSourceError(f"{data_path}: the scene graph {twice} is given more than once (its rooms would be "
                              "scored twice)")
    for path in paths:
        records.extend(records_from_scene(read_scene_graph(path, mappers=mappers), None))
    if report is not None:
        report.merge(mappers[label_space].report)
    if not records:
        raise DataSourceError(f"{data_path}: no room with a room label in any scene graph")
    return records


def _room_row(line: str, where: str) -> dict:
    """One line of a rooms-jsonl file as its JSON object, every field checked (``where``: file:line)."""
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
    broken = next((o for o in row["objects"] if not _is_text(o)), None)
    if broken is not None:   # a lone surrogate ("\ud800") is valid JSON but no text a model can read
        raise DataSourceError(f"{where}: field 'objects' has {broken!r:.60}, which holds a lone UTF-16 surrogate "
                              "(not text)")
    if "id" in row and not isinstance(row["id"], (str, int)):
        raise DataSourceError(f"{where}: field 'id' must be a string or an integer, got {row['id']!r:.80}")
    return row


def jsonl_records(path: str | Path, label_space: str, object_names: str = "labels",
                  report: NameReport | None = None) -> list[RoomRecord]:
    """``{"id": ..., "room": <room label>, "objects": [<labels>]}`` per line, in ``label_space``;
    with ``object_names="free"`` the objects are free-text names, mapped into ``label_space`` (names
    that map to no label are dropped and counted in ``report``)."""
    path = Path(path)
    if not path.is_file():
        raise DataSourceError(f"room-object file not found: {path}")
    labels.check_label_space(label_space)
    if object_names not in OBJECT_NAMES:
        raise DataSourceError(f"object_names must be one of {list(OBJECT_NAMES)}, got {object_names!r}")
    mapper = NameMapper(label_space) if object_names == "free" else None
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
        row = _room_row(line, where)
        if mapper is not None:
            objects = [m for m in map(mapper, row["objects"]) if m is not None]
        else:
            objects = [labels.normalize_object_label(o, label_space) for o in row["objects"]]
        unknown = sorted(set(objects) - vocab)
        if unknown:
            raise LabelsOutsideSpaceError(f"{where}: field 'objects' has labels outside {label_space}: {unknown} "
                                          "(free-text object names: object_names='free' / --object-names free)")
        room_id = str(row.get("id", f"{path.stem}-{number}"))
        ids.setdefault(room_id, []).append(number)
        records.append(RoomRecord(room_id, number - 1, row["room"], {label_space: sorted(objects)}))
    if not records:
        raise DataSourceError(f"{path}: no rooms")
    repeated = {i: lines for i, lines in ids.items() if len(lines) > 1}
    if repeated:
        shown = "; ".join(f"{i!r} on lines {', '.join(map(str, lines))}" for i, lines in list(repeated.items())[:5])
        warnings.warn(f"{path}: {len(repeated)} room id(s) appear more than once and each copy is a room of its own: "
                      f"{shown}{' ...' if len(repeated) > 5 else ''}", stacklevel=2)
    if mapper is not None and report is not None:
        report.merge(mapper.report)
    return records


def _is_text(value: str) -> bool:
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def load_records(source: str, data_path: str | Path | None = None, split: str = "train",
                 label_space: str = "nyuClass", progress: bool = True, object_names: str = "labels",
                 report: NameReport | None = None) -> list[RoomRecord]:
    """The rooms of a source. ``report`` (if given) collects what free-text object names became
    (scene graphs, and rooms-jsonl files with ``object_names="free"``)."""
    if object_names != "labels" and source != "rooms-jsonl":
        raise DataSourceError(f"object_names={object_names!r} applies to source 'rooms-jsonl' (scene graphs are "
                              f"always mapped; {source!r} rooms carry Matterport labels)")
    if source == "builtin":
        if data_path is not None:
            raise DataSourceError(f"source 'builtin' reads the built-in houses, so data_path {str(data_path)!r} would "
                                  "be ignored: read it with source 'mp3d' (habitat-layout scenes), 'rooms-jsonl' or "
                                  "'dsg', or drop it")
        return builtin_records(split, progress)
    if source == "mp3d":
        if data_path is None:
            raise DataSourceError("source 'mp3d' needs data_path: a directory of <scene>/<scene>.house")
        return mp3d_records(data_path, split)
    if source == "rooms-jsonl":
        if data_path is None:
            raise DataSourceError("source 'rooms-jsonl' needs data_path: a room->object JSONL file")
        return jsonl_records(data_path, label_space, object_names, report)
    if source == "dsg":
        if data_path is None:
            raise DataSourceError("source 'dsg' needs data_path: one or more spark-dsg graph files (comma-separated)")
        return dsg_records(data_path, label_space, report)
    raise DataSourceError(f"unknown data source {source!r}; expected one of {list(SOURCES)}")
