"""A whole home imported: rooms, walls and furniture into a :class:`~roomenv.scene.model.Scene` and
its mesh, names mapped onto roomenv's labels, and a summary of what was kept and dropped."""

from __future__ import annotations

import math
import tempfile
import warnings
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
import trimesh

from roomenv import labels
from roomenv.name_mapping import NameMapper, place_room_name
from roomenv.scene.light_bake import MAX_SPLIT_TRIANGLES, bake_enabled, scene_lights, split_long_triangles
from roomenv.scene.model import Box, Object, OrientedBox, Room, Scene
from roomenv.scene.mp3d import publish_scene
from roomenv.scene.sh3d.archive import (EXAMPLES, HomeFormatError, HomeLevels, Piece, Resources, _float, _pieces,
                                        _world, debian_jar, example_homes, read_home_xml)
from roomenv.scene.sh3d.materials import SurfaceTexture, TexturedParts, _paint_polygon, _surface_paint
from roomenv.scene.sh3d.models import _model_mesh
from roomenv.scene.sh3d.walls import _import_walls, _polygon_mesh


# ---------------------------------------------------------------------- import
@dataclass
class ImportedHome:
    scene: Scene
    meshes: dict
    summary: dict
    #: the lights baked into the home when it is written (its <light> pieces, daylight through its
    #: windows, a ceiling lamp in every room, as generated houses have; roomenv/scene/light_bake.py); None: unlit
    lights: list | None = None


def import_home(path: str | Path, resources=None, embedding: bool = True) -> ImportedHome:
    """A Sweet Home 3D home as a Scene and meshes (``write_generated`` writes the habitat layout)."""
    path = Path(path)
    root, sources, where = read_home_xml(path)
    extra = [resources] if resources is not None else ([debian_jar()] if debian_jar() else [])
    store = Resources([*sources, *extra])
    notes: Counter = Counter()
    levels = HomeLevels(root, where)
    pieces = _pieces(root, where)
    mappers = {space: NameMapper(space, embedding) for space in labels.LABEL_SPACES}
    textured = TexturedParts()
    try:
        rooms, surfaces, kept_rooms, dropped_rooms = _import_rooms(root, where, levels, store, notes, textured)
        walls = _import_walls(root, where, levels, pieces, store, notes, textured)
        objects, furniture, lamps = _import_furniture(pieces, levels, rooms, store, mappers, notes, textured, where)
    finally:
        store.close()
    if not rooms:
        raise HomeFormatError(f"{where}: no room with a valid polygon")
    for room in rooms:
        room.object_ids = [o.id for o in objects if o.room_id == room.id]
    scene_id = _scene_id(path)
    scene = Scene(scene_id, levels.boxes(rooms), rooms, objects, [], Box(np.min([r.box.lo for r in rooms], 0),
                                                                       np.max([r.box.hi for r in rooms], 0)),
                  metadata={"source": "sweethome3d", "sweethome3d_file": str(path),
                            **{k: root.find(f"property[@name='{k}']").get("value")
                               for k in ("Author", "Copyright", "License") if root.find(f"property[@name='{k}']") is not None}})
    for note, count in notes.items():
        warnings.warn(f"{where}: {note}" + (f" (x{count})" if count > 1 else ""), stacklevel=2)
    summary = {"home": str(path), "scene": scene_id,
               "rooms_kept": kept_rooms,
               "rooms_dropped": dropped_rooms,
               "objects": {space: m.report.to_dict() for space, m in mappers.items()},
               "textures": textured.summary(),
               "notes": {k: v for k, v in notes.items()}}
    meshes = _merged_meshes({"walls": walls, **surfaces}, furniture, textured)
    if not bake_enabled():
        return ImportedHome(scene, meshes, summary)
    return ImportedHome(scene, _split_for_bake(meshes), summary,
                        scene_lights(scene, [(objects[i], power) for i, power in lamps]))


def _split_for_bake(meshes: dict) -> dict:
    """The home's meshes split to the bake's resolution, all of them within one budget of
    MAX_SPLIT_TRIANGLES (a hostile home with many huge surfaces cannot exhaust memory)."""
    budget, split = MAX_SPLIT_TRIANGLES, {}
    for name, (mesh, ids) in meshes.items():
        split[name] = split_long_triangles(mesh, ids, max_triangles=max(budget, len(mesh.faces)))
        budget -= len(split[name][0].faces)
    return split


