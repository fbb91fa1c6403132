"""Sweet Home 3D homes (``.sh3d`` zips or ``Home.xml`` files) imported into the habitat layout.

Geometry: Sweet Home 3D's units are centimetres with the plan's y pointing down; here x stays,
y flips (world y = -plan y) and z is up, in metres. Levels give elevations and heights; walls are
extruded with their thickness and height (round walls in 8 straight pieces), each side in its own
colour, with openings cut where doors and windows stand, and their baseboards along the sides that
have one (cut at doors); room polygons give floors, ceilings and region boxes; each piece of
furniture is its OBJ model (from the home's zip, a folder or a jar) turned by ``modelRotation``,
mirrored by ``modelMirrored``, scaled to ``width`` x ``depth`` x ``height``, turned by ``angle``
and set at ``x``, ``y``, ``elevation``, coloured by its ``color``, its ``<material>`` colours or the
model's own materials (its MTL files, and for names they do not define Java3D's default OBJ
materials - "white", "flblonde", "silver", ... - which most of the furniture catalog's models name
without any MTL; Sweet Home 3D's OBJ loader carries them, and they are read from Debian's jar).
Textures: a room's ``floorTexture``/``ceilingTexture`` and a wall's ``leftSideTexture``/
``rightSideTexture`` are mapped images, tiled every ``width`` x ``height`` cm (times ``scale``),
turned by ``angle`` and shifted by ``xOffset``/``yOffset`` as Sweet Home 3D does: floors and
ceilings in plan coordinates, walls along the wall from its start and up from its foot. A model
material's ``map_Kd`` image is mapped with the model's own texture coordinates (a part without
them, and a baseboard's texture, is drawn in the image's mean colour, as the built-in houses'
decimated furniture is). A texture set on a piece itself covers its model but its window panes,
laid as Sweet Home 3D lays it: across the piece's width and up its front, running on over its top,
in tiles of the texture's cm; a ``<material>``'s texture maps the model's own texture coordinates
(turned by its angle) where the part has them, and is laid the same way where it has not. Each
image becomes one textured part of the scene mesh (furniture faces keep their object's id), which
the renderer draws like a generated house's architecture. A colour attribute wins over a texture.
Each piece is one object, in the room whose polygon holds it on its level.

Names: rooms through :func:`roomenv.labels.map_room_name`, objects through
:func:`roomenv.labels.map_object_names`; unnamed rooms, outdoor spaces and names that map to no
room label stay unlabelled (out of the accuracy). :func:`import_home` returns a summary of what was
kept and dropped, with reasons.
"""

from __future__ import annotations

import functools
import io
import math
import re
import sys
import tempfile
import warnings
import xml.etree.ElementTree as ET
import zipfile
import zlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
import trimesh
from PIL import Image, UnidentifiedImageError

from roomenv import labels
from roomenv.errors import MissingFileError, RoomenvError
from roomenv.name_mapping import NameMapper, place_room_name
from roomenv.scene.mesh import MAX_TEXTURE_SIZE, mean_colour
from roomenv.scene.model import Box, Level, Object, OrientedBox, Room, Scene

#: where setup.sh unpacks Debian's sweethome3d.jar (the examples and their models)
JAR_NAME = "sweethome3d.jar"
EXAMPLES = "com/eteks/sweethome3d/io/resources/examples/"
WALL_COLOR = (235, 232, 225, 255)
FLOOR_COLOR = (180, 160, 130, 255)
CEILING_COLOR = (250, 250, 250, 255)


class HomeFormatError(RoomenvError, ValueError):
    """A Sweet Home 3D file that cannot be imported; the message names the file and element."""


def debian_jar() -> Path | None:
    """Debian's sweethome3d.jar: installed by the package, or unpacked by setup.sh into the venv."""
    for path in (Path("/usr/share/sweethome3d") / JAR_NAME, Path(sys.prefix) / "share" / "sweethome3d" / JAR_NAME):
        if path.is_file():
            return path
    return None


#: the one MTL file a model is loaded with (trimesh reads a single ``mtllib``): defaults, then the model's own
MATERIAL_LIBRARY = "roomenv_materials.mtl"
#: a model's groups so named are glass, which a piece's texture does not cover (Sweet Home 3D's prefix)
WINDOW_PANE_PREFIX = "sweethome3d_window_pane"
#: Sweet Home 3D's OBJ loader, whose string constants hold Java3D's default OBJ material library
OBJ_LOADER_CLASS = "com/eteks/sweethome3d/j3d/OBJLoader.class"
#: bytes after the tag of each constant-pool entry of a Java class file, but UTF-8 strings (JVM spec 4.4)
_CONSTANT_SIZES = {3: 4, 4: 4, 5: 8, 6: 8, 7: 2, 8: 2, 9: 4, 10: 4, 11: 4, 12: 4, 15: 3, 16: 2, 17: 4, 18: 4,
                   19: 2, 20: 2}


