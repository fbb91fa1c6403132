"""Procedural furnished houses, deterministic from a seed.

A house has one or two levels. Each level is a hallway running along x with a row of rooms on each
side; every room has a door to the hallway, two-level houses have a staircase room at the hallway's
east end, and outer walls get windows. Room types, the objects in each room and how many distinct
object labels a room holds follow the Matterport3D statistics in ``roomenv/data/room_stats.json``.
Furniture comes from :mod:`roomenv.scene.furniture` and is placed like a home: beds, sofas and
cabinets against walls, chairs around tables, pictures and mirrors on walls, small things on tables,
nothing interpenetrating and a clear zone in front of every door.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import trimesh

from roomenv import labels
from roomenv.scene import materials
from roomenv.scene.light_bake import bake_enabled, scene_lights
from roomenv.scene.furniture import CatalogueEntry, FurnitureLibrary, primitive_mesh, primitive_size
from roomenv.scene.model import Box, Level, Object, OrientedBox, Portal, Room, Scene

GENERATOR_VERSION = "7"
WALL = 0.06          # half-thickness of a wall, inside each room
DOOR_WIDTH, DOOR_HEIGHT = 0.9, 2.1
WINDOW_SILL, WINDOW_TOP = 0.9, 2.1
DOOR_CLEARANCE = 1.0
MAX_FLOOR_COVER = 0.5
FILL_FLOOR_COVER = 0.4   # more of a room's furniture stops once this share of its floor is covered
CORRIDOR = 0.8       # width kept free along a hallway
LIGHT_CELL = 0.4     # metres: the longest edge of a wall, floor or ceiling triangle (the bake's resolution)

#: room label -> ((min width, max width), (min depth, max depth)) in metres
ROOM_SIZES = {
    "bathroom": ((1.8, 2.8), (2.0, 3.0)), "closet": ((1.6, 2.2), (2.0, 2.6)),
    "bedroom": ((3.0, 4.5), (3.2, 4.5)), "kitchen": ((3.0, 4.5), (3.0, 4.5)),
    "living room": ((4.0, 6.0), (4.0, 5.5)), "family room": ((3.8, 5.5), (3.8, 5.0)),
    "dining room": ((3.2, 4.5), (3.2, 4.5)), "office": ((2.6, 3.8), (2.8, 4.0)),
    "lounge": ((3.5, 5.0), (3.5, 5.0)), "laundry room": ((2.0, 3.0), (2.0, 3.0)),
    "garage": ((3.5, 5.5), (5.0, 6.0)), "gym": ((3.5, 5.0), (3.5, 5.0)),
    "game room": ((4.0, 5.5), (3.8, 5.0)), "television room": ((3.5, 5.0), (3.5, 4.5)),
    "conference room": ((4.0, 6.0), (3.5, 5.0)), "lobby": ((3.0, 4.5), (3.0, 4.5)),
    "spa": ((2.5, 3.5), (2.5, 3.5)), "utility room": ((2.0, 3.0), (2.0, 3.0)),
    "bar": ((3.0, 4.5), (3.0, 4.0)), "library": ((4.0, 5.5), (3.5, 5.0)),
    "classroom": ((5.0, 6.5), (4.5, 6.0)), "staircase": ((2.6, 2.6), (3.4, 3.4)),
    "hallway": ((1.3, 1.7), (1.3, 1.7)),
}
MAX_PER_HOUSE = {"kitchen": 1, "living room": 1, "garage": 1, "dining room": 1, "family room": 1,
                 "bedroom": 4, "bathroom": 3}
STRUCTURAL = {"door", "window", "wall", "floor", "ceiling", "stairs", "banister", "railing",
              "door frame", "window frame", "door knob", "doorway", "door way"}

AGAINST_WALL = {
    "bed", "sofa", "wardrobe", "cabinet", "bookshelf", "dresser", "toilet", "sink", "bathtub",
    "refrigerator", "stove", "oven", "washing machine", "desk", "tv stand", "piano", "fireplace",
    "counter", "kitchen counter", "shelves", "night stand", "radiator", "water heater", "furnace",
    "chest", "crib", "bench", "column", "display case", "water cooler", "heater",
}
ON_WALL = {  # label -> height of the centre above the floor
    "picture": 1.5, "mirror": 1.45, "whiteboard": 1.4, "board": 1.4, "blackboard": 1.4,
    "clock": 1.9, "towel": 1.1, "light switch": 1.2, "thermostat": 1.5, "fire alarm": 2.2,
    "shower head": 1.9, "range hood": 1.75, "paper towel dispenser": 1.3, "sign": 1.9,
    "electrical outlet": 0.3, "toilet paper holder": 0.7, "towel rod": 1.1, "projector screen": 1.6,
}
ON_CEILING = {"chandelier", "fan", "light", "projector", "smoke detector", "fire alarm"}
AROUND_TABLE = {"chair", "stool"}
ON_SURFACE = {
    "lamp", "vase", "book", "books", "bowl", "plate", "bottle", "laptop", "computer", "telephone",
    "tissue box", "candle", "toaster", "microwave", "coffee machine", "cup", "tray", "sculpture",
    "flower pot", "basket", "box", "decorative plate", "jar", "printer", "speaker", "monitor",
    "keyboard", "candlestick", "wine bottle", "soap", "glass", "urn", "trinket", "toy", "pot",
    "stuffed animal", "radio", "alarm clock", "tea pot", "kettle", "pan", "knife", "scale",
    "pitcher", "jug", "magazine", "paper", "papers", "folder", "globe", "trophy", "television",
}
SURFACES = {"table", "desk", "counter", "kitchen counter", "night stand", "dresser", "cabinet",
            "tv stand", "coffee table", "kitchen island", "chest", "shelves"}
SOFT_SURFACES = {"bed", "sofa"}  # pillows go here
MULTIPLE = {"picture": (1, 3), "lamp": (1, 3), "pillow": (2, 5), "plant": (1, 3),
            "cabinet": (2, 5), "chair": (2, 6), "stool": (2, 4), "towel": (1, 3), "book": (2, 5),
            "box": (1, 3), "shelves": (1, 3), "curtain": (2, 2), "bottle": (1, 3), "vase": (1, 2),
            "clothes": (2, 4), "bowl": (1, 2), "plate": (1, 3), "cup": (1, 3), "basket": (1, 2)}


#: label -> (the anchors it goes with, how it goes with one, its own kind where the room has none):
#: how homes arrange their rooms (and Sweet Home 3D's example homes, and ProcTHOR's wall / floor /
#: surface order): night stands beside the bed, kitchen pieces in a run along one wall, a coffee
#: table before the sofa and the TV across from it, a mirror over the sink
KITCHEN_RUN = ("counter", "kitchen counter", "cabinet", "stove", "sink", "refrigerator", "oven", "dishwasher")
RELATIONS = {
    "night stand": (("bed",), "beside", "wall"),
    "stove": (KITCHEN_RUN, "beside", "wall"), "refrigerator": (KITCHEN_RUN, "beside", "wall"),
    "dishwasher": (KITCHEN_RUN, "beside", "wall"), "oven": (KITCHEN_RUN, "beside", "wall"),
    "kitchen counter": (KITCHEN_RUN, "beside", "wall"),
    "toilet": (("sink", "bathtub", "counter"), "beside", "wall"),
    "coffee table": (("sofa",), "front", "free"),
    "tv stand": (("sofa", "bed"), "opposite", "wall"),
    "mirror": (("sink", "dresser"), "above", "mounted"),
}
#: what a room gets more of once its labels are placed, while its walls are less than WALL_COVER lined
FILLERS = {"cabinet", "shelves", "bookshelf", "dresser", "wardrobe", "chest", "plant", "lamp", "chair",
           "picture", "counter", "kitchen counter", "desk", "table", "sofa", "towel", "mirror", "clothes",
           "basket", "box", "bench", "stool", "pillow", "book", "bottle"}
WALL_COVER, FILL_TRIES = 0.5, 24
#: what the others are arranged around: placed first within their kind
ANCHORS = {"bed", "sofa", "desk", "table", "counter", "sink", "bathtub", "wardrobe", "dresser", "cabinet"}


def _front(yaw: float) -> tuple[float, float]:
    """The direction a placement with this yaw faces (yaw 0 faces -y; see HouseGenerator._try_wall)."""
    return (math.sin(yaw), -math.cos(yaw))


def _along(yaw: float) -> tuple[float, float]:
    """The direction along its back, to its right."""
    return (math.cos(yaw), math.sin(yaw))


@functools.cache
def room_statistics() -> dict:
    """Aggregated Matterport3D statistics (nyuClass, train split) shipped with the package."""
    path = resources.files("roomenv") / "data" / "room_stats.json"
    return json.loads(path.read_text())["nyuClass"]


def generatable_room_labels() -> list[str]:
    stats = room_statistics()
    return [r for r in labels.ROOM_LABELS if r in stats and r not in ("hallway", "staircase")]


@dataclass
class Opening:
    """A door or window cut into the wall line ``axis`` = ``coord`` between s0 and s1."""

    kind: str          # "door" or "window"
    axis: str          # "x": wall at x = coord (runs along y); "y": wall at y = coord (runs along x)
    coord: float
    s0: float
    s1: float
    rooms: tuple[int, ...]

    @property
    def z_range(self) -> tuple[float, float]:
        return (0.0, DOOR_HEIGHT) if self.kind == "door" else (WINDOW_SILL, WINDOW_TOP)


@dataclass
class PlanRoom:
    index: int
    label: str
    rect: tuple[float, float, float, float]   # x0, y0, x1, y1
    level: int
    floor_z: float
    height: float
    floor_material: str = ""
    wall_material: str = ""


@dataclass
class Placement:
    """A placed object: footprint centre, size (w, d, h) in its local frame, yaw (radians), base z."""

    label: str
    room: int
    center: tuple[float, float]
    size: tuple[float, float, float]
    yaw: float
    z: float
    entry: CatalogueEntry | None = None   # furniture model; None: a primitive (or ``mesh``)
    mesh: trimesh.Trimesh | None = None    # explicit geometry (door frames, windows, stairs)

    def footprint(self) -> tuple[float, float, float, float]:
        w, d = self.size[:2]
        if abs(math.sin(self.yaw)) > 0.5:
            w, d = d, w
        return (self.center[0] - w / 2, self.center[1] - d / 2, self.center[0] + w / 2,
                self.center[1] + d / 2)


@dataclass
class GeneratedHouse:
    scene: Scene
    #: material name -> (mesh in world frame, per-face object ids); "colour" holds furniture
    meshes: dict[str, tuple[trimesh.Trimesh, np.ndarray]] = field(default_factory=dict)
    #: the lights baked into the house when it is written (None: drawn unlit)
    lights: list | None = None


def _overlap(a, b, margin=0.0) -> bool:
    return a[0] < b[2] - margin and b[0] < a[2] - margin and a[1] < b[3] - margin and b[1] < a[3] - margin


def _area(r) -> float:
    return max(0.0, r[2] - r[0]) * max(0.0, r[3] - r[1])


class HouseGenerator:
    def __init__(self, seed: int, library: FurnitureLibrary | None = None):
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.library = library if library is not None else default_library()
        self.stats = room_statistics()
        self.rooms: list[PlanRoom] = []
        self.openings: list[Opening] = []
        self.placements: list[Placement] = []
        self.portals: list[tuple[int, int, Opening]] = []
        self.stair_links: list[tuple[int, int, Opening]] = []

    # ------------------------------------------------------------------ floor plan
    def _sample_labels(self, count: int, used: dict[str, int]) -> list[str]:
        choices = generatable_room_labels()
        weights = np.array([self.stats[r]["frequency"] for r in choices])
        result = []
        while len(result) < count:
            label = choices[int(self.rng.choice(len(choices), p=weights / weights.sum()))]
            if used.get(label, 0) >= MAX_PER_HOUSE.get(label, 2):
                continue
            used[label] = used.get(label, 0) + 1
            result.append(label)
        return result

    def _uniform(self, lo: float, hi: float) -> float:
        return round(float(self.rng.uniform(lo, hi)), 2)

    def plan(self):
        n_levels = 2 if self.rng.random() < 0.3 else 1
        height = self._uniform(2.4, 3.0)
        hall_width = self._uniform(1.3, 1.7)
        used: dict[str, int] = {}
        length = None
        for level in range(n_levels):
            z = level * (height + 0.2)
            count = int(self.rng.integers(4, 8))
            row_labels = self._sample_labels(count, used)
            rows = [row_labels[0::2], row_labels[1::2]]
            widths = [[self._uniform(*ROOM_SIZES[r][0]) for r in row] for row in rows]
            if length is None:
                length = round(max(sum(w) for w in widths), 2)
            hall = self._add_room("hallway", (0.0, 0.0, length, hall_width), level, z, height)
            for side, (row, row_widths) in enumerate(zip(rows, widths)):
                scale = length / sum(row_widths)
                x = 0.0
                for i, (label, width) in enumerate(zip(row, row_widths)):
                    x1 = length if i == len(row) - 1 else round(x + width * scale, 2)
                    depth = self._uniform(*ROOM_SIZES[label][1])
                    rect = (x, -depth, x1, 0.0) if side == 0 else (x, hall_width, x1, hall_width + depth)
                    room = self._add_room(label, rect, level, z, height)
                    self._add_door(room, hall, "y", 0.0 if side == 0 else hall_width, x, x1)
                    x = x1
            if level == 0:  # the front door, on the hallway's west end
                c = hall_width / 2
                self.openings.append(Opening("door", "x", 0.0, c - DOOR_WIDTH / 2, c + DOOR_WIDTH / 2,
                                             (hall.index,)))
            if n_levels > 1:
                stair = self._add_room("staircase", (length, -1.0, length + 2.6, hall_width + 1.0),
                                       level, z, height)
                self._add_door(stair, hall, "x", length, 0.0, hall_width)
                if level > 0:  # the stairs join this staircase to the one below
                    below = next(r for r in self.rooms if r.label == "staircase" and r.level == level - 1)
                    x0, y0, x1, y1 = stair.rect
                    flight = Opening("stairs", "z", z, y0, y1, (below.index, stair.index))
                    self.stair_links.append((below.index, stair.index, flight))
        self._add_windows()

    def _add_room(self, label, rect, level, z, height) -> PlanRoom:
        (floors, p_floor), (walls, p_wall) = materials.room_materials(label)
        room = PlanRoom(len(self.rooms), label, tuple(round(v, 3) for v in rect), level, z, height,
                        floors[int(self.rng.choice(len(floors), p=p_floor))],
                        walls[int(self.rng.choice(len(walls), p=p_wall))])
        self.rooms.append(room)
        return room

    def _add_door(self, room: PlanRoom, other: PlanRoom, axis: str, coord: float, s0: float, s1: float):
        width = min(DOOR_WIDTH, s1 - s0 - 0.3)
        lo, hi = s0 + 0.15, s1 - 0.15 - width
        start = round(float(self.rng.uniform(lo, max(lo, hi))), 2)
        opening = Opening("door", axis, coord, start, round(start + width, 2), (room.index, other.index))
        self.openings.append(opening)
        self.portals.append((room.index, other.index, opening))

    def _exterior(self, room: PlanRoom, axis: str, coord: float, s0: float, s1: float) -> bool:
        """True when no other room on the level lies on the far side of this wall segment."""
        for other in self.rooms:
            if other.index == room.index or other.level != room.level:
                continue
            x0, y0, x1, y1 = other.rect
            if axis == "y" and (abs(y0 - coord) < 1e-6 or abs(y1 - coord) < 1e-6) and x0 < s1 and s0 < x1:
                return False
            if axis == "x" and (abs(x0 - coord) < 1e-6 or abs(x1 - coord) < 1e-6) and y0 < s1 and s0 < y1:
                return False
        return True

    def _walls(self, room: PlanRoom):
        x0, y0, x1, y1 = room.rect
        return [("y", y0, x0, x1), ("y", y1, x0, x1), ("x", x0, y0, y1), ("x", x1, y0, y1)]

    def _add_windows(self):
        for room in self.rooms:
            if room.label in ("hallway", "staircase"):
                continue
            p_window = self.stats.get(room.label, {}).get("presence", {}).get("window", 0.6)
            for n, (axis, coord, s0, s1) in enumerate(self._walls(room)):
                if s1 - s0 < 1.6 or not self._exterior(room, axis, coord, s0, s1):
                    continue
                if self.rng.random() > (p_window if n < 2 else p_window / 2):
                    continue
                width = round(min(1.6, (s1 - s0) * 0.45), 2)
                start = round(float(self.rng.uniform(s0 + 0.3, s1 - 0.3 - width)), 2)
                self.openings.append(Opening("window", axis, coord, start, start + width, (room.index,)))

    # ------------------------------------------------------------------ furnishing
    def _choose_labels(self, room: PlanRoom, structural: int) -> tuple[list[str], int]:
        """(candidate furniture labels in the order they are tried, how many distinct ones the room
        gets): the count drawn from the room type's Matterport3D distribution of distinct labels
        per room, less the ``structural`` labels (door, window) it has already; the candidates
        those drawn present (each with its presence in Matterport3D rooms of the type) first."""
        stats = self.stats.get(room.label)
        if stats is None:
            return [], 0
        counts = {int(n): c for n, c in stats["n_labels"].items()}
        sizes = np.array(sorted(counts))
        total = int(sizes[self.rng.choice(len(sizes), p=np.array([counts[n] for n in sizes]) / sum(counts.values()))])
        names = [label for label in stats["presence"] if label not in STRUCTURAL
                 and label in labels.nyu_to_mpcat40() and labels.has_category(label)]
        presence = np.array([stats["presence"][label] for label in names])
        # each label drawn present with its Matterport3D presence; those first, the others after, each
        # group in weighted random order (keys u ** (1 / p)): cut to the drawn count, a label is kept
        # about as often as it is present in real rooms of the type
        present = self.rng.random(len(names)) < presence
        keys = self.rng.random(len(names)) ** (1.0 / np.maximum(presence, 1e-6)) + present
        return [names[i] for i in np.argsort(-keys, kind="stable")], max(1, total - structural)

    def _model(self, label: str) -> tuple[CatalogueEntry | None, tuple[float, float, float]]:
        candidates = self.library.candidates(label) if self.library else []
        if candidates:
            entry = candidates[int(self.rng.integers(len(candidates)))]
            return entry, entry.size
        return None, primitive_size(label)

    def _mesh(self, p: Placement) -> trimesh.Trimesh:
        if p.mesh is not None:
            return p.mesh
        if p.entry is not None:
            mesh = self.library.mesh(p.entry)
            return mesh if p.label != "curtain" else _fit(mesh, p.size)
        return primitive_mesh(p.label, p.size)

    def furnish(self, room: PlanRoom):
        x0, y0, x1, y1 = room.rect
        inner = (x0 + WALL + 0.02, y0 + WALL + 0.02, x1 - WALL - 0.02, y1 - WALL - 0.02)
        state = _RoomState(room, inner)
        for opening in self.openings:
            if room.index in opening.rooms:
                state.add_opening(opening)
        if room.label == "hallway":   # a free corridor along the hallway joins all its doors
            cy = (y0 + y1) / 2
            state.keepout.append((x0, cy - CORRIDOR / 2, x1, cy + CORRIDOR / 2))
        self._structural_objects(room, state)
        if room.label == "staircase":
            self._furnish_staircase(room, state)
        structural = 1 + any(o.kind == "window" for o in state.openings)   # door, window
        candidates, target = self._choose_labels(room, structural)
        placed: set[str] = set()
        # the candidates in batches until the room holds its number of distinct labels; within a batch,
        # as homes are furnished: anchors against the walls, then pieces on the floor (those that go
        # beside, before or around an anchor after it), then what stands on surfaces and hangs
        while candidates and len(placed) < target:
            batch, candidates = candidates[:target - len(placed)], candidates[target - len(placed):]
            for label in sorted(batch, key=self._furnishing_order):
                lo, hi = MULTIPLE.get(label, (1, 1))
                count = int(self.rng.integers(lo, hi + 1))
                for _ in range(count):
                    if self._place(label, room, state):
                        placed.add(label)
        # homes hold several of what lines their walls and stands about: more of the room's own
        # storage, seats, plants and lamps, until the walls are lined or no more fits
        fillers = [label for label in sorted(placed) if label in FILLERS]
        for _ in range(FILL_TRIES if fillers else 0):
            if state.wall_cover() >= WALL_COVER or state.floor_cover() >= FILL_FLOOR_COVER:
                break
            self._place(fillers[int(self.rng.integers(len(fillers)))], room, state)

    def _furnishing_order(self, label: str) -> tuple:
        kind = self._kind(label)
        rank = {"wall": 0, "beside": 1, "free": 2, "front": 2, "opposite": 2, "around": 3, "surface": 4,
                "soft": 4, "mounted": 5, "above": 5, "curtain": 6, "ceiling": 6}[kind]
        return (rank, label not in ANCHORS)

    def _kind(self, label: str) -> str:
        if label in RELATIONS:
            return RELATIONS[label][1]
        if label in ON_WALL:
            return "mounted"
        if label in ON_CEILING:
            return "ceiling"
        if label == "pillow":
            return "soft"
        if label == "curtain":
            return "curtain"
        if label in AROUND_TABLE:
            return "around"
        if label in AGAINST_WALL:
            return "wall"
        if label in ON_SURFACE:
            return "surface"
        return "free"

    def _place(self, label: str, room: PlanRoom, state: "_RoomState") -> bool:
        kind = self._kind(label)
        entry, size = self._model(label)
        if kind == "curtain":
            size = (0.35, 0.08, WINDOW_TOP + 0.1)
        if label in RELATIONS:   # beside, before, facing or above an anchor where the room has one
            anchors = [p for p in state.placed if p.label in RELATIONS[label][0]]
            for _ in range(12 if anchors else 0):
                anchor = anchors[int(self.rng.integers(len(anchors)))]
                center, yaw, z = getattr(self, f"_try_{kind}")(label, size, room, state, anchor)
                placement = Placement(label, room.index, center, size, yaw, z, entry)
                if state.accept(placement, "mounted" if kind == "above" else "free"):
                    self.placements.append(placement)
                    return True
            kind = RELATIONS[label][2]
        for _ in range(40):
            candidate = getattr(self, f"_try_{kind}")(label, size, room, state)
            if candidate is None:
                continue
            center, yaw, z = candidate
            placement = Placement(label, room.index, center, size, yaw, z, entry)
            if state.accept(placement, kind):
                self.placements.append(placement)
                return True
        if kind in ("around", "surface"):  # nothing to stand around / on: use the floor (not pillows)
            for _ in range(20):
                candidate = self._try_free(label, size, room, state)
                if candidate is None:
                    continue
                center, yaw, z = candidate
                placement = Placement(label, room.index, center, size, yaw, z, entry)
                if state.accept(placement, "free"):
                    self.placements.append(placement)
                    return True
        return False

    def _try_wall(self, label, size, room, state):
        side = int(self.rng.integers(4))
        x0, y0, x1, y1 = state.inner
        w, d = size[:2]
        # side 0: south wall (y0), back towards -y, front faces +y: yaw = pi
        if side in (0, 1):
            if x1 - x0 < w:
                return None
            x = float(self.rng.uniform(x0 + w / 2, x1 - w / 2))
            y = y0 + d / 2 if side == 0 else y1 - d / 2
            return (x, y), (math.pi if side == 0 else 0.0), 0.0
        if y1 - y0 < w:
            return None
        y = float(self.rng.uniform(y0 + w / 2, y1 - w / 2))
        x = x0 + d / 2 if side == 2 else x1 - d / 2
        return (x, y), (math.pi / 2 if side == 2 else -math.pi / 2), 0.0

    def _try_beside(self, label, size, room, state, anchor):
        """Against the anchor's wall, at its left or right side, facing the same way."""
        along, front = _along(anchor.yaw), _front(anchor.yaw)
        side = 1.0 if self.rng.random() < 0.5 else -1.0
        offset = anchor.size[0] / 2 + size[0] / 2 + float(self.rng.uniform(0.02, 0.12))
        back = (size[1] - anchor.size[1]) / 2   # backs flush with the same wall
        return (anchor.center[0] + side * offset * along[0] + back * front[0],
                anchor.center[1] + side * offset * along[1] + back * front[1]), anchor.yaw, 0.0

    def _try_front(self, label, size, room, state, anchor):
        """Before the anchor, facing it (a coffee table before a sofa, a chair at a desk)."""
        front = _front(anchor.yaw)
        gap = float(self.rng.uniform(0.3, 0.6))
        reach = anchor.size[1] / 2 + gap + size[1] / 2
        return (anchor.center[0] + reach * front[0], anchor.center[1] + reach * front[1]), anchor.yaw + math.pi, 0.0

    def _try_opposite(self, label, size, room, state, anchor):
        """Against the wall the anchor faces, facing back at it (a TV across from the sofa)."""
        front, along = _front(anchor.yaw), _along(anchor.yaw)
        x0, y0, x1, y1 = state.inner
        shift = float(self.rng.uniform(-0.3, 0.3))
        if abs(front[0]) > 0.5:
            x = x1 - size[1] / 2 if front[0] > 0 else x0 + size[1] / 2
            return (x, anchor.center[1] + shift * along[1]), anchor.yaw + math.pi, 0.0
        y = y1 - size[1] / 2 if front[1] > 0 else y0 + size[1] / 2
        return (anchor.center[0] + shift * along[0], y), anchor.yaw + math.pi, 0.0

    def _try_above(self, label, size, room, state, anchor):
        """On the wall above the anchor (a mirror over the sink)."""
        front = _front(anchor.yaw)
        back = (size[1] - anchor.size[1]) / 2
        z = max(anchor.z + anchor.size[2] + 0.15, ON_WALL.get(label, 1.5) - size[2] / 2)
        return (anchor.center[0] + back * front[0], anchor.center[1] + back * front[1]), anchor.yaw, z

    def _try_mounted(self, label, size, room, state):
        (x, y), yaw, _ = self._try_wall(label, size, room, state) or ((0, 0), None, 0)
        if yaw is None:
            return None
        return (x, y), yaw, max(0.0, ON_WALL.get(label, 1.5) - size[2] / 2)

    def _try_curtain(self, label, size, room, state):
        windows = [o for o in state.openings if o.kind == "window"]
        if not windows:
            return None
        window = windows[int(self.rng.integers(len(windows)))]
        w = 0.3
        s = window.s0 - w / 2 if self.rng.random() < 0.5 else window.s1 + w / 2
        x0, y0, x1, y1 = state.inner
        if window.axis == "y":
            y = y0 + 0.05 if abs(window.coord - room.rect[1]) < 1e-6 else y1 - 0.05
            return (s, y), (math.pi if y < (y0 + y1) / 2 else 0.0), 0.05
        x = x0 + 0.05 if abs(window.coord - room.rect[0]) < 1e-6 else x1 - 0.05
        return (x, s), (math.pi / 2 if x < (x0 + x1) / 2 else -math.pi / 2), 0.05

    def _try_free(self, label, size, room, state):
        x0, y0, x1, y1 = state.inner
        yaw = float(self.rng.integers(4)) * math.pi / 2
        w, d = size[:2]
        if abs(math.sin(yaw)) > 0.5:
            w, d = d, w
        if x1 - x0 < w or y1 - y0 < d:
            return None
        return (float(self.rng.uniform(x0 + w / 2, x1 - w / 2)),
                float(self.rng.uniform(y0 + d / 2, y1 - d / 2))), yaw, 0.0

    def _try_around(self, label, size, room, state):
        tables = [p for p in state.placed if p.label in ("table", "desk", "coffee table", "pool table",
                                                         "kitchen island", "counter")]
        if not tables:
            return None
        table = tables[int(self.rng.integers(len(tables)))]
        tx0, ty0, tx1, ty1 = table.footprint()
        side = int(self.rng.integers(4))
        gap = size[1] / 2 - 0.1
        if side in (0, 1):
            x = float(self.rng.uniform(tx0 + size[0] / 2, max(tx0 + size[0] / 2, tx1 - size[0] / 2)))
            y = ty0 - gap if side == 0 else ty1 + gap
            return (x, y), (0.0 if side == 0 else math.pi), 0.0   # front faces the table
        y = float(self.rng.uniform(ty0 + size[0] / 2, max(ty0 + size[0] / 2, ty1 - size[0] / 2)))
        x = tx0 - gap if side == 2 else tx1 + gap
        return (x, y), (-math.pi / 2 if side == 2 else math.pi / 2), 0.0

    def _try_surface(self, label, size, room, state, hosts=SURFACES):
        options = [p for p in state.placed if p.label in hosts and p.size[2] < 1.3
                   and min(p.size[:2]) > max(size[:2]) * 0.8]
        if not options:
            return None
        host = options[int(self.rng.integers(len(options)))]
        hx0, hy0, hx1, hy1 = host.footprint()
        w, d = size[:2]
        if hx1 - hx0 < w or hy1 - hy0 < d:
            return None
        x = float(self.rng.uniform(hx0 + w / 2, hx1 - w / 2))
        y = float(self.rng.uniform(hy0 + d / 2, hy1 - d / 2))
        return (x, y), host.yaw, host.z + host.size[2]

    def _try_soft(self, label, size, room, state):
        return self._try_surface(label, size, room, state, hosts=SOFT_SURFACES)

    def _try_ceiling(self, label, size, room, state):
        x0, y0, x1, y1 = state.inner
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        jitter = float(self.rng.uniform(-0.3, 0.3))
        return (cx + jitter, cy), 0.0, room.height - size[2] - 0.02

    def _structural_objects(self, room: PlanRoom, state: "_RoomState"):
        """Doors (a frame on each side of a doorway) and window panes as objects of the room."""
        x0, y0, x1, y1 = room.rect
        for opening in state.openings:
            length = opening.s1 - opening.s0
            mid = (opening.s0 + opening.s1) / 2
            # door frames stand 3 cm proud of the wall so no face is coplanar with it
            depth = WALL + 0.03 if opening.kind == "door" else WALL
            if opening.axis == "y":
                inward = 1.0 if abs(opening.coord - y0) < 1e-6 else -1.0
                center = (mid, opening.coord + inward * depth / 2)
                yaw = 0.0
            else:
                inward = 1.0 if abs(opening.coord - x0) < 1e-6 else -1.0
                center = (opening.coord + inward * depth / 2, mid)
                yaw = math.pi / 2
            if opening.kind == "door":
                size = (length + 0.1, depth, DOOR_HEIGHT + 0.05)
                mesh = _door_frame(size)
                z = 0.0
            else:
                size = (length, 0.02, WINDOW_TOP - WINDOW_SILL)
                mesh = primitive_mesh("window", size)
                z = WINDOW_SILL
            self.placements.append(Placement(opening.kind, room.index, center, size, yaw, z, mesh=mesh))

    def _furnish_staircase(self, room: PlanRoom, state: "_RoomState"):
        x0, y0, x1, y1 = state.inner
        if room.level == 0:
            size = (1.0, y1 - y0 - 0.2, room.height)
            center = (x1 - size[0] / 2, (y0 + y1) / 2)
            mesh = primitive_mesh("stairs", size)
            placement = Placement("stairs", room.index, center, size, 0.0, 0.0, mesh=mesh)
            state.floor.append(placement.footprint())  # the room is built around its stairs
            state.placed.append(placement)
            self.placements.append(placement)
        size = (y1 - y0 - 0.4, 0.06, 0.9)
        center = (x1 - 1.05, (y0 + y1) / 2)
        placement = Placement("banister", room.index, center, size, math.pi / 2, 0.0)
        if state.accept(placement, "free"):
            self.placements.append(placement)

    # ------------------------------------------------------------------ output
    def generate(self) -> GeneratedHouse:
        self.plan()
        for room in self.rooms:
            self.furnish(room)
        return self._build()

    def _build(self) -> GeneratedHouse:
        scene_id = f"procedural_{self.seed:06d}"
        rooms, objects, levels = [], [], []
        for level in sorted({r.level for r in self.rooms}):
            members = [r for r in self.rooms if r.level == level]
            lo = np.array([min(r.rect[0] for r in members), min(r.rect[1] for r in members),
                           members[0].floor_z])
            hi = np.array([max(r.rect[2] for r in members), max(r.rect[3] for r in members),
                           members[0].floor_z + members[0].height])
            levels.append(Level(level, Box(lo, hi)))
        arch: dict[str, list[tuple[trimesh.Trimesh, int]]] = {}
        for room in self.rooms:
            x0, y0, x1, y1 = room.rect
            box = Box([x0, y0, room.floor_z], [x1, y1, room.floor_z + room.height])
            rooms.append(Room(room.index, room.level, labels.ROOM_LABEL_CODES[room.label], room.label,
                              box, box.center.round(4), room.height,
                              floor_polygon=np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])))
            for raw, mesh, material in self._room_shell(room):
                obj = self._object(len(objects), room.index, raw, mesh)
                objects.append(obj)
                arch.setdefault(material, []).append((mesh, obj.id))
        colour_parts = []
        attributions = {}
        for p in self.placements:
            room = self.rooms[p.room]
            mesh = self._mesh(p).copy()
            transform = trimesh.transformations.rotation_matrix(p.yaw, (0, 0, 1))
            transform[:3, 3] = (p.center[0], p.center[1], room.floor_z + p.z)
            mesh.apply_transform(transform)
            obj = self._object(len(objects), p.room, p.label, mesh, placement=p)
            objects.append(obj)
            colour_parts.append((mesh, obj.id))
            if p.entry is not None:
                attributions[p.entry.key] = p.entry.attribution()
        for obj in objects:
            rooms[obj.room_id].object_ids.append(obj.id)
        portals = []
        for i, (a, b, opening) in enumerate(self.portals):
            z = self.rooms[a].floor_z
            if opening.axis == "y":
                box = Box([opening.s0, opening.coord - WALL, z], [opening.s1, opening.coord + WALL, z + DOOR_HEIGHT])
            else:
                box = Box([opening.coord - WALL, opening.s0, z], [opening.coord + WALL, opening.s1, z + DOOR_HEIGHT])
            portals.append(Portal(i, a, b, "door", box))
        for a, b, _ in self.stair_links:
            lower, upper = self.rooms[a], self.rooms[b]
            x0, y0, x1, y1 = lower.rect
            box = Box([x1 - 1.1, y0, lower.floor_z], [x1, y1, upper.floor_z])
            portals.append(Portal(len(portals), a, b, "stairs", box))
        scene_box = Box(np.min([lv.box.lo for lv in levels], axis=0), np.max([lv.box.hi for lv in levels], axis=0))
        scene = Scene(
            id=scene_id, levels=levels, rooms=rooms, objects=objects, portals=portals, box=scene_box,
            metadata={"source": "procedural", "generator_version": GENERATOR_VERSION, "seed": self.seed,
                      "furniture": "sweethome3d-furniture" if self.library and self.library.available
                      else "primitives",
                      "attributions": [attributions[k] for k in sorted(attributions)]})
        meshes = {}
        for material in sorted(arch):
            meshes[material] = _merge(arch[material], uv_scale=materials.texture_scale(material))
        if colour_parts:
            meshes["colour"] = _merge(colour_parts)
        return GeneratedHouse(scene, meshes, scene_lights(scene) if bake_enabled() else None)

    def _object(self, index: int, room: int, label: str, mesh: trimesh.Trimesh,
                placement: Placement | None = None) -> Object:
        cat = labels.category_for_label(label)
        if placement is not None:
            c, s = math.cos(placement.yaw), math.sin(placement.yaw)
            zc = self.rooms[room].floor_z + placement.z + placement.size[2] / 2
            obb = OrientedBox([placement.center[0], placement.center[1], zc], [c, s, 0], [-s, c, 0],
                              np.array(placement.size) / 2)
        else:
            lo, hi = mesh.bounds
            obb = OrientedBox((lo + hi) / 2, [1, 0, 0], [0, 1, 0], (hi - lo) / 2)
        obb = OrientedBox(*(np.round(v, 4) for v in (obb.center, obb.axis0, obb.axis1, obb.radii)))
        return Object(index, room, cat.index, cat.raw, cat.nyu_class, cat.mpcat40, obb)

    def _room_shell(self, room: PlanRoom):
        """Floor, ceiling and walls (with door and window openings) of a room.

        Floor and ceiling slabs (2 cm) cover the room inside its walls, plus a threshold in each
        doorway; walls run through the slabs' thickness. No two faces are coplanar and overlapping,
        so rays and rasterisation agree, and a ray starting inside a wall meets the wall's faces.
        """
        x0, y0, x1, y1 = room.rect
        z, h = room.floor_z, room.height
        ix0, iy0, ix1, iy1 = x0 + WALL, y0 + WALL, x1 - WALL, y1 - WALL

        def slab(bx0, by0, bx1, by1, bottom):
            return trimesh.creation.box((bx1 - bx0, by1 - by0, 0.02)).apply_translation(
                ((bx0 + bx1) / 2, (by0 + by1) / 2, bottom + 0.01))

        floor_parts = [slab(ix0, iy0, ix1, iy1, z - 0.02)]
        ceiling = slab(ix0, iy0, ix1, iy1, z + h)
        pieces = []
        for axis, coord, s0, s1 in self._walls(room):
            inward = 1.0 if coord == (y0 if axis == "y" else x0) else -1.0
            openings = [o for o in self.openings
                        if o.axis == axis and abs(o.coord - coord) < 1e-6 and o.s0 < s1 and s0 < o.s1
                        and self.rooms[o.rooms[0]].level == room.level]
            cuts = sorted((o.s0, o.s1, *o.z_range) for o in openings)
            pieces.extend(_wall_pieces(axis, coord + inward * WALL / 2, s0, s1, z, h, cuts))
            inner = coord + inward * WALL
            for o in openings:
                if o.kind == "door":
                    a, b = sorted((coord, inner))
                    floor_parts.append(slab(o.s0, a, o.s1, b, z - 0.02) if axis == "y"
                                       else slab(a, o.s0, b, o.s1, z - 0.02))
        floor = trimesh.util.concatenate(floor_parts)
        walls = trimesh.util.concatenate(pieces)
        return [("floor", floor, room.floor_material), ("ceiling", ceiling, materials.CEILING_MATERIAL),
                ("wall", walls, room.wall_material)]


