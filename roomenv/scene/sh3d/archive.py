"""Reading a Sweet Home 3D home: its ``Home.xml`` and the resources beside it (a ``.sh3d`` zip, a folder
or Debian's jar), confined to where they come from; levels, and the pieces of furniture with
their checked attributes. Plan units are centimetres with y down; :func:`_world` makes metres, y up."""

from __future__ import annotations

import math
import sys
import xml.etree.ElementTree as ET
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image

from roomenv.errors import MissingFileError, RoomenvError
from roomenv.scene.model import Box, Level


#: where setup.sh unpacks Debian's sweethome3d.jar (the examples and their models)
JAR_NAME = "sweethome3d.jar"


EXAMPLES = "com/eteks/sweethome3d/io/resources/examples/"


class HomeFormatError(RoomenvError, ValueError):
    """A Sweet Home 3D file that cannot be imported; the message names the file and element."""


def debian_jar() -> Path | None:
    """Debian's sweethome3d.jar: installed by the package, or unpacked by setup.sh into the venv."""
    for path in (Path("/usr/share/sweethome3d") / JAR_NAME, Path(sys.prefix) / "share" / "sweethome3d" / JAR_NAME):
        if path.is_file():
            return path
    return None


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
    #: a <light>'s power (Sweet Home 3D: 0-1, 0.5 by default); None: not a light
    power: float | None = None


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
                 if m.find("texture") is not None and not m.get("color")},
                _float(child, "power", where, 0.5) if child.tag == "light" else None))
    return out


# ---------------------------------------------------------------------- geometry
def _world(points) -> np.ndarray:
    """Plan centimetres (y down) -> world metres (y up)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2) / 100.0
    return np.column_stack([points[:, 0], -points[:, 1]])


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


def example_homes(jar: Path | None = None) -> list[tuple[str, bytes]]:
    """(name, Home.xml bytes) of the example homes in Debian's sweethome3d.jar."""
    jar = jar or debian_jar()
    if jar is None:
        raise MissingFileError("Debian's sweethome3d.jar is not here: run scripts/setup.sh (it fetches the package "
                               "with apt-get download) or install the sweethome3d package")
    with zipfile.ZipFile(jar) as archive:
        return [(Path(n).stem, archive.read(n)) for n in sorted(archive.namelist())
                if n.startswith(EXAMPLES) and n.endswith(".xml")]
