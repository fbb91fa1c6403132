"""Colours and textures of a home's surfaces and models: Java3D's default OBJ materials (read from
Sweet Home 3D's OBJ loader class), mapped surface textures tiled as Sweet Home 3D tiles them, and
the textured parts of the scene mesh."""

from __future__ import annotations

import functools
import io
import math
from collections import Counter
from dataclasses import dataclass

import numpy as np
import trimesh
from PIL import Image, UnidentifiedImageError

from roomenv.scene.sh3d.archive import Resources, _color, _float
from roomenv.scene.mesh import MAX_TEXTURE_SIZE, mean_colour


WALL_COLOR = (235, 232, 225, 255)


FLOOR_COLOR = (180, 160, 130, 255)


CEILING_COLOR = (250, 250, 250, 255)


#: the one MTL file a model is loaded with (trimesh reads a single ``mtllib``): defaults, then the model's own
MATERIAL_LIBRARY = "roomenv_materials.mtl"


#: a model's groups so named are glass, which a piece's texture does not cover (Sweet Home 3D's prefix)
WINDOW_PANE_PREFIX = "sweethome3d_window_pane"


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
            ids = np.concatenate([ids for _, _, _, ids in pieces])
            # furniture models need not be closed: their back faces show (glTF's doubleSided)
            mesh.metadata["double_sided"] = bool(np.any(ids >= 0))
            out.append((mesh, ids))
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