class _RoomState:
    """What is already in a room: floor footprints, wall spans, surface items, clearances."""

    def __init__(self, room: PlanRoom, inner):
        self.room, self.inner = room, inner
        self.placed: list[Placement] = []
        self.floor: list[tuple] = []       # footprints of floor-standing things
        self.keepout: list[tuple] = []     # door clearances
        self.wall_spans: list[tuple] = []  # (axis, coord, s0, s1, z0, z1) on the room's walls
        self.surface: list[tuple] = []     # (footprint, z) of things on hosts
        self.ceiling: list[tuple] = []
        self.openings: list[Opening] = []

    def add_opening(self, opening: Opening):
        self.openings.append(opening)
        z0, z1 = opening.z_range
        self.wall_spans.append((opening.axis, opening.coord, opening.s0 - 0.05, opening.s1 + 0.05, z0, z1))
        if opening.kind == "door":
            x0, y0, x1, y1 = self.room.rect
            s0, s1 = opening.s0 - 0.15, opening.s1 + 0.15
            if opening.axis == "y":
                self.keepout.append((s0, opening.coord - DOOR_CLEARANCE, s1, opening.coord + DOOR_CLEARANCE))
            else:
                self.keepout.append((opening.coord - DOOR_CLEARANCE, s0, opening.coord + DOOR_CLEARANCE, s1))

    def _wall_of(self, p: Placement):
        """The wall a placement backs onto, as (axis, coord, s0, s1), or None."""
        fx0, fy0, fx1, fy1 = p.footprint()
        x0, y0, x1, y1 = self.room.rect
        tol = WALL + 0.1
        if fy0 - y0 < tol:
            return ("y", y0, fx0, fx1)
        if y1 - fy1 < tol:
            return ("y", y1, fx0, fx1)
        if fx0 - x0 < tol:
            return ("x", x0, fy0, fy1)
        if x1 - fx1 < tol:
            return ("x", x1, fy0, fy1)
        return None

    def _wall_conflict(self, p: Placement, z0: float, z1: float) -> bool:
        wall = self._wall_of(p)
        if wall is None:
            return False
        axis, coord, s0, s1 = wall
        return any(a == axis and abs(c - coord) < 1e-6 and s0 < t1 and t0 < s1 and z0 < w1 and w0 < z1
                   for a, c, t0, t1, w0, w1 in self.wall_spans)

    def accept(self, p: Placement, kind: str) -> bool:
        fp = p.footprint()
        ix0, iy0, ix1, iy1 = self.inner
        inside = fp[0] >= ix0 - 1e-6 and fp[1] >= iy0 - 1e-6 and fp[2] <= ix1 + 1e-6 and fp[3] <= iy1 + 1e-6
        if not inside:
            return False
        z0, z1 = p.z, p.z + p.size[2]
        if kind in ("mounted", "curtain"):
            if self._wall_conflict(p, z0, z1) or self._wall_of(p) is None:
                return False
            if any(_overlap(fp, f) for f, top in self._floor_tops() if top > z0):
                return False
            self._record_wall(p, z0, z1)
        elif kind == "ceiling":
            if any(_overlap(fp, c) for c in self.ceiling):
                return False
            self.ceiling.append(fp)
        elif kind in ("surface", "soft"):
            if any(_overlap(fp, s) for s, _ in self.surface):
                return False
            self.surface.append((fp, z0))
        else:
            if any(_overlap(fp, f) for f in self.floor) or any(_overlap(fp, k) for k in self.keepout):
                return False
            if self._wall_conflict(p, z0, z1):
                return False
            cover = sum(_area(f) for f in self.floor) + _area(fp)
            if cover > MAX_FLOOR_COVER * _area(self.inner):
                return False
            self.floor.append(fp)
            self._record_wall(p, z0, z1)
        self.placed.append(p)
        return True

    def floor_cover(self) -> float:
        """The share of the room's inner floor that floor-standing things cover."""
        return sum(_area(f) for f in self.floor) / max(_area(self.inner), 1e-9)

    def wall_cover(self) -> float:
        """The share of the room's wall length that furniture (not doors or windows) stands against."""
        x0, y0, x1, y1 = self.room.rect
        perimeter = 2 * ((x1 - x0) + (y1 - y0))
        openings = {(o.axis, o.coord, o.s0 - 0.05, o.s1 + 0.05) for o in self.openings}
        spans = {(a, c, s0, s1) for a, c, s0, s1, _, _ in self.wall_spans if (a, c, s0, s1) not in openings}
        return sum(s1 - s0 for _, _, s0, s1 in spans) / perimeter

    def _floor_tops(self):
        """(footprint, top height) of the floor-standing things placed so far."""
        standing = set(self.floor)
        return [(fp, p.z + p.size[2]) for p in self.placed if (fp := p.footprint()) in standing]

    def _record_wall(self, p: Placement, z0: float, z1: float):
        wall = self._wall_of(p)
        if wall is not None:
            axis, coord, s0, s1 = wall
            self.wall_spans.append((axis, coord, s0, s1, z0, z1))


