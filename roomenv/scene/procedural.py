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
from roomenv.scene import furniture, materials
from roomenv.scene.furniture import FurnitureLibrary
from roomenv.scene.light_bake import LIGHT_CELL, bake_enabled, scene_lights
from roomenv.scene.model import Box, Level, Object, OrientedBox, Portal, Room, Scene
from roomenv.scene.floor_plan import DOOR_HEIGHT, DOOR_WIDTH, WALL, Opening, Placement, PlanRoom
from roomenv.scene.room_layout import RoomFurnishing
from roomenv.scene.wall_openings import solid_spans

GENERATOR_VERSION = "11"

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
@functools.cache
def room_statistics() -> dict:
    """Aggregated Matterport3D statistics (nyuClass, train split) shipped with the package."""
    path = resources.files("roomenv") / "data" / "room_stats.json"
    return json.loads(path.read_text())["nyuClass"]


def generatable_room_labels() -> list[str]:
    stats = room_statistics()
    return [r for r in labels.ROOM_LABELS if r in stats and r not in ("hallway", "staircase")]


@dataclass
class GeneratedHouse:
    scene: Scene
    #: material name -> (mesh in world frame, per-face object ids); "colour" holds furniture
    meshes: dict[str, tuple[trimesh.Trimesh, np.ndarray]] = field(default_factory=dict)
    #: the lights baked into the house when it is written (None: drawn unlit)
    lights: list | None = None