def class_strings(data: bytes) -> list[bytes]:
    """The UTF-8 constants of a Java class file; [] where it is not one or is cut short."""
    if data[:4] != b"\xca\xfe\xba\xbe" or len(data) < 10:
        return []
    count, offset, index, strings = int.from_bytes(data[8:10], "big"), 10, 1, []
    while index < count:
        if offset >= len(data):
            return []
        tag = data[offset]
        if tag == 1:
            length = int.from_bytes(data[offset + 1:offset + 3], "big")
            strings.append(data[offset + 3:offset + 3 + length])
            offset += 3 + length
        elif tag in _CONSTANT_SIZES:
            offset += 1 + _CONSTANT_SIZES[tag]
        else:
            return []
        index += 2 if tag in (5, 6) else 1   # longs and doubles take two entries
    return strings


def default_materials(class_file: bytes | None) -> bytes:
    """Java3D's default OBJ materials (an MTL text) from Sweet Home 3D's OBJ loader class; b"" without it."""
    texts = [text for text in class_strings(class_file or b"") if text.startswith(b"newmtl ")]
    return max(texts, key=len, default=b"")


class Resources:
    """Model files by their path in Home.xml, looked up in zips (a .sh3d, a jar) and folders."""

    def __init__(self, sources):
        self.sources, self._defaults = [], None
        self.images: dict[str, Image.Image | str] = {}   # texture images read so far (or why not)
        for source in sources:
            source = Path(source)
            if source.is_dir():
                self.sources.append(source)
            elif source.is_file() and zipfile.is_zipfile(source):
                self.sources.append(zipfile.ZipFile(source))
            else:
                raise MissingFileError(f"resources not found (a folder, a jar or a .sh3d zip): {source}")

    def close(self):
        for source in self.sources:
            if isinstance(source, zipfile.ZipFile):
                source.close()

    def default_materials(self) -> bytes:
        """Java3D's default OBJ materials, from these resources' jar or else Debian's (b"": neither)."""
        if self._defaults is None:
            data = self.read(OBJ_LOADER_CLASS)
            if data is None and debian_jar() is not None:
                with zipfile.ZipFile(debian_jar()) as jar:
                    data = jar.read(OBJ_LOADER_CLASS) if OBJ_LOADER_CLASS in jar.namelist() else None
            self._defaults = default_materials(data)
        return self._defaults

    def read(self, name: str) -> bytes | None:
        for source in self.sources:
            if isinstance(source, zipfile.ZipFile):
                try:
                    return source.read(name)
                except KeyError:
                    continue
            else:
                inside = _inside_folder(source, name)
                if inside is not None and inside.is_file():
                    return inside.read_bytes()
        return None


def _inside_folder(folder: Path, name: str) -> Path | None:
    """``folder / name`` when that file lies inside ``folder`` (links resolved), else None: a home's
    model or texture path never reads outside the folder it comes from (``../x``, ``/etc/x``)."""
    if not name or Path(name).is_absolute():
        return None
    root = folder.resolve()
    try:
        target = (root / name).resolve()
    except (OSError, RuntimeError, ValueError):
        return None
    return target if target.is_relative_to(root) and target != root else None


# ---------------------------------------------------------------------- parsing
@dataclass
class Piece:
    name: str
    model: str
    x: float
    y: float
    elevation: float
    angle: float
    width: float
    depth: float
    height: float
    level: str | None
    door_or_window: bool
    color: int | None = None
    materials: dict = field(default_factory=dict)
    mirrored: bool = False
    model_rotation: np.ndarray | None = None
    creator: str = ""
    #: the piece's own <texture> (Sweet Home 3D's "Modify furniture > Texture"), and its <material>s'
    texture: ET.Element | None = None
    material_textures: dict = field(default_factory=dict)


def _positive(element, name: str, where: str, default=None) -> float:
    """``_float`` for a size that must be above zero (a level's height, the home's wall height)."""
    number = _float(element, name, where, default)
    if number <= 0:
        what = f"<{element.tag}> {element.get('name')!r}" if element.get("name") else f"<{element.tag}>"
        raise HomeFormatError(f"{where}: {what} attribute {name!r} = {number:g} must be above zero")
    return number


