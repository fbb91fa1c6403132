"""Scene meshes: the textured ``{scene}.glb`` and the ``{scene}_semantic.ply`` (object id per face).

For generated houses both files hold the same triangles in the same order, so one geometry carries
colour, texture and object ids. For Matterport3D scenes, whose two meshes differ, the semantic mesh
(vertex colours + object ids) is used for everything.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image
from roomenv.errors import MissingFileError, RoomenvError
from roomenv.scene.light_bake import light_path, read_light


@dataclass
class MeshPart:
    vertices: np.ndarray          # (N, 3) float32, world frame, z up
    faces: np.ndarray             # (M, 3) int32
    face_ids: np.ndarray          # (M,) int32 object id per face (-1: none)
    colors: np.ndarray | None = None   # (N, 4) uint8 vertex colours
    uv: np.ndarray | None = None       # (N, 2) float32 texture coordinates
    texture: Image.Image | None = None
    name: str = ""
    light: np.ndarray | None = None    # (N, 3) float32 baked linear irradiance (roomenv/scene/light_bake.py)
    double_sided: bool = False         # glTF's doubleSided: back faces show (a model that is not closed)


@dataclass
class SceneMesh:
    parts: list[MeshPart]

    @property
    def n_faces(self) -> int:
        return sum(len(p.faces) for p in self.parts)

    def merged(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All parts as one (vertices, faces, face_ids) triple."""
        vertices, faces, ids, offset = [], [], [], 0
        for part in self.parts:
            vertices.append(part.vertices)
            faces.append(part.faces + offset)
            ids.append(part.face_ids)
            offset += len(part.vertices)
        return np.concatenate(vertices), np.concatenate(faces), np.concatenate(ids)


class MeshFormatError(RoomenvError, ValueError):
    pass


#: pixels a side of a texture image at most: larger ones are scaled down on import, and the renderer's
#: texture array holds no larger layers
MAX_TEXTURE_SIZE = 512


def mean_colour(image: Image.Image) -> tuple[int, int, int, int]:
    """An image's mean colour, RGBA: what a surface drawn in one colour for its texture shows."""
    pixels = np.asarray(image.convert("RGB").resize((16, 16))).reshape(-1, 3)
    return (*(int(round(c)) for c in pixels.mean(axis=0)), 255)


# ------------------------------------------------------------------ semantic PLY
def write_semantic_ply(path: Path, vertices: np.ndarray, faces: np.ndarray, face_ids: np.ndarray,
                       colors: np.ndarray):
    """Binary PLY in habitat's MP3D semantic layout: vertex xyz + rgb, face indices + object_id."""
    n_v, n_f = len(vertices), len(faces)
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {n_v}\nproperty float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\n"
        f"element face {n_f}\nproperty list uchar int vertex_indices\nproperty int object_id\n"
        "end_header\n")
    vertex = np.zeros(n_v, dtype=[("p", "<f4", 3), ("c", "u1", 3)])
    vertex["p"], vertex["c"] = vertices, colors[:, :3]
    face = np.zeros(n_f, dtype=[("n", "u1"), ("i", "<i4", 3), ("id", "<i4")])
    face["n"], face["i"], face["id"] = 3, faces, face_ids
    with open(path, "wb") as handle:
        handle.write(header.encode("ascii"))
        handle.write(vertex.tobytes())
        handle.write(face.tobytes())


MAX_COORDINATE = 10_000.0   # metres: a vertex farther out is a corrupt file
_WARNED_NO_SEMANTIC: set[str] = set()


def check_geometry(path: Path, vertices: np.ndarray, faces: np.ndarray, what: str = "mesh"):
    """Finite, plausible vertices and faces that index them: else a MeshFormatError naming the file."""
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshFormatError(f"{path}: {what} is not a triangle mesh (vertices {vertices.shape}, faces {faces.shape})")
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        raise MeshFormatError(f"{path}: {what} has {int(bad.sum())} vertices with NaN or infinite "
                              f"coordinates (first: vertex {int(np.flatnonzero(bad)[0])})")
    if len(vertices) and np.abs(vertices).max() > MAX_COORDINATE:
        raise MeshFormatError(f"{path}: {what} has vertices beyond {MAX_COORDINATE:g} m from the origin "
                              f"(max |coordinate| {np.abs(vertices).max():.3g})")
    if len(faces) and (faces.min() < 0 or faces.max() >= len(vertices)):
        raise MeshFormatError(f"{path}: {what} has faces indexing vertices outside 0..{len(vertices) - 1} "
                              f"(found {int(faces.min())}..{int(faces.max())})")


