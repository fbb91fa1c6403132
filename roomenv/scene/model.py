"""The Scene model: a house with levels, rooms and objects (z is up, metres)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from roomenv.errors import RoomenvError


class UnknownRoomError(RoomenvError, KeyError):
    """A room id the scene does not have."""

    def __str__(self):   # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


@dataclass
class Box:
    """Axis-aligned bounding box."""

    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self):
        self.lo = np.asarray(self.lo, dtype=np.float64)
        self.hi = np.asarray(self.hi, dtype=np.float64)

    @property
    def center(self) -> np.ndarray:
        return (self.lo + self.hi) / 2

    @property
    def size(self) -> np.ndarray:
        return self.hi - self.lo

    def contains(self, point, tol: float = 1e-6) -> bool:
        point = np.asarray(point)
        return bool(np.all(point >= self.lo - tol) and np.all(point <= self.hi + tol))

    def __eq__(self, other):
        return isinstance(other, Box) and np.allclose(self.lo, other.lo) and np.allclose(self.hi, other.hi)


@dataclass
class OrientedBox:
    """Matterport3D oriented box: centre, two axis directions (the third is their cross) and radii."""

    center: np.ndarray
    axis0: np.ndarray
    axis1: np.ndarray
    radii: np.ndarray

    def __post_init__(self):
        for name in ("center", "axis0", "axis1", "radii"):
            setattr(self, name, np.asarray(getattr(self, name), dtype=np.float64))

    def corners(self) -> np.ndarray:
        axis2 = np.cross(self.axis0, self.axis1)
        axes = np.stack([self.axis0, self.axis1, axis2]) * self.radii[:, None]
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return self.center + signs @ axes

    def aabb(self) -> Box:
        corners = self.corners()
        return Box(corners.min(axis=0), corners.max(axis=0))

    def __eq__(self, other):
        return isinstance(other, OrientedBox) and all(
            np.allclose(getattr(self, n), getattr(other, n), atol=1e-5)
            for n in ("center", "axis0", "axis1", "radii"))


@dataclass
class Level:
    id: int
    box: Box
    label: str = "-"


@dataclass
class Object:
    """One object instance. Labels in every space; ``None`` where the space rejects it."""

    id: int
    room_id: int
    category_index: int       # row of category_mapping.tsv
    raw_category: str
    nyu_class: str | None
    mpcat40: str | None
    obb: OrientedBox

    @property
    def position(self) -> np.ndarray:
        return self.obb.center

    def label(self, label_space: str) -> str | None:
        return self.nyu_class if label_space == "nyuClass" else self.mpcat40


@dataclass
class Room:
    """One Matterport3D region. ``label`` is one of ROOM_LABELS, or None for excluded regions."""

    id: int
    level_id: int
    region_code: str
    label: str | None
    box: Box
    position: np.ndarray
    height: float
    floor_polygon: np.ndarray | None = None   # (N, 2) counter-clockwise xy vertices
    object_ids: list[int] = field(default_factory=list)
    #: other right answers besides ``label`` (a scene-graph room that is both dining room and kitchen)
    extra_labels: tuple[str, ...] = ()

    @property
    def labels(self) -> tuple[str, ...]:
        """Every right answer for this room (empty for excluded regions)."""
        return () if self.label is None else (self.label, *self.extra_labels)

    @property
    def floor_z(self) -> float:
        return float(self.box.lo[2])


@dataclass
class Portal:
    """A passage (door) between two regions."""

    id: int
    room0: int
    room1: int
    label: str
    box: Box


@dataclass
class Scene:
    id: str
    levels: list[Level]
    rooms: list[Room]
    objects: list[Object]
    portals: list[Portal] = field(default_factory=list)
    box: Box | None = None
    mesh_path: Path | None = None
    semantic_mesh_path: Path | None = None
    up_axis: str = "z"
    metadata: dict = field(default_factory=dict)

    def room(self, room_id: int) -> Room:
        for room in self.rooms:
            if room.id == room_id:
                return room
        raise UnknownRoomError(f"scene {self.id!r} has no room {room_id}; rooms: {[r.id for r in self.rooms]}")

    def objects_in(self, room_id: int) -> list[Object]:
        return [o for o in self.objects if o.room_id == room_id]

    def labelled_rooms(self) -> list[Room]:
        """Rooms whose region code maps to one of the paper's 23 labels."""
        return [r for r in self.rooms if r.label is not None]

    def room_object_labels(self, room_id: int, label_space: str) -> list[str]:
        """Sorted distinct object labels of a room in a label space (rejected labels dropped)."""
        return sorted({o.label(label_space) for o in self.objects_in(room_id)} - {None})