def _import_rooms(root, where: str, levels: HomeLevels, resources: Resources, notes: Counter,
                  textured: TexturedParts):
    """(rooms, their coloured floor and ceiling meshes, the rooms kept with their label rule, the
    rooms dropped with the reason): every <room> with a valid polygon becomes a Room, labelled or
    not; textured floors and ceilings go into ``textured``."""
    rooms, kept, dropped = [], [], []
    surfaces = {"floors": [], "ceilings": []}
    for number, element in enumerate(root.findall("room")):
        level = levels.of(element.get("level"), f"<room> #{number + 1} ({element.get('name', '')!r})")
        if level is None:
            continue
        points = [(_float(p, "x", where), _float(p, "y", where)) for p in element.findall("point")]
        name = element.get("name", "")
        if len(points) < 3:
            notes[f"<room> {name!r} has {len(points)} point(s) (a polygon needs 3): dropped"] += 1
            dropped.append({"name": name, "reason": "fewer than 3 points"})
            continue
        xy = _world(points)
        polygon = shapely.Polygon(xy)
        if not polygon.is_valid:
            notes[f"<room> {name!r}: its polygon crosses itself: dropped"] += 1
            dropped.append({"name": name, "reason": "self-intersecting polygon"})
            continue
        if polygon.exterior.is_ccw is False:
            xy = xy[::-1]
        level_id, _, elevation, height = level
        z0, z1 = elevation / 100, (elevation + height) / 100
        label, why = place_room_name(name)
        room_id = len(rooms)
        if label is None:
            dropped.append({"name": name, "reason": why})
        else:
            kept.append({"id": room_id, "name": name, "label": label, "rule": why})
        lo, hi = np.append(xy.min(0), z0), np.append(xy.max(0), z1)
        rooms.append(Room(room_id, level_id, labels.ROOM_LABEL_CODES.get(label, "-") if label else "-", label,
                          Box(lo, hi), np.append(xy.mean(0), z0), height / 100, floor_polygon=xy))
        for surface, z, default in (("floor", z0, 0xB4A082), ("ceiling", z1 - 0.001, 0xFAFAFA)):
            if element.get(f"{surface}Visible") != "false":
                paint = _surface_paint(element, surface, resources, where, notes, default)
                mesh = _paint_polygon(_polygon_mesh(xy, z, up=surface == "floor"), paint, textured)
                if mesh is not None:
                    surfaces[f"{surface}s"].append(mesh)
    return rooms, surfaces, kept, dropped


def _import_furniture(pieces: list[Piece], levels: HomeLevels, rooms: list[Room], resources: Resources,
                      mappers: dict, notes: Counter, textured: TexturedParts, where: str):
    """(objects, (coloured mesh, object id) per object, (object id, power 0-1) per <light>): one
    object per visible piece of furniture, in the room whose floor polygon on its level holds its
    centre (-1: none); its textured parts go into ``textured``."""
    polygons = [(room.id, room.level_id, shapely.Polygon(room.floor_polygon)) for room in rooms]
    objects, furniture, lamps = [], [], []
    for piece in pieces:
        level = levels.of(piece.level, f"<pieceOfFurniture> {piece.name!r}")
        if level is None:
            continue
        if min(piece.width, piece.depth, piece.height) <= 0:
            notes[f"piece {piece.name!r} has zero size or less (width {piece.width:g}, depth {piece.depth:g}, "
                  f"height {piece.height:g}): dropped"] += 1
            continue
        piece.elevation += level[2]
        mesh, textured_parts = _model_mesh(piece, resources, notes, where)
        center_xy = _world([[piece.x, piece.y]])[0]
        point = shapely.Point(center_xy)
        room_id = next((rid for rid, lid, poly in polygons if lid == level[0] and poly.covers(point)), -1)
        nyu, mpcat = mappers["nyuClass"](piece.name), mappers["mpcat40"](piece.name)
        object_id = len(objects)
        angle = -piece.angle
        axis0, axis1 = [math.cos(angle), math.sin(angle), 0.0], [-math.sin(angle), math.cos(angle), 0.0]
        radii = [piece.width / 200, piece.depth / 200, piece.height / 200]
        center = [center_xy[0], center_xy[1], piece.elevation / 100 + piece.height / 200]
        objects.append(Object(object_id, room_id, _category_index(nyu, mpcat), piece.name, nyu, mpcat,
                              OrientedBox(center, axis0, axis1, radii)))
        for part in [mesh, *textured_parts]:
            if part is not None:
                part.apply_translation([0, 0, piece.elevation / 100])
        if mesh is not None:
            furniture.append((mesh, object_id))
        if piece.power is not None:
            if not 0 <= piece.power <= 1:
                notes[f"<light> {piece.name!r} has power {piece.power:g} (Sweet Home 3D's is 0-1): taken as "
                      f"{min(max(piece.power, 0.0), 1.0):g}"] += 1
            lamps.append((object_id, min(max(piece.power, 0.0), 1.0)))
        for part in textured_parts:
            texture = part.metadata["texture"]
            if isinstance(texture, SurfaceTexture):
                textured.add_surface(texture, part, part.visual.uv, object_id)
            else:
                textured.add(("model", texture), part.visual.material.image, {"image": texture}, part, part.visual.uv,
                             object_id)
    return objects, furniture, lamps