#: bytes of each PLY scalar type
_PLY_SIZES = {name: size for size, names in ((1, "char uchar int8 uint8"), (2, "short ushort int16 uint16"),
                                             (4, "int uint int32 uint32 float float32"), (8, "double float64"))
              for name in names.split()}


def _check_ply_header(path: Path):
    """Element counts that the file could hold, before trimesh allocates arrays for them."""
    size = path.stat().st_size
    with open(path, "rb") as handle:
        head = handle.read(64 * 1024)
    if not head.startswith(b"ply"):
        raise MeshFormatError(f"{path}: not a PLY file (no 'ply' magic)")
    end = head.find(b"end_header")
    if end < 0:
        raise MeshFormatError(f"{path}: PLY header has no 'end_header' within 64 KiB")
    body, binary, counts = 0, False, []   # the least number of bytes the elements take (binary files)
    for line in head[:end].decode("ascii", "replace").splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[0] == "format":
            binary = parts[1].startswith("binary")
        if len(parts) == 3 and parts[0] == "element":
            try:
                count = int(parts[2])
            except ValueError:
                raise MeshFormatError(f"{path}: PLY header: element {parts[1]!r} has count {parts[2]!r}") from None
            if not 0 <= count <= size:
                raise MeshFormatError(f"{path}: PLY header: element {parts[1]!r} count {count} cannot fit "
                                      f"in a {size}-byte file (truncated or corrupt)")
            counts.append([parts[1], count, 0])
        elif len(parts) >= 3 and parts[0] == "property" and counts:
            if parts[1] == "list" and len(parts) >= 5:   # a face: its count, then at least 3 indices
                counts[-1][2] += _PLY_SIZES.get(parts[2], 1) + 3 * _PLY_SIZES.get(parts[3], 4)
            else:
                counts[-1][2] += _PLY_SIZES.get(parts[1], 4)
    body = sum(count * width for _, count, width in counts)
    header = end + len(b"end_header\n")
    if binary and size < header + body:
        raise MeshFormatError(f"{path}: the PLY file is cut short: its header's elements ({', '.join(f'{n} {c}' for n, c, _ in counts)}) "
                              f"take at least {header + body} bytes, the file has {size} (truncated)")


def read_semantic_ply(path: Path) -> MeshPart:
    """Read a semantic PLY (vertex colours, per-face ``object_id``) with trimesh."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"semantic mesh not found: {path}")
    _check_ply_header(path)
    try:
        mesh = trimesh.load(path, file_type="ply", process=False, force="mesh")
        raw = mesh.metadata.get("_ply_raw", {}).get("face", {}).get("data")
    except Exception as error:  # trimesh raises many types on broken files
        raise MeshFormatError(f"{path}: cannot read PLY mesh: {error}") from error
    if raw is None or "object_id" not in raw.dtype.names:
        raise MeshFormatError(f"{path}: PLY faces have no 'object_id' property")
    ids = np.asarray(raw["object_id"]).astype(np.int32).ravel()
    check_geometry(path, np.asarray(mesh.vertices), np.asarray(mesh.faces), "semantic mesh")
    if len(ids) != len(mesh.faces):
        raise MeshFormatError(f"{path}: {len(ids)} face object ids for {len(mesh.faces)} faces "
                              "(faces must be triangles)")
    colors = getattr(mesh.visual, "vertex_colors", None)
    return MeshPart(np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.faces, dtype=np.int32),
                    ids, None if colors is None else np.asarray(colors, dtype=np.uint8), name="semantic")


# ------------------------------------------------------------------ GLB
def write_glb(path: Path, parts: list[MeshPart]):
    scene = trimesh.Scene()
    for i, part in enumerate(parts):
        mesh = trimesh.Trimesh(part.vertices, part.faces, process=False)
        if part.texture is not None:
            material = trimesh.visual.material.PBRMaterial(baseColorTexture=_fast_png(part.texture),
                                                           doubleSided=part.double_sided or None)
            mesh.visual = trimesh.visual.TextureVisuals(uv=part.uv, material=material)
        else:
            mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=part.colors)
        name = f"{i:03d}_{part.name}"
        scene.add_geometry(mesh, geom_name=name, node_name=name)
    scene.export(path)


def _fast_png(image: Image.Image) -> Image.Image:
    """A copy of ``image`` that trimesh's glTF export writes as PNG at zlib level 1: the same pixels
    (PNG is lossless), 10% more bytes, a fifth of the time of the default level (a house's 20-50
    photographic textures took 2 s to write)."""
    image = image.copy()
    save = image.save
    image.save = lambda fp, format=None, **params: save(fp, format=format, **{"compress_level": 1, **params})
    return image


def read_glb(path: Path) -> list[MeshPart]:
    """Geometry of a GLB in node-name order, world transforms applied, with textures/colours."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"mesh not found: {path}")
    try:
        scene = trimesh.load(path, force="scene", process=False)
    except Exception as error:
        raise MeshFormatError(f"{path}: cannot read GLB mesh: {error}") from error
    try:
        parts = _glb_parts(scene, path)
    except MeshFormatError:
        raise
    except Exception as error:  # broken accessors, textures, transforms
        raise MeshFormatError(f"{path}: cannot read GLB mesh: {error}") from error
    if not parts:
        raise MeshFormatError(f"{path}: GLB holds no triangle mesh")
    return parts