def _float(element, name: str, where: str, default=None) -> float:
    value = element.get(name)
    if value is None:
        if default is None:
            raise HomeFormatError(f"{where}: <{element.tag}> has no {name!r} attribute")
        return float(default)
    try:
        number = float(value)
    except ValueError:
        raise HomeFormatError(f"{where}: <{element.tag}> attribute {name!r} = {value!r} is not a number") from None
    if not math.isfinite(number) or abs(number) > 1e6:
        raise HomeFormatError(f"{where}: <{element.tag}> attribute {name!r} = {value!r} is out of range")
    return number


def _color(element, name: str, where: str) -> int | None:
    """An ARGB hex attribute ("FF00376B") as an int, None when absent."""
    value = element.get(name)
    if value is None:
        return None
    try:
        return int(value, 16)
    except ValueError:
        raise HomeFormatError(f"{where}: <{element.tag}> attribute {name!r} = {value!r} is not an ARGB hex colour") from None


def _rotation(element, where: str) -> np.ndarray | None:
    """``modelRotation``: 9 numbers, a 3x3 matrix row by row."""
    value = element.get("modelRotation")
    if not value:
        return None
    try:
        rotation = np.array([float(v) for v in value.split()]).reshape(3, 3)
    except ValueError:
        raise HomeFormatError(f"{where}: <{element.tag}> attribute 'modelRotation' = {value!r} is not 9 numbers") from None
    if not np.isfinite(rotation).all() or np.abs(rotation).max() > 1e3:
        raise HomeFormatError(f"{where}: <{element.tag}> {element.get('name', '')!r} attribute 'modelRotation' = "
                              f"{value!r} holds a NaN, infinite or implausible number")
    return rotation


def read_home_xml(path: Path) -> tuple[ET.Element, Resources, str]:
    """(the <home> element, the resources its model paths resolve against, a name for messages)."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"Sweet Home 3D file not found: {path}")
    data = path.read_bytes()
    if zipfile.is_zipfile(path):
        try:
            with zipfile.ZipFile(path) as archive:
                if "Home.xml" not in archive.namelist():
                    raise HomeFormatError(f"{path}: no Home.xml in this .sh3d file (saved by Sweet Home 3D before 5.3?)")
                text = archive.read("Home.xml")
        except (zipfile.BadZipFile, zlib.error, EOFError) as error:
            raise HomeFormatError(f"{path}: a damaged .sh3d archive, its Home.xml cannot be read ({error})") from None
        where, sources = f"{path}!Home.xml", [path]
    elif data[:4] == b"PK\x03\x04":
        raise HomeFormatError(f"{path}: a damaged .sh3d archive (a zip whose directory cannot be read)")
    else:
        text, where, sources = data, str(path), []
    try:
        root = ET.fromstring(text)
    except ET.ParseError as error:
        raise HomeFormatError(f"{where}:{error.position[0]}: not valid XML ({error})") from None
    if root.tag != "home":
        raise HomeFormatError(f"{where}: the root element is <{root.tag}>, not <home>")
    return root, sources, where


#: furniture groups nested deeper than this are refused (Sweet Home 3D's own homes nest a few)
MAX_GROUP_DEPTH = 64


def _pieces(element, where: str, level=None, depth: int = 0) -> list[Piece]:
    out = []
    for child in element:
        if child.tag == "furnitureGroup":
            if depth >= MAX_GROUP_DEPTH:
                raise HomeFormatError(f"{where}: <furnitureGroup> {child.get('name', '')!r} is nested more than "
                                      f"{MAX_GROUP_DEPTH} groups deep")
            out += _pieces(child, where, child.get("level", level), depth + 1)
        elif child.tag in ("pieceOfFurniture", "doorOrWindow", "light"):
            if child.get("visible") == "false":
                continue
            out.append(Piece(
                child.get("name", ""), child.get("model", ""), _float(child, "x", where), _float(child, "y", where),
                _float(child, "elevation", where, 0.0), _float(child, "angle", where, 0.0),
                _float(child, "width", where), _float(child, "depth", where), _float(child, "height", where),
                child.get("level", level), child.tag == "doorOrWindow", _color(child, "color", where),
                {m.get("name"): _color(m, "color", where) for m in child.findall("material") if m.get("color")},
                child.get("modelMirrored") == "true",
                _rotation(child, where),
                child.get("creator", ""),
                child.find("texture"),
                {m.get("name"): m.find("texture") for m in child.findall("material")
                 if m.find("texture") is not None and not m.get("color")}))
    return out


# ---------------------------------------------------------------------- geometry
def _world(points) -> np.ndarray:
    """Plan centimetres (y down) -> world metres (y up)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2) / 100.0
    return np.column_stack([points[:, 0], -points[:, 1]])