def _merged_meshes(surfaces: dict, furniture, textured: TexturedParts) -> dict:
    """One mesh per kind (walls, floors, ceilings: object id -1 on every face), one per texture image
    (surfaces and furniture parts) and one for the coloured furniture, each furniture face carrying
    its object's id."""
    meshes = {}
    for name in ("walls", "floors", "ceilings"):
        if surfaces[name]:
            merged = trimesh.util.concatenate(surfaces[name])
            meshes[f"sh3d_{name}"] = (merged, np.full(len(merged.faces), -1, dtype=np.int32))
    for number, (mesh, ids) in enumerate(textured.meshes()):
        meshes[f"sh3d_texture_{number:02d}"] = (mesh, ids)
    if furniture:
        merged = trimesh.util.concatenate([mesh for mesh, _ in furniture])
        meshes["sh3d_furniture"] = (merged, np.concatenate([np.full(len(mesh.faces), object_id, dtype=np.int32)
                                                            for mesh, object_id in furniture]))
    return meshes


def _category_index(nyu: str | None, mpcat: str | None) -> int:
    """The category_mapping row written for an object (its labels come back when the .house is read)."""
    if nyu is not None and labels.has_category(nyu):
        return labels.category_for_label(nyu).index
    if mpcat is not None:
        rows = [c for c in labels.categories().values() if c.mpcat40 == mpcat]
        if rows:
            return rows[0].index
    return -1


def _scene_id(path: Path) -> str:
    stem = path.name
    for suffix in (".sh3d", ".xml"):
        if stem.lower().endswith(suffix):
            stem = stem[: -len(suffix)]
    return "sh3d_" + "".join(c if c.isalnum() else "_" for c in stem)


def summary_lines(summary: dict) -> list[str]:
    """The import summary for people: rooms kept and dropped (with reasons), object names mapped."""
    kept = ", ".join(f"{r['name']!r}->{r['label']}" for r in summary["rooms_kept"])
    dropped = Counter(r["reason"] for r in summary["rooms_dropped"])
    names = summary["objects"]["nyuClass"]
    mapped = Counter()
    for row in names["mapped"]:
        mapped[(row["name"], row["label"])] += row["count"]
    lines = [f"{summary['scene']}: {len(summary['rooms_kept'])} room(s) kept ({kept})",
             f"    rooms dropped: {len(summary['rooms_dropped'])}"
             + (" (" + ", ".join(f"{n} {why}" for why, n in dropped.items()) + ")" if dropped else ""),
             f"    object names (nyuClass): {names['n_mapped']} mapped, {names['n_dropped']} dropped"
             + (": " + ", ".join(f"{d['name']} x{d['count']}" for d in names["dropped"]) if names["dropped"] else ""),
             "    mapped: " + ", ".join(f"{n}->{label}" for (n, label) in sorted(mapped) if n.lower() != label)]
    if summary.get("textures"):
        lines.append(f"    textures mapped: {len(summary['textures'])} ("
                     + ", ".join(f"{t['image']!r} {t['tile_cm'][0]:g} x {t['tile_cm'][1]:g} cm on {t['faces']} faces"
                                 for t in summary["textures"]) + ")")
    return lines


def import_examples(out_dir: str | Path, embedding: bool = True) -> list[tuple[Path, dict]]:
    """Every example home of Debian's package, one habitat-layout scene each under ``out_dir``."""
    jar = debian_jar()
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, xml in example_homes(jar):
            path = Path(tmp) / f"{name}.xml"
            path.write_bytes(xml)
            home = import_home(path, jar, embedding)
            home.scene.metadata["sweethome3d_file"] = f"{jar}!{EXAMPLES}{name}.xml"
            results.append((publish_scene(home, out_dir), home.summary))
    return results
