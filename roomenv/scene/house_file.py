"""Read and write Matterport3D ``.house`` files (``Matterport/data_organization.md``).

Every line is validated as it is read: a wrong field count, a non-number or an index that points
nowhere raises :class:`HouseFormatError` naming the file, the line number and the field.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from roomenv import labels
from roomenv.scene.model import Box, Level, Object, OrientedBox, Portal, Room, Scene
from roomenv.errors import MissingFileError, RoomenvError


class HouseFormatError(RoomenvError, ValueError):
    """A malformed ``.house`` file; the message names file, line and field."""


Z5 = ["0"] * 5
BOX = ["xlo", "ylo", "zlo", "xhi", "yhi", "zhi"]
#: Field names after the record letter, for every line type (zeros are padding fields).
FIELDS: dict[str, list[str]] = {
    "H": ["name", "label", "n_images", "n_panoramas", "n_vertices", "n_surfaces", "n_segments",
          "n_objects", "n_categories", "n_regions", "n_portals", "n_levels", *Z5, *BOX, *Z5],
    "L": ["level_index", "n_regions", "label", "px", "py", "pz", *BOX, *Z5],
    "R": ["region_index", "level_index", "0", "0", "label", "px", "py", "pz", *BOX, "height",
          "0", "0", "0", "0"],
    "P": ["portal_index", "region0_index", "region1_index", "label", *BOX, "0", "0", "0", "0"],
    "S": ["surface_index", "region_index", "0", "label", "px", "py", "pz", "nx", "ny", "nz", *BOX,
          *Z5],
    "V": ["vertex_index", "surface_index", "label", "px", "py", "pz", "nx", "ny", "nz", "0", "0",
          "0"],
    "C": ["category_index", "label_id", "label_name", "mpcat40_id", "mpcat40_name", *Z5],
    "O": ["object_index", "region_index", "category_index", "px", "py", "pz", "a0x", "a0y", "a0z",
          "a1x", "a1y", "a1z", "r0", "r1", "r2", *(["0"] * 8)],
    "E": ["segment_index", "object_index", "id", "area", "px", "py", "pz", *BOX, *Z5],
}
PANORAMA_FIELDS = ["name", "panorama_index", "region_index", "0", "px", "py", "pz", *Z5]
TEXT_FIELDS = {"name", "label", "label_name", "mpcat40_name"}
SKIPPED = {"I"}  # image records carry camera data roomenv does not use
MAX_COORDINATE = 10_000.0   # metres: |coordinate| beyond this is a corrupt file, not a building
MAX_ROOM_EXTENT = 1_000.0   # metres: the longest side of a region box
MAX_COUNT = 100_000_000     # header counts beyond this are corrupt
#: header count -> record type whose lines it counts (images, panoramas and segments are not all
#: kept in files trimmed for distribution, so their counts are not checked)
COUNTED = {"n_levels": "L", "n_regions": "R", "n_portals": "P", "n_surfaces": "S", "n_vertices": "V",
           "n_categories": "C", "n_objects": "O"}
#: record type -> its index field, which must be unique within the file
INDEXED = {"L": "level_index", "R": "region_index", "P": "portal_index", "S": "surface_index",
           "V": "vertex_index", "C": "category_index", "O": "object_index", "E": "segment_index"}


class _Line:
    """One parsed record with typed access that reports errors with file, line and field."""

    def __init__(self, path: str, number: int, kind: str, values: list[str], names: list[str]):
        self.path, self.number, self.kind = path, number, kind
        self.values = dict(zip(names, values))

    def error(self, message: str) -> HouseFormatError:
        return HouseFormatError(f"{self.path}:{self.number}: {self.kind} line: {message}")

    def text(self, name: str) -> str:
        return self.values[name].replace("#", " ")

    def int(self, name: str) -> int:
        try:
            return int(self.values[name])
        except ValueError:
            raise self.error(f"field {name!r} is not an integer: {self.values[name]!r}") from None

    def float(self, name: str) -> float:
        try:
            value = float(self.values[name])
        except ValueError:
            raise self.error(f"field {name!r} is not a number: {self.values[name]!r}") from None
        if not np.isfinite(value):
            raise self.error(f"field {name!r} is not finite: {self.values[name]!r}")
        if abs(value) > MAX_COORDINATE:
            raise self.error(f"field {name!r} = {self.values[name]} is implausible (|value| > {MAX_COORDINATE:g} m)")
        return value

    def count(self, name: str) -> int:
        value = self.int(name)
        if not 0 <= value <= MAX_COUNT:
            raise self.error(f"field {name!r} = {value} is not a plausible count (0..{MAX_COUNT:,})")
        return value

    def vec(self, *names: str) -> np.ndarray:
        return np.array([self.float(n) for n in names])

    def box(self, max_extent: float | None = None) -> Box:
        lo, hi = self.vec("xlo", "ylo", "zlo"), self.vec("xhi", "yhi", "zhi")
        for axis, a, b in zip("xyz", lo, hi):
            if a > b:
                raise self.error(f"box {axis}lo = {a:g} is greater than {axis}hi = {b:g}")
            if max_extent is not None and b - a > max_extent:
                raise self.error(f"box is {b - a:g} m long along {axis}: implausible (> {max_extent:g} m)")
        return Box(lo, hi)


def _tokenize(path: str, text: str) -> list[_Line]:
    lines = text.splitlines()
    if not lines or lines[0].split()[:1] != ["ASCII"]:
        raise HouseFormatError(f"{path}:1: not a Matterport3D .house file (expected 'ASCII 1.1' header)")
    records = []
    for number, line in enumerate(lines[1:], start=2):
        tokens = line.split()
        if not tokens:
            continue
        kind, values = tokens[0], tokens[1:]
        if kind in SKIPPED:
            continue
        if kind not in FIELDS:
            raise HouseFormatError(f"{path}:{number}: unknown record type {kind!r}")
        names = FIELDS[kind]
        if kind == "P" and len(values) == len(PANORAMA_FIELDS):
            continue  # panorama record, not a portal
        if len(values) != len(names):
            raise HouseFormatError(
                f"{path}:{number}: {kind} line has {len(values)} fields, expected {len(names)} "
                f"({' '.join(names)})" + (" - truncated line?" if len(values) < len(names) else ""))
        records.append(_Line(path, number, kind, values, names))
    return records


def _check_header_counts(name: str, header: _Line, by_kind: dict[str, list[_Line]]):
    for field in FIELDS["H"]:
        if field.startswith("n_"):
            header.count(field)
    for field, kind in COUNTED.items():
        declared, found = header.count(field), len(by_kind[kind])
        if declared != found:
            raise HouseFormatError(
                f"{name}:{header.number}: H line field {field!r} = {declared}, but the file has {found} "
                f"{kind} line(s)" + (" - truncated file?" if found < declared else ""))


def _check_unique(lines: list[_Line], field: str):
    first: dict[int, int] = {}
    for line in lines:
        index = line.int(field)
        if index in first:
            raise line.error(f"field {field!r} = {index} repeats line {first[index]}")
        first[index] = line.number


def _check_index(line: _Line, name: str, value: int, known, allow_missing: bool = False):
    if allow_missing and value == -1:
        return
    if value not in known:
        raise line.error(f"field {name!r} = {value} points nowhere (known: {_summary(known)})")


def _summary(known) -> str:
    known = sorted(known)
    if not known:
        return "none"
    return f"{known[0]}..{known[-1]}" if len(known) > 5 else ", ".join(map(str, known))


def read_house(path: str | Path, text: str | None = None, scene_id: str | None = None,
               reassign_objects: bool = True) -> Scene:
    """Parse a ``.house`` file into a :class:`Scene` (no mesh paths are set)."""
    path = Path(path)
    if text is None:
        if not path.is_file():
            raise MissingFileError(f"house file not found: {path}")
        text = path.read_text(encoding="utf-8", errors="replace")
    name = str(path)
    records = _tokenize(name, text)
    by_kind: dict[str, list[_Line]] = {k: [] for k in FIELDS}
    for record in records:
        by_kind[record.kind].append(record)
    if len(by_kind["H"]) != 1:
        raise HouseFormatError(f"{name}: expected exactly one H line, found {len(by_kind['H'])}")
    header = by_kind["H"][0]
    _check_header_counts(name, header, by_kind)
    for kind, field in INDEXED.items():
        _check_unique(by_kind[kind], field)

    levels, rooms = _levels_and_rooms(by_kind)
    portals = _portals(by_kind, rooms)
    _floor_polygons(by_kind, rooms)
    objects = _objects(by_kind, rooms)

    reassigned = _reassign_objects(list(rooms.values()), objects) if reassign_objects else 0
    for obj in objects:
        if obj.room_id in rooms:
            rooms[obj.room_id].object_ids.append(obj.id)
    scene = Scene(
        id=scene_id or path.stem, levels=list(levels.values()), rooms=list(rooms.values()),
        objects=objects, portals=portals, box=header.box(),
        metadata={"source": "matterport3d", "house_file": name, "reassigned_objects": reassigned})
    return scene

def _levels_and_rooms(by_kind: dict) -> tuple[dict, dict]:
    """The L and R lines: levels and rooms by index, each room's level and region code checked."""
    levels = {}
    for line in by_kind["L"]:
        levels[line.int("level_index")] = Level(line.int("level_index"), line.box(), line.text("label"))
    rooms = {}
    for line in by_kind["R"]:
        level = line.int("level_index")
        _check_index(line, "level_index", level, levels)
        code = line.values["label"]
        if code not in labels.REGION_CODES:
            raise line.error(f"field 'label' is not a Matterport3D region code: {code!r}")
        rooms[line.int("region_index")] = Room(
            id=line.int("region_index"), level_id=level, region_code=code,
            label=labels.room_label_for_code(code), box=line.box(MAX_ROOM_EXTENT),
            position=line.vec("px", "py", "pz"), height=line.float("height"))
    return levels, rooms