def _fit(mesh: trimesh.Trimesh, size) -> trimesh.Trimesh:
    """Scale a local-frame model (footprint centred, base at z = 0) to the given size."""
    mesh = mesh.copy()
    extent = np.maximum(mesh.extents, 1e-6)
    mesh.vertices = np.asarray(mesh.vertices) * (np.array(size) / extent)
    return mesh


def _door_frame(size) -> trimesh.Trimesh:
    w, d, h = size
    jamb = 0.06
    parts = [trimesh.creation.box((jamb, d, h)).apply_translation((-w / 2 + jamb / 2, 0, h / 2)),
             trimesh.creation.box((jamb, d, h)).apply_translation((w / 2 - jamb / 2, 0, h / 2)),
             trimesh.creation.box((w, d, 0.08)).apply_translation((0, 0, h - 0.04))]
    mesh = trimesh.util.concatenate(parts)
    mesh.visual = trimesh.visual.ColorVisuals(
        mesh, face_colors=np.tile([235, 230, 220, 255], (len(mesh.faces), 1)).astype(np.uint8))
    return mesh


def _wall_pieces(axis, coord, s0, s1, z, h, cuts):
    """Boxes covering the wall from s0 to s1 except the openings ``cuts`` (s0, s1, z0, z1)."""
    pieces = []

    def piece(a, b, bottom, top):
        if b - a < 1e-3 or top - bottom < 1e-3:
            return
        bottom = bottom - 0.02 if bottom <= 0.0 else bottom   # through the floor slab
        top = top + 0.02 if top >= h else top                 # through the ceiling slab
        length, height = b - a, top - bottom
        if axis == "y":
            box = trimesh.creation.box((length, WALL, height)).apply_translation(((a + b) / 2, coord, z + (bottom + top) / 2))
        else:
            box = trimesh.creation.box((WALL, length, height)).apply_translation((coord, (a + b) / 2, z + (bottom + top) / 2))
        pieces.append(box)

    cursor = s0
    for c0, c1, w0, w1 in cuts:
        c0, c1 = max(c0, s0), min(c1, s1)
        piece(cursor, c0, 0.0, h)
        piece(c0, c1, 0.0, w0)
        piece(c0, c1, w1, h)
        cursor = max(cursor, c1)
    piece(cursor, s1, 0.0, h)
    return pieces