def _colored(mesh: trimesh.Trimesh, rgba) -> trimesh.Trimesh:
    mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=np.tile(np.array(rgba, np.uint8), (len(mesh.vertices), 1)))
    return mesh


def _argb(value: int) -> tuple[int, int, int, int]:
    return ((value >> 16) & 255, (value >> 8) & 255, value & 255, 255)


def _texture_image(name: str, resources: Resources, notes: Counter, what: str) -> Image.Image | None:
    """A texture image from the resources, in RGB and at most MAX_TEXTURE_SIZE pixels a side, read
    once per import however many surfaces and pieces use it; None, with a note, where it is missing
    or unreadable."""
    if name not in resources.images:
        resources.images[name] = _decode_texture(resources.read(name))
    image = resources.images[name]
    if isinstance(image, str):
        notes[f"{what}: texture image {name!r} {image}: drawn in its colour"] += 1
        return None
    return image


def _decode_texture(data: bytes | None) -> Image.Image | str:
    """The image of a texture file, or why there is none ("not found in the resources", "cannot be
    read (its error)")."""
    if data is None:
        return "not found in the resources"
    try:
        with Image.open(io.BytesIO(data)) as image:
            image = image.convert("RGB")
            if max(image.size) > MAX_TEXTURE_SIZE:
                image.thumbnail((MAX_TEXTURE_SIZE, MAX_TEXTURE_SIZE))
    except (OSError, ValueError, UnidentifiedImageError, Image.DecompressionBombError) as error:
        return f"cannot be read ({type(error).__name__})"
    return image


def _image_colour(name: str, resources: Resources, notes: Counter, what: str) -> tuple | None:
    """The mean colour of a texture image in the resources (as the built-in furniture's textured
    parts get theirs); None, with a note, where it is missing or unreadable."""
    image = _texture_image(name, resources, notes, what)
    return None if image is None else mean_colour(image)


@dataclass
class SurfaceTexture:
    """A surface's texture image, tiled every ``width`` x ``height`` cm, turned by ``angle``
    (radians) and shifted by ``offset`` (fractions of a tile), as Sweet Home 3D's HomeTexture."""
    name: str
    image: Image.Image
    width: float
    height: float
    angle: float = 0.0
    offset: tuple[float, float] = (0.0, 0.0)

    @property
    def key(self) -> tuple:
        return (self.name, self.width, self.height, self.angle, self.offset)

    @functools.cached_property
    def mean_colour(self) -> tuple[int, int, int, int]:
        return mean_colour(self.image)

    def turned(self, uv: np.ndarray) -> np.ndarray:
        """A model's own texture coordinates under this texture: turned by its angle, not scaled."""
        cos, sin = math.cos(self.angle), math.sin(self.angle)
        return np.column_stack([cos * uv[:, 0] + sin * uv[:, 1], -sin * uv[:, 0] + cos * uv[:, 1]]).astype(np.float32)

    def uv(self, across: np.ndarray, up: np.ndarray) -> np.ndarray:
        """Texture coordinates of surface points given in cm along the surface's two axes (the
        image's rows run down, so ``up`` counts against them)."""
        cos, sin = math.cos(self.angle), math.sin(self.angle)
        u = (cos * across + sin * up) / self.width + self.offset[0]
        v = (-sin * across + cos * up) / self.height + self.offset[1]
        return np.column_stack([u, -v]).astype(np.float32)


def _surface_paint(element, surface: str, resources: Resources, where: str, notes: Counter,
                   default: int) -> tuple | SurfaceTexture:
    """How a room's or wall side's surface (``surface``: floor, ceiling, leftSide, rightSide) is
    drawn: its ``<surface>Color`` (RGBA), else its ``<texture attribute='<surface>Texture'>``
    image, else ``default`` (ARGB)."""
    color = _color(element, f"{surface}Color", where)
    if color is not None:
        return _argb(color)
    for texture in element.findall("texture"):
        if texture.get("attribute") == f"{surface}Texture" and texture.get("image"):
            paint = _texture_paint(texture, resources, where, notes, f"<{element.tag}> {surface}Texture")
            if paint is not None:
                return paint
    return _argb(default)


def _texture_paint(texture, resources: Resources, where: str, notes: Counter, what: str) -> tuple | SurfaceTexture | None:
    """A ``<texture>`` element as its tiled image; its image's mean colour where its tile has no
    size; None, with a note, where its image is missing or unreadable."""
    image = _texture_image(texture.get("image", ""), resources, notes, what)
    if image is None:
        return None
    scale = _float(texture, "scale", where, 1.0)
    width, height = (_float(texture, name, where, 100.0) * scale for name in ("width", "height"))
    if width <= 0 or height <= 0:
        notes[f"{what} {texture.get('image')!r} has a tile of {width:g} x {height:g} cm: "
              "drawn in its mean colour"] += 1
        return mean_colour(image)
    return SurfaceTexture(texture.get("image"), image, width, height, _float(texture, "angle", where, 0.0),
                          (_float(texture, "xOffset", where, 0.0), _float(texture, "yOffset", where, 0.0)))


