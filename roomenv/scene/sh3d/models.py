"""Furniture models: a piece's OBJ (with its MTL files and textures) loaded, turned by
``modelRotation``, mirrored by ``modelMirrored``, scaled to the piece's size and placed."""

from __future__ import annotations

import math
import re
import tempfile
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from roomenv.scene.sh3d.archive import Piece, Resources
from roomenv.scene.sh3d.materials import (MATERIAL_LIBRARY, SurfaceTexture, WINDOW_PANE_PREFIX, _argb, _colored,
                                          _texture_image, _texture_maps, _texture_paint)
from roomenv.scene.mesh import mean_colour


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
    library = _model_library(piece, lines, folder, resources, notes)
    loaded = _read_obj(piece, lines, library, notes)
    what = f"piece {piece.name!r}"
    piece_paint = (None if piece.texture is None or piece.color is not None
                   else _texture_paint(piece.texture, resources, where, notes, f"{what}'s texture"))
    paints = ModelPaints(piece, folder, _texture_maps(library), piece_paint, resources, notes, where)
    parts = []
    for name, geometry in (loaded.geometry.items() if loaded is not None else ()):
        if isinstance(geometry, trimesh.Trimesh) and len(geometry.faces) > 0:
            parts.append(paints.part(name, geometry))
    if not parts:
        mesh = trimesh.creation.box([1.0, 1.0, 1.0])
        mesh.apply_translation([0, 0.5, 0])
        parts = [_colored(mesh, (150, 150, 150, 255))]
    _home_texture_uv(piece, parts)
    return parts


def _model_library(piece: Piece, lines: list[str], folder: str, resources: Resources, notes: Counter) -> bytes:
    """The one MTL library a model is loaded with: Java3D's defaults, then the model's own MTL files
    (so that its definitions win); a note where it uses materials none defines."""
    libraries = [resources.default_materials()]
    for line in lines:
        if line.startswith("mtllib"):
            for name in line.replace("\\", "/").split()[1:]:   # a path written on Windows: backslashes
                mtl = resources.read(f"{folder}/{name}" if folder else name)
                if mtl is not None:
                    libraries.append(mtl)
    library = b"\n".join(text for text in libraries if text)
    used = {line.split(None, 1)[1].strip() for line in lines if line.startswith("usemtl ") and len(line.split()) > 1}
    defined = {name.decode("latin-1") for name in re.findall(rb"^newmtl[ \t]+(.+?)\s*$", library, re.M)}
    undefined = used - defined - set(piece.materials)
    if undefined and piece.color is None:
        notes[f"model {piece.model!r} uses materials no MTL defines ({', '.join(sorted(undefined))}): drawn grey"] += 1
    return library


def _read_obj(piece: Piece, lines: list[str], library: bytes, notes: Counter):
    """The model as a trimesh Scene, or None (with a note) where it cannot be read or has vertices
    that are not finite."""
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
                return None
    if not all(np.isfinite(g.vertices).all() for g in loaded.geometry.values() if isinstance(g, trimesh.Trimesh)):
        notes[f"model {piece.model!r} has NaN or infinite vertex coordinates: drawn as a box"] += 1
        return None
    return loaded


@dataclass
class ModelPaints:
    """How each part of one piece's model is drawn (see :func:`_load_obj`)."""

    piece: Piece
    folder: str
    textures: dict          # model material -> its map_Kd image path
    piece_paint: object     # the piece's own texture's paint, or None
    resources: Resources
    notes: Counter
    where: str
    material_paints: dict = field(default_factory=dict)   # <material> name -> its texture's paint, read when used

    def part(self, name: str, geometry: trimesh.Trimesh) -> trimesh.Trimesh:
        piece = self.piece
        material = getattr(getattr(geometry.visual, "material", None), "name", None) or name
        override = piece.color if piece.color is not None else piece.materials.get(material)
        mesh = trimesh.Trimesh(geometry.vertices, geometry.faces, process=False)
        uv = getattr(geometry.visual, "uv", None)
        uv = np.asarray(uv, np.float32) if uv is not None and len(uv) == len(mesh.vertices) else None
        paint = None
        piece_paint = self.piece_paint
        if piece_paint is not None and not name.startswith(WINDOW_PANE_PREFIX):
            paint, uv = piece_paint, None   # the piece's texture ignores the model's coordinates
        elif override is None and material in piece.material_textures:
            if material not in self.material_paints:
                self.material_paints[material] = _texture_paint(
                    piece.material_textures[material], self.resources, self.where, self.notes,
                    f"piece {piece.name!r}'s material {material!r}")
            paint = self.material_paints[material]
        if isinstance(paint, SurfaceTexture):
            mesh.visual = trimesh.visual.TextureVisuals(uv=None if uv is None else paint.turned(uv), image=paint.image)
            mesh.metadata["texture"] = paint
            return mesh
        if paint is not None:   # a texture whose tile has no size: its mean colour
            return _colored(mesh, paint)
        if override is not None:
            return _colored(mesh, _argb(override))
        return self._model_material(mesh, material, geometry, uv)

    def _model_material(self, mesh, material: str, geometry, uv) -> trimesh.Trimesh:
        """The texture mapped, or its mean colour without texture coordinates, or the MTL's colour."""
        path = self.textures.get(material)
        path = (f"{self.folder}/{path}" if self.folder else path) if path else None
        image = _texture_image(path, self.resources, self.notes, f"model {self.piece.model!r}") if path else None
        if image is not None and uv is not None:
            mesh.visual = trimesh.visual.TextureVisuals(uv=uv, image=image)
            mesh.metadata["texture"] = path
            return mesh
        rgba = None if image is None else mean_colour(image)
        if rgba is None:
            color = getattr(getattr(geometry.visual, "material", None), "main_color", None)
            rgba = tuple(int(c) for c in color) if color is not None else (160, 160, 160, 255)
        return _colored(mesh, rgba)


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