def _merge(parts: list[tuple[trimesh.Trimesh, int]], uv_scale: float | None = None):
    """Concatenate meshes with one vertex per face corner; returns (mesh, per-face object ids)."""
    vertices, faces, colours, ids = [], [], [], []
    offset = 0
    for mesh, obj_id in parts:
        corners, n_faces = np.asarray(mesh.vertices), len(mesh.faces)
        if uv_scale is not None:   # walls, floors, ceilings: split into LIGHT_CELL triangles, so the baked
            corners, split = trimesh.remesh.subdivide_to_size(corners, np.asarray(mesh.faces), LIGHT_CELL)
            n_faces = len(split)   # light varies across them
        else:
            split = np.asarray(mesh.faces)
        tri = corners[split].reshape(-1, 3)
        vertices.append(tri)
        faces.append(np.arange(len(tri)).reshape(-1, 3) + offset)
        offset += len(tri)
        ids.append(np.full(n_faces, obj_id, dtype=np.int32))
        if uv_scale is None:
            fc = np.asarray(mesh.visual.face_colors, dtype=np.uint8)
            colours.append(np.repeat(fc, 3, axis=0))
    vertices = np.round(np.concatenate(vertices), 5)
    merged = trimesh.Trimesh(vertices, np.concatenate(faces), process=False)
    if uv_scale is None:
        merged.visual = trimesh.visual.ColorVisuals(merged, vertex_colors=np.concatenate(colours))
    else:
        merged.visual = trimesh.visual.TextureVisuals(uv=planar_uv(merged, uv_scale))
    return merged, np.concatenate(ids)


def planar_uv(mesh: trimesh.Trimesh, scale: float) -> np.ndarray:
    """Box-projected texture coordinates (one texture repeat per ``scale`` metres)."""
    normals = np.abs(np.asarray(mesh.face_normals))
    dominant = np.repeat(normals.argmax(axis=1), 3)
    v = np.asarray(mesh.vertices)
    uv = np.where((dominant == 2)[:, None], v[:, [0, 1]],
                  np.where((dominant == 0)[:, None], v[:, [1, 2]], v[:, [0, 2]]))
    return uv / scale


@functools.cache
def default_library() -> FurnitureLibrary:
    return FurnitureLibrary()


def generate_house(seed: int, library: FurnitureLibrary | None = None) -> GeneratedHouse:
    """A furnished house, identical for the same seed (and furniture package)."""
    return HouseGenerator(seed, library).generate()