def _glb_parts(scene, path: Path) -> list[MeshPart]:
    parts = []
    for node in sorted(scene.graph.nodes_geometry):
        transform, geom_name = scene.graph[node]
        mesh = scene.geometry[geom_name]
        if not hasattr(mesh, "faces"):
            continue   # point clouds and paths carry no surface
        vertices = trimesh.transform_points(np.asarray(mesh.vertices), transform).astype(np.float32)
        check_geometry(path, vertices, np.asarray(mesh.faces), f"GLB part {geom_name!r}")
        part = MeshPart(vertices, np.asarray(mesh.faces, dtype=np.int32),
                        np.full(len(mesh.faces), -1, dtype=np.int32), name=geom_name)
        visual = mesh.visual
        if visual.kind == "texture" and getattr(visual, "uv", None) is not None:
            image = getattr(visual.material, "image", None) or getattr(visual.material, "baseColorTexture", None)
            if image is not None:
                part.uv = np.asarray(visual.uv, dtype=np.float32)
                part.texture = image.convert("RGB")
                part.double_sided = bool(getattr(visual.material, "doubleSided", False))
        if part.texture is None:
            colour_visual = visual if isinstance(visual, trimesh.visual.ColorVisuals) else visual.to_color()
            part.colors = np.asarray(colour_visual.vertex_colors, dtype=np.uint8)
        parts.append(part)
    return parts


def _attach_light(parts: list[MeshPart], path: Path):
    """Each part's share of the baked light beside its GLB, where there is one that fits."""
    light = read_light(path, sum(len(p.vertices) for p in parts))
    if light is None:
        return
    offset = 0
    for part in parts:
        part.light = light[offset:offset + len(part.vertices)]
        offset += len(part.vertices)


def load_scene_mesh(glb_path: Path | None, ply_path: Path | None) -> SceneMesh:
    """The render mesh of a scene: GLB parts with ids from the PLY when their faces line up."""
    semantic = read_semantic_ply(ply_path) if ply_path is not None and Path(ply_path).is_file() else None
    if glb_path is not None and Path(glb_path).is_file():
        parts = read_glb(glb_path)
        _attach_light(parts, light_path(glb_path))
        n_faces = sum(len(p.faces) for p in parts)
        if semantic is None:
            if str(glb_path) not in _WARNED_NO_SEMANTIC:
                _WARNED_NO_SEMANTIC.add(str(glb_path))
                warnings.warn(f"{glb_path}: no semantic mesh ({ply_path or '{scene}_semantic.ply'} is missing): "
                              "'semantic' views are all -1 (no object ids)", stacklevel=2)
            return SceneMesh(parts)
        if n_faces == len(semantic.faces):
            offset = 0
            for part in parts:
                part.face_ids = semantic.face_ids[offset:offset + len(part.faces)]
                offset += len(part.faces)
            return SceneMesh(parts)
    if semantic is None:
        raise MissingFileError(f"scene has no mesh: found neither a GLB ({glb_path or 'no path given'}) "
                               f"nor a semantic PLY ({ply_path or 'no path given'})")
    if semantic.colors is None:
        semantic.colors = np.full((len(semantic.vertices), 4), 180, dtype=np.uint8)
    return SceneMesh([semantic])