def _paint_colour(paint: tuple | SurfaceTexture) -> tuple:
    """A paint as one RGBA colour: a texture's is its image's mean colour."""
    return paint.mean_colour if isinstance(paint, SurfaceTexture) else paint


class TexturedParts:
    """The faces drawn with texture images, one mesh per image (and tiling): textured floors,
    ceilings and wall sides (object id -1) and textured furniture parts (their object's id)."""

    def __init__(self):
        self.groups: dict[tuple, tuple[Image.Image, dict, list]] = {}

    def add(self, key: tuple, image: Image.Image, info: dict, mesh: trimesh.Trimesh, uv: np.ndarray,
            object_id: int = -1):
        """``mesh``'s faces, with ``uv`` per vertex, drawn in ``image``; ``info`` describes it in the summary."""
        self.groups.setdefault(key, (image, info, []))[2].append(
            (np.asarray(mesh.vertices), np.asarray(mesh.faces), np.asarray(uv, np.float32),
             np.full(len(mesh.faces), object_id, dtype=np.int32)))

    def add_surface(self, texture: SurfaceTexture, mesh: trimesh.Trimesh, uv: np.ndarray, object_id: int = -1):
        self.add(texture.key, texture.image, {"image": texture.name,
                                              "tile_cm": [round(texture.width, 2), round(texture.height, 2)]},
                 mesh, uv, object_id)

    def summary(self) -> list[dict]:
        """What the import summary says of each mapped texture: its image, tile and faces."""
        return [{**info, "faces": sum(len(faces) for _, faces, _, _ in pieces)}
                for _, info, pieces in self.groups.values()]

    def meshes(self) -> list[tuple[trimesh.Trimesh, np.ndarray]]:
        """(mesh with its texture, object id per face) per image."""
        out = []
        for image, _, pieces in self.groups.values():
            offsets = np.cumsum([0] + [len(vertices) for vertices, _, _, _ in pieces[:-1]])
            mesh = trimesh.Trimesh(np.concatenate([vertices for vertices, _, _, _ in pieces]),
                                   np.concatenate([faces + offset for (_, faces, _, _), offset in zip(pieces, offsets)]),
                                   process=False)
            mesh.visual = trimesh.visual.TextureVisuals(uv=np.concatenate([uv for _, _, uv, _ in pieces]), image=image)
            out.append((mesh, np.concatenate([ids for _, _, _, ids in pieces])))
        return out


def _paint_polygon(mesh: trimesh.Trimesh | None, paint, textured: TexturedParts) -> trimesh.Trimesh | None:
    """A floor or ceiling in its colour (returned), or into ``textured`` tiled in plan coordinates."""
    if mesh is None or not isinstance(paint, SurfaceTexture):
        return None if mesh is None else _colored(mesh, paint)
    vertices = np.asarray(mesh.vertices)
    textured.add_surface(paint, mesh, paint.uv(vertices[:, 0] * 100, vertices[:, 1] * 100))
    return None


def _texture_maps(library: bytes) -> dict[str, str]:
    """Material name -> its ``map_Kd`` image (the last word of the line: options come first; a
    Windows path's backslashes become slashes, as the model's resources are named)."""
    maps, material = {}, None
    for line in library.decode("latin-1").splitlines():
        words = line.split()
        if len(words) >= 2 and words[0] == "newmtl":
            material = line.split(None, 1)[1].strip()
        elif len(words) >= 2 and words[0] == "map_Kd" and material is not None:
            maps[material] = words[-1].replace("\\", "/")   # a path written on Windows
    return maps


def _wall_pieces(wall, openings) -> list[trimesh.Trimesh]:
    """A straight wall as boxes, with the openings (t0, t1, z0, z1 along the wall, cm) cut out."""
    x0, y0, x1, y1, thickness, height, z_base = wall
    length = math.hypot(x1 - x0, y1 - y0)
    if length < 1e-6:
        return []
    cuts = sorted((max(0, a), min(length, b), lo, hi) for a, b, lo, hi in openings if b > 0 and a < length)
    spans, t = [], 0.0   # (t0, t1, z0, z1) solid boxes
    for a, b, lo, hi in cuts:
        if a > t:
            spans.append((t, a, 0.0, height))
        spans += [(max(a, t), b, 0.0, lo), (max(a, t), b, hi, height)]
        t = max(t, b)
    if t < length:
        spans.append((t, length, 0.0, height))
    angle = math.atan2(-(y1 - y0), x1 - x0)   # in the world frame (y flipped)
    start = _world([[x0, y0]])[0]
    boxes = []
    for a, b, lo, hi in spans:
        if b - a < 0.5 or hi - lo < 0.5:
            continue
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