def _portals(by_kind: dict, rooms: dict) -> list[Portal]:
    """The P lines, each naming two rooms."""
    portals = []
    for line in by_kind["P"]:
        r0, r1 = line.int("region0_index"), line.int("region1_index")
        _check_index(line, "region0_index", r0, rooms)
        _check_index(line, "region1_index", r1, rooms)
        portals.append(Portal(line.int("portal_index"), r0, r1, line.text("label"), line.box()))
    return portals


def _floor_polygons(by_kind: dict, rooms: dict) -> None:
    """The S and V lines: each room's first floor surface with 3 or more vertices, its polygon."""
    surfaces = {}
    for line in by_kind["S"]:
        region = line.int("region_index")
        _check_index(line, "region_index", region, rooms)
        surfaces[line.int("surface_index")] = (region, line.values["label"], [])
    for line in by_kind["V"]:
        surface = line.int("surface_index")
        _check_index(line, "surface_index", surface, surfaces)
        surfaces[surface][2].append(line.vec("px", "py"))
    for region, label, vertices in surfaces.values():
        if label == "F" and len(vertices) >= 3 and rooms[region].floor_polygon is None:
            rooms[region].floor_polygon = np.array(vertices)


def _objects(by_kind: dict, rooms: dict) -> list[Object]:
    """The C, O and E lines: each object's category, region and oriented box checked."""
    categories = labels.categories()
    house_categories = {}
    for line in by_kind["C"]:
        label_id = line.int("label_id")
        _check_index(line, "label_id", label_id, categories)
        line.int("mpcat40_id")
        house_categories[line.int("category_index")] = categories[label_id]
    objects = []
    for line in by_kind["O"]:
        region, category = line.int("region_index"), line.int("category_index")
        _check_index(line, "region_index", region, rooms, allow_missing=True)
        _check_index(line, "category_index", category, house_categories, allow_missing=True)
        cat = house_categories.get(category)
        radii = line.vec("r0", "r1", "r2")
        if np.any(radii < 0):
            raise line.error(f"fields 'r0 r1 r2' (box radii) must not be negative: {radii.tolist()}")
        obb = OrientedBox(line.vec("px", "py", "pz"), line.vec("a0x", "a0y", "a0z"),
                          line.vec("a1x", "a1y", "a1z"), radii)
        objects.append(Object(
            id=line.int("object_index"), room_id=region,
            category_index=cat.index if cat else -1, raw_category=cat.raw if cat else "unknown",
            nyu_class=cat.nyu_class if cat else None, mpcat40=cat.mpcat40 if cat else None, obb=obb))
    for line in by_kind["E"]:
        _check_index(line, "object_index", line.int("object_index"), {o.id for o in objects},
                     allow_missing=True)

    return objects