class HouseGenerator(RoomFurnishing):
    def __init__(self, seed: int, library: FurnitureLibrary | None = None):
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        #: the surfaces' materials have their own stream: the floor plan and the furnishing are the
        #: same whatever materials there are to choose from
        self.surface_rng = np.random.default_rng([self.seed, 13])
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
        self.rng.random(2)   # the two draws sets v2-v5 made here for materials: a seed's rooms stay where they were
        room = PlanRoom(len(self.rooms), label, tuple(round(v, 3) for v in rect), level, z, height,
                        materials.choose_room_surfaces(label, self.surface_rng))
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
    def generate(self) -> GeneratedHouse:
        self.plan()
        for room in self.rooms:
            self.furnish(room)
        return self._build()

    def _levels(self) -> list[Level]:
        """Each level's box: its rooms' extent, from its floor to its ceiling."""
        levels = []
        for level in sorted({r.level for r in self.rooms}):
            members = [r for r in self.rooms if r.level == level]
            lo = np.array([min(r.rect[0] for r in members), min(r.rect[1] for r in members),
                           members[0].floor_z])
            hi = np.array([max(r.rect[2] for r in members), max(r.rect[3] for r in members),
                           members[0].floor_z + members[0].height])
            levels.append(Level(level, Box(lo, hi)))
        return levels

    def _build(self) -> GeneratedHouse:
        scene_id = f"procedural_{self.seed:06d}"
        rooms, objects, levels = [], [], self._levels()
        arch: dict[str, list[tuple[trimesh.Trimesh, int]]] = {}
        for room in self.rooms:
            x0, y0, x1, y1 = room.rect
            box = Box([x0, y0, room.floor_z], [x1, y1, room.floor_z + room.height])
            rooms.append(Room(room.index, room.level, labels.ROOM_LABEL_CODES[room.label], room.label,
                              box, box.center.round(4), room.height,
                              floor_polygon=np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])))
            for raw, parts in self._room_shell(room):
                obj = self._object(len(objects), room.index, raw, trimesh.util.concatenate([m for m, _ in parts]))
                objects.append(obj)
                for mesh, material in parts:
                    arch.setdefault(material, []).append((mesh, obj.id))
        colour_parts, pictures, model_textures = [], {}, {}
        attributions = {}
        for p in self.placements:
            room = self.rooms[p.room]
            model = self._mesh(p)
            transform = trimesh.transformations.rotation_matrix(p.yaw, (0, 0, 1))
            transform[:3, 3] = (p.center[0], p.center[1], room.floor_z + p.z)
            obj = self._object(len(objects), p.room, p.label, None, placement=p)
            objects.append(obj)
            if p.label == "picture" and p.entry is None:
                mesh = _paint_picture(model.coloured, self.seed, obj.id).apply_transform(transform)
                pictures[f"picture_{obj.id:04d}"] = (mesh, np.full(len(mesh.faces), obj.id, dtype=np.int32))
            else:
                model.apply_transform(transform)
                if model.coloured is not None:
                    colour_parts.append((model.coloured, obj.id))
                for key, mesh in model.textured.items():
                    model_textures.setdefault(key, []).append((mesh, obj.id))
            if p.entry is not None:
                attributions[p.entry.key] = p.entry.attribution()
        for obj in objects:
            rooms[obj.room_id].object_ids.append(obj.id)
        portals = self._portals()
        scene_box = Box(np.min([lv.box.lo for lv in levels], axis=0), np.max([lv.box.hi for lv in levels], axis=0))
        scene = Scene(
            id=scene_id, levels=levels, rooms=rooms, objects=objects, portals=portals, box=scene_box,
            metadata={"source": "procedural", "generator_version": GENERATOR_VERSION, "seed": self.seed,
                      "furniture": "sweethome3d-furniture" if self.library and self.library.available
                      else "primitives",
                      "attributions": [attributions[k] for k in sorted(attributions)],
                      "textures": _texture_sources(arch, pictures.values(), model_textures)})
        meshes = {}
        for material in sorted(arch):
            meshes[material] = _merge(arch[material], uv_scale=materials.texture_scale(material))
        if colour_parts:
            meshes["colour"] = _merge(colour_parts)
        meshes.update(pictures)
        for i, key in enumerate(sorted(model_textures)):   # a model texture's faces, all its pieces, as one part
            meshes[f"model_texture_{i:03d}"] = _merge_textured(model_textures[key], key, self.library.texture(key))
        return GeneratedHouse(scene, meshes, scene_lights(scene) if bake_enabled() else None)

    def _portals(self) -> list[Portal]:
        """A portal per door (the opening's box, door height) and per staircase flight."""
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
        return portals

    def _object(self, index: int, room: int, label: str, mesh: trimesh.Trimesh | None,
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
        """Floor, ceiling and walls (with door and window openings) of a room: (label, [(mesh,
        material)]) each; walls with a wainscot are two meshes, the band below WAINSCOT_HEIGHT apart.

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
        pieces, band = [], []
        surfaces = room.surfaces
        cut = materials.WAINSCOT_HEIGHT if surfaces.wainscot else None
        for axis, coord, s0, s1 in self._walls(room):
            inward = 1.0 if coord == (y0 if axis == "y" else x0) else -1.0
            openings = [o for o in self.openings
                        if o.axis == axis and abs(o.coord - coord) < 1e-6 and o.s0 < s1 and s0 < o.s1
                        and self.rooms[o.rooms[0]].level == room.level]
            cuts = sorted((o.s0, o.s1, *o.z_range) for o in openings)
            upper, lower = _wall_pieces(axis, coord + inward * WALL / 2, s0, s1, z, h, cuts, cut)
            pieces += upper
            band += lower
            inner = coord + inward * WALL
            for o in openings:
                if o.kind == "door":
                    a, b = sorted((coord, inner))
                    floor_parts.append(slab(o.s0, a, o.s1, b, z - 0.02) if axis == "y"
                                       else slab(a, o.s0, b, o.s1, z - 0.02))
        walls = [(trimesh.util.concatenate(pieces), surfaces.wall)]
        if band:   # the same wall object, its lower part in another material
            walls.append((trimesh.util.concatenate(band), surfaces.wainscot))
        return [("floor", [(trimesh.util.concatenate(floor_parts), surfaces.floor)]),
                ("ceiling", [(ceiling, surfaces.ceiling)]), ("wall", walls)]


def _texture_sources(arch, pictures, model_textures=()) -> list[dict]:
    """The image files the house's materials, pictures and furniture models use, each once, with
    package and licence."""
    sources = {}
    for key in model_textures:
        entry = furniture.texture_source(key)
        sources[entry["texture"]] = entry
    for material in arch:
        entry = materials.source(material)
        if entry is not None:
            sources[entry["texture"]] = entry
    for mesh, _ in pictures:
        entry = materials.painting_source(mesh.metadata["painting"])
        sources[entry["texture"]] = entry
    return [sources[name] for name in sorted(sources)]


def _paint_picture(mesh: trimesh.Trimesh, seed: int, index: int) -> trimesh.Trimesh:
    """A picture's box (its local frame, front facing -y) showing one of miniworld's paintings over
    its front, cropped to the frame's shape; which painting follows from the house's seed and the
    object's index alone (the layout's random stream is untouched)."""
    names = materials.paintings()
    name = names[int(np.random.default_rng([seed, index, 11]).integers(len(names)))]
    v = np.asarray(mesh.vertices)
    lo, hi = v.min(axis=0), v.max(axis=0)
    size = np.maximum(hi - lo, 1e-6)
    uv = np.stack([(v[:, 0] - lo[0]) / size[0], (hi[2] - v[:, 2]) / size[2]], axis=1)   # v = 0 at the top
    image = materials.painting(name, float(size[0] / size[2]))
    painted = trimesh.Trimesh(v, np.asarray(mesh.faces), process=False)
    painted.visual = trimesh.visual.TextureVisuals(uv=uv, material=trimesh.visual.material.SimpleMaterial(image=image))
    painted.metadata["painting"] = name
    return painted


def _wall_pieces(axis, coord, s0, s1, z, h, cuts, band_top=None):
    """(boxes above band_top, boxes below it) covering the wall from s0 to s1 except the openings
    ``cuts`` (s0, s1, z0, z1); a box that meets the floor or the ceiling reaches through its slab.
    Without ``band_top`` every box is in the first list."""
    upper, lower = [], []
    for a, b, bottom, top in solid_spans(s0, s1, h, cuts, min_size=1e-3):
        spans = [(bottom, top)]
        if band_top is not None and bottom < band_top < top:
            spans = [(bottom, band_top), (band_top, top)]
        for lo, hi in spans:
            below = band_top is not None and hi <= band_top
            lo = lo - 0.02 if lo <= 0.0 else lo   # through the floor slab
            hi = hi + 0.02 if hi >= h else hi     # through the ceiling slab
            length, height = b - a, hi - lo
            if axis == "y":
                box = trimesh.creation.box((length, WALL, height)).apply_translation(((a + b) / 2, coord, z + (lo + hi) / 2))
            else:
                box = trimesh.creation.box((WALL, length, height)).apply_translation((coord, (a + b) / 2, z + (lo + hi) / 2))
            (lower if below else upper).append(box)
    return upper, lower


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


def _merge_textured(parts: list[tuple[trimesh.Trimesh, int]], key: str, image) -> tuple[trimesh.Trimesh, np.ndarray]:
    """Concatenate meshes drawn with the model texture ``key`` (their own texture coordinates) with
    one vertex per face corner; returns (mesh, per-face object ids). The mesh is marked double-sided:
    a furniture model need not be closed, so its back faces may show."""
    vertices = np.concatenate([np.asarray(m.vertices)[np.asarray(m.faces)].reshape(-1, 3) for m, _ in parts])
    uv = np.concatenate([np.asarray(m.visual.uv)[np.asarray(m.faces)].reshape(-1, 2) for m, _ in parts])
    ids = np.concatenate([np.full(len(m.faces), obj_id, dtype=np.int32) for m, obj_id in parts])
    merged = trimesh.Trimesh(np.round(vertices, 5), np.arange(len(vertices)).reshape(-1, 3), process=False)
    merged.visual = trimesh.visual.TextureVisuals(uv=uv.astype(np.float32),
                                                  material=trimesh.visual.material.SimpleMaterial(image=image))
    merged.metadata.update(double_sided=True, texture=key)
    return merged, ids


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