def _model_mesh(piece: Piece, resources: Resources, notes: Counter, where: str) -> tuple[trimesh.Trimesh | None, list]:
    """The piece's model in the world frame: (its coloured parts as one mesh, None if there are none;
    its textured parts, each a mesh with its texture visuals and ``metadata['texture']``). A missing
    or unreadable model is a grey box, with a counted note."""
    data = resources.read(piece.model) if piece.model else None
    if data is None:
        notes[f"model {piece.model!r} not found in the resources (piece {piece.name!r}): drawn as a box" if piece.model
              else f"piece {piece.name!r} names no model: drawn as a box"] += 1
        mesh = trimesh.creation.box([1.0, 1.0, 1.0])
        mesh.apply_translation([0, 0.5, 0])   # model frame: y up, bottom at 0
        parts = [_colored(mesh, (150, 150, 150, 255))]
    else:
        parts = _load_obj(piece, data, resources, notes, where)
    vertices = np.concatenate([p.vertices for p in parts])
    if piece.model_rotation is not None:
        vertices = vertices @ piece.model_rotation.T
    lo, hi = vertices.min(0), vertices.max(0)
    size = np.maximum(hi - lo, 1e-9)
    scale = np.array([piece.width, piece.height, piece.depth]) / size / 100.0
    local = (vertices - [(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2]) * scale   # metres, model frame
    if piece.mirrored:
        local[:, 0] *= -1
    # model x -> plan x, model z -> plan y (down), model y -> up; then the plan angle
    cos, sin = math.cos(piece.angle), math.sin(piece.angle)
    plan_x = piece.x / 100 + local[:, 0] * cos - local[:, 2] * sin
    plan_y = piece.y / 100 + local[:, 0] * sin + local[:, 2] * cos
    world = np.column_stack([plan_x, -plan_y, local[:, 1]])
    coloured, textured, start = [], [], 0
    for part in parts:
        part_world = world[start:start + len(part.vertices)]
        start += len(part.vertices)
        # the plan -> world y flip mirrors the model (a mirrored one twice): keep faces outward
        faces = np.asarray(part.faces) if piece.mirrored else np.asarray(part.faces)[:, ::-1]
        mesh = trimesh.Trimesh(part_world, faces, process=False)
        if "texture" in part.metadata:
            mesh.visual = trimesh.visual.TextureVisuals(uv=part.visual.uv, image=part.visual.material.image)
            mesh.metadata["texture"] = part.metadata["texture"]
            textured.append(mesh)
        else:
            mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=np.asarray(part.visual.vertex_colors,
                                                                                     dtype=np.uint8))
            coloured.append(mesh)
    return (trimesh.util.concatenate(coloured) if coloured else None), textured


