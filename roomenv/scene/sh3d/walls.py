"""Walls and floors of an imported home: walls extruded with their thickness and height (round walls
in pieces), openings cut where doors and windows stand, each side painted, baseboards along the sides
that have them; room polygons as floors and ceilings."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import shapely
import trimesh

from roomenv.scene.sh3d.archive import HomeFormatError, HomeLevels, Piece, Resources, _color, _float, _world
from roomenv.scene.sh3d.materials import (SurfaceTexture, TexturedParts, _argb, _colored, _image_colour,
                                          _paint_colour, _surface_paint)
from roomenv.scene.wall_openings import solid_spans


def _wall_pieces(wall, openings) -> list[trimesh.Trimesh]:
    """A straight wall as boxes, with the openings (t0, t1, z0, z1 along the wall, cm) cut out."""
    x0, y0, x1, y1, thickness, height, z_base = wall
    length = math.hypot(x1 - x0, y1 - y0)
    if length < 1e-6:
        return []
    angle = math.atan2(-(y1 - y0), x1 - x0)   # in the world frame (y flipped)
    start = _world([[x0, y0]])[0]
    boxes = []
    for a, b, lo, hi in solid_spans(0.0, length, height, openings, min_size=0.5):
        extent = np.array([(b - a) / 100, thickness / 100, (hi - lo) / 100])
        center_local = np.array([(a + b) / 200, 0.0])
        rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
        center = start + rotation @ center_local
        transform = trimesh.transformations.rotation_matrix(angle, [0, 0, 1])
        transform[:3, 3] = [center[0], center[1], z_base / 100 + (lo + hi) / 200]
        boxes.append(trimesh.creation.box(extent, transform))
    return boxes


def _openings(wall, doors) -> list[tuple[float, float, float, float]]:
    """Where doors and windows of the wall's level cross it: (t0, t1, z0, z1) along the wall, cm."""
    x0, y0, x1, y1, thickness, height, _ = wall
    length = math.hypot(x1 - x0, y1 - y0)
    direction = np.array([x1 - x0, y1 - y0]) / max(length, 1e-9)
    normal = np.array([-direction[1], direction[0]])
    out = []
    for piece in doors:
        offset = np.array([piece.x - x0, piece.y - y0])
        along, across = float(offset @ direction), float(offset @ normal)
        half_along = abs(piece.width * math.cos(piece.angle - math.atan2(direction[1], direction[0]))) / 2 \
            + abs(piece.depth * math.sin(piece.angle - math.atan2(direction[1], direction[0]))) / 2
        if abs(across) <= thickness / 2 + piece.depth / 2 and -half_along < along < length + half_along:
            out.append((along - half_along, along + half_along, piece.elevation, piece.elevation + piece.height))
    return out


def _polygon_mesh(xy: np.ndarray, z: float, up: bool) -> trimesh.Trimesh | None:
    polygon = shapely.Polygon(xy)
    triangles = shapely.constrained_delaunay_triangles(polygon)
    vertices, faces = [], []
    for triangle in shapely.get_parts(triangles):
        corners = np.asarray(triangle.exterior.coords)[:3]
        base = len(vertices)
        (ax, ay), (bx, by) = corners[1] - corners[0], corners[2] - corners[0]
        ordered = corners if (ax * by - ay * bx > 0) == up else corners[::-1]
        vertices += [[x, y, z] for x, y in ordered]
        faces.append([base, base + 1, base + 2])
    if not faces:
        return None
    return trimesh.Trimesh(np.array(vertices), np.array(faces), process=False)


def _import_walls(root, where: str, levels: HomeLevels, pieces: list[Piece], resources: Resources,
                  notes: Counter, textured: TexturedParts) -> list[trimesh.Trimesh]:
    """Every visible <wall> as boxes, round walls in straight pieces, with openings cut where the
    doors and windows of its level stand: the coloured faces (returned) and the textured ones (into
    ``textured``)."""
    doors_by_level: dict[int, list[Piece]] = {}   # level index -> its doors and windows
    for piece in pieces:
        door_level = levels.of(piece.level, f"<doorOrWindow> {piece.name!r}") if piece.door_or_window else None
        if door_level is not None:
            doors_by_level.setdefault(door_level[0], []).append(piece)
    walls = []
    wall_height = _float(root, "wallHeight", where, 250.0)
    for number, element in enumerate(root.findall("wall")):
        level = levels.of(element.get("level"), f"<wall> {element.get('id', number)!r}")
        if level is None:
            continue
        height, thickness = _float(element, "height", where, wall_height), _float(element, "thickness", where, 10.0)
        if height <= 0 or thickness <= 0:
            notes[f"<wall> {element.get('id', number)!r} has height {height:g} and thickness {thickness:g} cm "
                  "(both must be above zero): dropped"] += 1
            continue
        wall = (_float(element, "xStart", where), _float(element, "yStart", where), _float(element, "xEnd", where),
                _float(element, "yEnd", where), thickness, height, level[2])
        left, right = (_surface_paint(element, side, resources, where, notes, 0xEBE8E1)
                       for side in ("leftSide", "rightSide"))
        boards = _baseboards(element, {"leftSide": left, "rightSide": right}, resources, where, notes)
        level_doors = doors_by_level.get(level[0], [])
        for segment in _arc_segments(wall, element, where):
            openings = _openings(segment, level_doors)
            for box in _wall_pieces(segment, openings):
                coloured = _two_sided(box, segment, left, right, textured)
                if coloured is not None:
                    walls.append(coloured)
            for side, thickness, height, rgba in boards:
                walls += [_colored(box, rgba) for box in _baseboard_pieces(segment, side, thickness, height, openings)]
    return walls