def _reassign_objects(rooms: list[Room], objects: list[Object]) -> int:
    """The paper's cleaning: an object outside its region's box moves to a region containing it.

    When several regions contain the object the smallest (by volume) wins. Returns the count moved.
    """
    by_id = {r.id: r for r in rooms}
    moved = 0
    for obj in objects:
        own = by_id.get(obj.room_id)
        if own is not None and own.box.contains(obj.position):
            continue
        containing = [r for r in rooms if r.box.contains(obj.position)]
        if containing:
            best = min(containing, key=lambda r: float(np.prod(r.box.size)))
            if best.id != obj.room_id:
                obj.room_id = best.id
                moved += 1
    return moved


def _fmt(value) -> str:
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, str):
        return value.replace(" ", "#")
    text = f"{float(value):.6g}"
    return "0" if text == "-0" else text


def _row(kind: str, *values) -> str:
    flat = []
    for value in values:
        if isinstance(value, np.ndarray):
            flat.extend(value.tolist())
        elif isinstance(value, (list, tuple)):
            flat.extend(value)
        else:
            flat.append(value)
    return " ".join([kind, *map(_fmt, flat)])


def write_house(scene: Scene, path: str | Path | None = None) -> str:
    """Serialise a Scene to ``.house`` text (and write it to ``path`` when given)."""
    used = sorted({o.category_index for o in scene.objects if o.category_index >= 0})
    cat_index = {c: i for i, c in enumerate(used)}
    categories = labels.categories()
    surfaces = [r for r in scene.rooms if r.floor_polygon is not None]
    n_vertices = sum(len(r.floor_polygon) for r in surfaces)
    box = scene.box or Box(np.min([r.box.lo for r in scene.rooms], axis=0),
                           np.max([r.box.hi for r in scene.rooms], axis=0))
    out = io.StringIO()
    out.write("ASCII 1.1\n")
    out.write(_row("H", "-", "-", 0, 0, n_vertices, len(surfaces), 0, len(scene.objects), len(used),
                   len(scene.rooms), len(scene.portals), len(scene.levels), [0] * 5, box.lo, box.hi,
                   [0] * 5) + "\n")
    for level in scene.levels:
        n = sum(r.level_id == level.id for r in scene.rooms)
        out.write(_row("L", level.id, n, level.label, level.box.center, level.box.lo, level.box.hi,
                       [0] * 5) + "\n")
    for room in scene.rooms:
        out.write(_row("R", room.id, room.level_id, 0, 0, room.region_code, room.position,
                       room.box.lo, room.box.hi, room.height, [0] * 4) + "\n")
    for portal in scene.portals:
        out.write(_row("P", portal.id, portal.room0, portal.room1, portal.label, portal.box.lo,
                       portal.box.hi, [0] * 4) + "\n")
    for index, room in enumerate(surfaces):
        z = room.floor_z
        center = np.append(room.floor_polygon.mean(axis=0), z)
        out.write(_row("S", index, room.id, 0, "F", center, [0, 0, 1], room.box.lo[:2], z,
                       room.box.hi[:2], z, [0] * 5) + "\n")
    vertex = 0
    for index, room in enumerate(surfaces):
        for xy in room.floor_polygon:
            out.write(_row("V", vertex, index, "F", xy, room.floor_z, [0, 0, 1], [0] * 3) + "\n")
            vertex += 1
    for i, c in enumerate(used):
        cat = categories[c]
        mp_name = labels.mpcat40_raw_names().get(cat.mpcat40_index, "unlabeled")
        out.write(_row("C", i, c, cat.raw, cat.mpcat40_index, mp_name, [0] * 5) + "\n")
    for obj in scene.objects:
        out.write(_row("O", obj.id, obj.room_id, cat_index.get(obj.category_index, -1),
                       obj.obb.center, obj.obb.axis0, obj.obb.axis1, obj.obb.radii, [0] * 8) + "\n")
    text = out.getvalue()
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text