def _load_obj(piece: Piece, data: bytes, resources: Resources, notes: Counter, where: str) -> list[trimesh.Trimesh]:
    """An OBJ model's parts, as Sweet Home 3D draws them: in the piece's colour; else in the piece's
    own texture (every part but window panes); else in its ``<material>``'s colour or texture; else
    in the model's materials (its MTL files first, then Java3D's defaults for the names they leave
    out). A textured part has ``metadata['texture']``: a model material's ``map_Kd`` image path,
    mapped with the part's texture coordinates (a part without them gets the image's mean colour),
    or a home's :class:`SurfaceTexture` (see :func:`_home_texture_uv`)."""
    folder = piece.model.rsplit("/", 1)[0] if "/" in piece.model else ""
    lines = data.decode("latin-1").splitlines()
    libraries = [resources.default_materials()]   # first, so that the model's own definitions win
    for line in lines:
        if line.startswith("mtllib"):
            for name in line.replace("\\", "/").split()[1:]:   # a path written on Windows: backslashes
                mtl = resources.read(f"{folder}/{name}" if folder else name)
                if mtl is not None:
                    libraries.append(mtl)
    library = b"\n".join(text for text in libraries if text)
    textures = _texture_maps(library)
    used = {line.split(None, 1)[1].strip() for line in lines if line.startswith("usemtl ") and len(line.split()) > 1}
    defined = {name.decode("latin-1") for name in re.findall(rb"^newmtl[ \t]+(.+?)\s*$", library, re.M)}
    undefined = used - defined - set(piece.materials)
    if undefined and piece.color is None:
        notes[f"model {piece.model!r} uses materials no MTL defines ({', '.join(sorted(undefined))}): drawn grey"] += 1
    lines = ([f"mtllib {MATERIAL_LIBRARY}"] if library else []) + [line for line in lines if not line.startswith("mtllib")]
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "model.obj").write_bytes("\n".join(lines).encode("latin-1"))
        (Path(tmp) / MATERIAL_LIBRARY).write_bytes(library)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                # window panes keep their own look under a piece's texture: their group names say which they are
                loaded = trimesh.load(Path(tmp) / "model.obj", force="scene", process=False, skip_texture=True,
                                      split_groups=piece.texture is not None)
            except Exception as error:   # noqa: BLE001  (trimesh raises many kinds on bad models)
                notes[f"model {piece.model!r} cannot be read ({type(error).__name__}): drawn as a box"] += 1
                loaded = None
    if loaded is not None and not all(np.isfinite(g.vertices).all() for g in loaded.geometry.values()
                                      if isinstance(g, trimesh.Trimesh)):
        notes[f"model {piece.model!r} has NaN or infinite vertex coordinates: drawn as a box"] += 1
        loaded = None
    what = f"piece {piece.name!r}"
    piece_paint = (None if piece.texture is None or piece.color is not None
                   else _texture_paint(piece.texture, resources, where, notes, f"{what}'s texture"))
    material_paints = {}   # <material> name -> its texture's paint, read when a part uses it
    parts = []
    if loaded is not None:
        for name, geometry in loaded.geometry.items():
            if not isinstance(geometry, trimesh.Trimesh) or len(geometry.faces) == 0:
                continue
            material = getattr(getattr(geometry.visual, "material", None), "name", None) or name
            override = piece.color if piece.color is not None else piece.materials.get(material)
            mesh = trimesh.Trimesh(geometry.vertices, geometry.faces, process=False)
            uv = getattr(geometry.visual, "uv", None)
            uv = np.asarray(uv, np.float32) if uv is not None and len(uv) == len(mesh.vertices) else None
            paint = None
            if piece_paint is not None and not name.startswith(WINDOW_PANE_PREFIX):
                paint, uv = piece_paint, None   # the piece's texture ignores the model's coordinates
            elif override is None and material in piece.material_textures:
                if material not in material_paints:
                    material_paints[material] = _texture_paint(piece.material_textures[material], resources, where,
                                                               notes, f"{what}'s material {material!r}")
                paint = material_paints[material]
            if isinstance(paint, SurfaceTexture):
                mesh.visual = trimesh.visual.TextureVisuals(uv=None if uv is None else paint.turned(uv), image=paint.image)
                mesh.metadata["texture"] = paint
                parts.append(mesh)
                continue
            if paint is not None:   # a texture whose tile has no size: its mean colour
                rgba = paint
            elif override is not None:
                rgba = _argb(override)
            else:   # the texture mapped, or its mean colour without texture coordinates, or the MTL's colour
                path = textures.get(material)
                path = (f"{folder}/{path}" if folder else path) if path else None
                image = _texture_image(path, resources, notes, f"model {piece.model!r}") if path else None
                if image is not None and uv is not None:
                    mesh.visual = trimesh.visual.TextureVisuals(uv=uv, image=image)
                    mesh.metadata["texture"] = path
                    parts.append(mesh)
                    continue
                rgba = None if image is None else mean_colour(image)
                if rgba is None:
                    color = getattr(getattr(geometry.visual, "material", None), "main_color", None)
                    rgba = tuple(int(c) for c in color) if color is not None else (160, 160, 160, 255)
            parts.append(_colored(mesh, rgba))
    if not parts:
        mesh = trimesh.creation.box([1.0, 1.0, 1.0])
        mesh.apply_translation([0, 0.5, 0])
        parts = [_colored(mesh, (150, 150, 150, 255))]
    _home_texture_uv(piece, parts)
    return parts


def _home_texture_uv(piece: Piece, parts: list[trimesh.Trimesh]):
    """Texture coordinates for the parts a home's texture covers that have none of their own, as
    Sweet Home 3D generates them: the image is laid on the piece's front and runs on over its top,
    ``across`` the piece's width from its left and ``up`` its height from its bottom plus its depth
    from its front, in the piece's cm (the model's frame: x right, y up, z toward the front)."""
    pending = [part for part in parts if isinstance(part.metadata.get("texture"), SurfaceTexture)
               and part.visual.uv is None]
    if not pending:
        return
    vertices = np.concatenate([part.vertices for part in parts])
    lo, hi = vertices.min(0), vertices.max(0)
    scale = np.array([piece.width, piece.height, piece.depth]) / np.maximum(hi - lo, 1e-9)
    for part in pending:
        x, y, z = np.asarray(part.vertices).T
        across = (x - lo[0]) * scale[0]
        up = (y - lo[1]) * scale[1] + (hi[2] - z) * scale[2]
        part.visual.uv = part.metadata["texture"].uv(across, up)


