"""How a room of a generated house is furnished, as homes are: the plan's rooms, doors and windows
(:class:`PlanRoom`, :class:`Opening`), each piece's placement (:class:`Placement`), and the rules
that place them (:class:`RoomFurnishing`): pieces against the walls first (anchors, then what goes
beside, in front of, opposite or above them: :data:`RELATIONS`), then on the floor (chairs around
tables), then on surfaces, walls and the ceiling; then more of the room's own storage, seats,
plants and lamps (:data:`FILLERS`) until its walls are lined or its floor covered. Nothing
interpenetrates, and a clear zone is kept before every door and along the hallway."""

from __future__ import annotations

import math

import numpy as np
import trimesh

from roomenv import labels
from roomenv.scene.floor_plan import (CORRIDOR, DOOR_HEIGHT, WALL, WINDOW_SILL, WINDOW_TOP, Placement, PlanRoom,
                                      RoomOccupancy, _along, _front)
from roomenv.scene.furniture import CatalogueEntry, FurnitureModel, primitive_mesh, primitive_size

FILL_FLOOR_COVER = 0.45   # more of a room's furniture stops once this share of its floor is covered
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
WALL_COVER, FILL_TRIES = 0.8, 48
#: footprints a piece is tried at, largest first, where its model does not fit the room
FIT_SCALES = (1.0, 0.8, 0.65)
#: what the others are arranged around: placed first within their kind
ANCHORS = {"bed", "sofa", "desk", "table", "counter", "sink", "bathtub", "wardrobe", "dresser", "cabinet"}


class RoomFurnishing:
    """The furnishing half of :class:`~roomenv.scene.procedural.HouseGenerator`: it reads the
    generator's ``rng``, ``library``, ``stats``, ``rooms`` and ``openings`` and appends to its
    ``placements``."""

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

    def _mesh(self, p: Placement) -> FurnitureModel:
        """The placement's model in its local frame (a copy: free to transform)."""
        if p.mesh is not None:
            return FurnitureModel(p.mesh.copy(), {})
        if p.entry is not None:
            model = self.library.model(p.entry)
            # a curtain is stretched to the window it hangs at
            return model if p.label != "curtain" else model.scaled(np.array(p.size) / np.maximum(model.extents, 1e-6))
        return FurnitureModel(primitive_mesh(p.label, p.size), {})

    def furnish(self, room: PlanRoom):
        x0, y0, x1, y1 = room.rect
        inner = (x0 + WALL + 0.02, y0 + WALL + 0.02, x1 - WALL - 0.02, y1 - WALL - 0.02)
        state = RoomOccupancy(room, inner)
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

    def _place(self, label: str, room: PlanRoom, state: "RoomOccupancy") -> bool:
        """Place one ``label`` in the room as its kind says; where the model does not fit, a smaller
        one of the same kind (its footprint scaled by :data:`FIT_SCALES`), as homes buy furniture to
        fit the room (a tub from wall to wall)."""
        kind = self._kind(label)
        entry, size = self._model(label)
        if kind == "curtain":
            size = (0.35, 0.08, WINDOW_TOP + 0.1)
        for scale in FIT_SCALES if kind not in ("curtain", "ceiling") else (1.0,):
            scaled = (size[0] * scale, size[1] * scale, size[2])
            if self._place_sized(label, kind, entry, scaled, room, state):
                return True
        return False

    def _place_sized(self, label: str, kind: str, entry, size, room: PlanRoom, state: "RoomOccupancy") -> bool:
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
        gap = size[1] / 2 + float(self.rng.uniform(0.02, 0.1))   # just clear of the table's edge
        # side 0: before the table's -y edge, front towards +y (yaw pi); 1: its +y edge (yaw 0);
        # 2: its -x edge, front towards +x (yaw pi/2); 3: its +x edge (yaw -pi/2)
        if side in (0, 1):
            x = float(self.rng.uniform(tx0 + size[0] / 2, max(tx0 + size[0] / 2, tx1 - size[0] / 2)))
            y = ty0 - gap if side == 0 else ty1 + gap
            return (x, y), (math.pi if side == 0 else 0.0), 0.0
        y = float(self.rng.uniform(ty0 + size[0] / 2, max(ty0 + size[0] / 2, ty1 - size[0] / 2)))
        x = tx0 - gap if side == 2 else tx1 + gap
        return (x, y), (math.pi / 2 if side == 2 else -math.pi / 2), 0.0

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

    def _structural_objects(self, room: PlanRoom, state: "RoomOccupancy"):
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

    def _furnish_staircase(self, room: PlanRoom, state: "RoomOccupancy"):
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