def _baseboards(element, side_colours: dict, resources: Resources, where: str, notes: Counter) -> list[tuple]:
    """A wall's ``<baseboard attribute='leftSideBaseboard'|'rightSideBaseboard'>`` children as
    (side, thickness, height, colour): its ``color``, else its texture's mean colour, else the
    colour (or texture's mean colour) of the wall side it stands against (as Sweet Home 3D draws a
    baseboard without one)."""
    boards = []
    for board in element.findall("baseboard"):
        side = {"leftSideBaseboard": "leftSide", "rightSideBaseboard": "rightSide"}.get(board.get("attribute"))
        if side is None:
            continue
        what = f"<baseboard> {board.get('attribute')}"
        thickness, height = _float(board, "thickness", where, 1.0), _float(board, "height", where, 7.0)
        if thickness <= 0 or height <= 0:
            continue
        color = _color(board, "color", where)
        rgba = None if color is None else _argb(color)
        texture = board.find("texture")
        if rgba is None and texture is not None and texture.get("image"):
            rgba = _image_colour(texture.get("image"), resources, notes, what)
        boards.append((side, thickness, height, rgba or _paint_colour(side_colours[side])))
    return boards


def _baseboard_pieces(segment, side: str, thickness: float, height: float, openings) -> list[trimesh.Trimesh]:
    """A baseboard along one side of a straight wall piece: a strip ``thickness`` deep against the
    wall's face and ``height`` high from its foot, cut where a door reaches down into it."""
    x0, y0, x1, y1, wall_thickness, _, z_base = segment
    length = math.hypot(x1 - x0, y1 - y0)
    if length < 1e-6:
        return []
    # the left side's normal in the plan (y down): the world's left normal (see _two_sided) with y flipped
    normal = np.array([y1 - y0, -(x1 - x0)]) / length * (1.0 if side == "leftSide" else -1.0)
    dx, dy = normal * (wall_thickness + thickness) / 2
    doors = [(a, b, 0.0, height) for a, b, lo, _ in openings if lo < height]
    return _wall_pieces((x0 + dx, y0 + dy, x1 + dx, y1 + dy, thickness, height, z_base), doors)


def _two_sided(box: trimesh.Trimesh, segment, left, right, textured: TexturedParts) -> trimesh.Trimesh | None:
    """A wall box painted as Sweet Home 3D splits a wall at its centre line: each face in the paint
    of the side its centre lies on. The left side is on the left walking from the wall's start to
    its end in the plan (whose y points down): in the world, the start-to-end direction turned 90
    degrees counter-clockwise. The coloured faces are returned (None: none are); a textured side's
    go into ``textured``, tiled along the wall from its start and up from the wall's foot."""
    x0, y0, x1, y1 = segment[:4]
    z_base = segment[6]
    box = box.copy()
    box.unmerge_vertices()   # every face its own vertices, so that vertex colours are face colours
    length = max(math.hypot(x1 - x0, y1 - y0), 1e-9)
    left_normal = np.array([y1 - y0, x1 - x0]) / length
    start = _world([[x0, y0]])[0]
    on_left = (box.triangles_center[:, :2] - start) @ left_normal > 0
    coloured = np.ones(len(box.faces), bool)
    for paint, faces in ((left, on_left), (right, ~on_left)):
        if isinstance(paint, SurfaceTexture) and faces.any():
            side = box.submesh([np.flatnonzero(faces)], append=True)
            vertices = np.asarray(side.vertices)
            along = (vertices[:, :2] - start) @ (np.array([x1 - x0, -(y1 - y0)]) / length)
            textured.add_surface(paint, side, paint.uv(along * 100, vertices[:, 2] * 100 - z_base))
            coloured &= ~faces
    if not coloured.any():
        return None
    if not coloured.all():
        box = box.submesh([np.flatnonzero(coloured)], append=True)
    colors = np.where(on_left[coloured][:, None], np.array(_paint_colour(left), np.uint8),
                      np.array(_paint_colour(right), np.uint8))
    box.visual = trimesh.visual.ColorVisuals(box, vertex_colors=np.repeat(colors, 3, axis=0))
    return box


def _arc_segments(wall, element, where):
    """A round wall (``arcExtent``) as 8 straight pieces along its arc; a straight wall as itself."""
    extent = element.get("arcExtent")
    if not extent:
        return [wall]
    x0, y0, x1, y1, thickness, height, base = wall
    arc = _float(element, "arcExtent", where)
    if abs(arc) >= 2 * math.pi - 1e-3:
        raise HomeFormatError(f"{where}: <wall> attribute 'arcExtent' = {extent!r} is a full circle or more "
                              "(a wall's arc lies between its two ends: |arcExtent| < 2 pi)")
    chord = math.hypot(x1 - x0, y1 - y0)
    if abs(arc) < 1e-3 or chord < 1e-6:
        return [wall]
    radius = chord / (2 * math.sin(abs(arc) / 2))
    mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    normal = np.array([-(y1 - y0), x1 - x0]) / chord
    center = mid + normal * math.copysign(radius * math.cos(arc / 2), arc)
    start, end = math.atan2(y0 - center[1], x0 - center[0]), math.atan2(y1 - center[1], x1 - center[0])
    sweep = (end - start + math.pi) % (2 * math.pi) - math.pi        # the short way round ...
    if abs(arc) > math.pi:
        sweep -= math.copysign(2 * math.pi, sweep)                   # ... unless the arc is the long way
    angles = start + np.linspace(0, sweep, 9)
    points = center + radius * np.column_stack([np.cos(angles), np.sin(angles)])
    return [(a[0], a[1], b[0], b[1], thickness, height, base) for a, b in zip(points[:-1], points[1:])]