# ---------------------------------------------------------------------- import
@dataclass
class ImportedHome:
    scene: Scene
    meshes: dict
    summary: dict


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
        objects, furniture = _import_furniture(pieces, levels, rooms, store, mappers, notes, textured, where)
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
    return ImportedHome(scene, _merged_meshes({"walls": walls, **surfaces}, furniture, textured), summary)


class HomeLevels:
    """A home's visible levels: (index, name, elevation, height in cm) by level id; elements on a
    hidden level are left out, elements naming a level the home lacks are refused."""

    def __init__(self, root, where: str):
        self.where = where
        wall_height = _positive(root, "wallHeight", where, 250.0)
        self.levels, self.hidden = {}, set()
        ids = [element.get("id") for element in root.findall("level")]
        twice = sorted({str(i) for i in ids if ids.count(i) > 1})
        if twice:
            raise HomeFormatError(f"{where}: <level> id {twice[0]!r} is given to {ids.count(twice[0])} levels "
                                  "(each level needs its own id)")
        for index, element in enumerate(root.findall("level")):
            if element.get("visible") == "false" or element.get("viewable") == "false":
                self.hidden.add(element.get("id"))
                continue
            self.levels[element.get("id")] = (len(self.levels), element.get("name", f"level {index}"),
                                              _float(element, "elevation", where, 0.0),
                                              _positive(element, "height", where, wall_height))
        if not self.levels:
            self.levels[None] = (0, "level 0", 0.0, wall_height)

    def of(self, element_level, what: str):
        """The level an element stands on, or None when that level is hidden."""
        if element_level in self.hidden:
            return None
        if element_level is None:   # a home without levels, or an element on the first one
            return min(self.levels.values())
        if element_level not in self.levels:
            raise HomeFormatError(f"{self.where}: {what} has level={element_level!r}, which the home does not define "
                                  f"(levels: {[k for k in self.levels if k]})")
        return self.levels[element_level]

    def boxes(self, rooms) -> list[Level]:
        """Each level that has rooms, boxed around them."""
        boxes = []
        for level_id, name, _, _ in sorted(self.levels.values()):
            own = [r for r in rooms if r.level_id == level_id]
            if own:
                boxes.append(Level(level_id, Box(np.min([r.box.lo for r in own], 0),
                                                 np.max([r.box.hi for r in own], 0)), name))
        return boxes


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


def _import_furniture(pieces: list[Piece], levels: HomeLevels, rooms: list[Room], resources: Resources,
                      mappers: dict, notes: Counter, textured: TexturedParts, where: str) -> tuple[list[Object], list[tuple[trimesh.Trimesh, int]]]:
    """(objects, (coloured mesh, object id) per object): one object per visible piece of furniture, in
    the room whose floor polygon on its level holds its centre (-1: none); its textured parts go into
    ``textured``."""
    polygons = [(room.id, room.level_id, shapely.Polygon(room.floor_polygon)) for room in rooms]
    objects, furniture = [], []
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
        for part in textured_parts:
            texture = part.metadata["texture"]
            if isinstance(texture, SurfaceTexture):
                textured.add_surface(texture, part, part.visual.uv, object_id)
            else:
                textured.add(("model", texture), part.visual.material.image, {"image": texture}, part, part.visual.uv,
                             object_id)
    return objects, furniture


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


def example_homes(jar: Path | None = None) -> list[tuple[str, bytes]]:
    """(name, Home.xml bytes) of the example homes in Debian's sweethome3d.jar."""
    jar = jar or debian_jar()
    if jar is None:
        raise MissingFileError("Debian's sweethome3d.jar is not here: run scripts/setup.sh (it fetches the package "
                               "with apt-get download) or install the sweethome3d package")
    with zipfile.ZipFile(jar) as archive:
        return [(Path(n).stem, archive.read(n)) for n in sorted(archive.namelist())
                if n.startswith(EXAMPLES) and n.endswith(".xml")]


def import_examples(out_dir: str | Path, embedding: bool = True) -> list[tuple[Path, dict]]:
    """Every example home of Debian's package, one habitat-layout scene each under ``out_dir``."""
    from roomenv.scene.mp3d import publish_scene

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
