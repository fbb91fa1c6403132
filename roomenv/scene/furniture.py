"""Furniture models: Debian's ``sweethome3d-furniture`` catalogues (CC0 and CC-BY collections only)
mapped to nyuClass labels, with simple primitive shapes for labels that have no model.

Every model is converted to metres, z up, its footprint centred on the origin, its base at z = 0 and
its front facing -y; it is decimated to a small triangle budget. A part the model draws with a
texture keeps it (its texture coordinates follow the decimation), downsized to TEXTURE_PIXELS; the
other parts keep one colour each.
"""

from __future__ import annotations

import functools
import io
import re
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

from roomenv.cache import cache_dir, write_file_atomically
from roomenv.errors import RoomenvError

FURNITURE_DIR = Path("/usr/share/sweethome3d/furniture")
#: The only collections used (never the GPL default catalogue, never Reallusion's terms).
COLLECTIONS = {
    "BlendSwap-CC-0": "CC0-1.0",
    "BlendSwap-CC-BY": "CC-BY-3.0",
    "KatorLegaz": "CC-BY-3.0-US",
    "Scopia": "CC-BY-3.0",
}
MAX_FACES = 1500  # triangle budget of the largest decimated model; small things get fewer
TEXTURE_PIXELS = 256  # a model's texture images are kept at most this many pixels a side
PACKAGE = "sweethome3d-furniture"
MODEL_FORMAT = "t2"   # the on-disk model cache's format: a new one when conversion changes


def face_budget(size: tuple[float, float, float]) -> int:
    """Triangles kept for a model of this size (metres): about 700 per metre of its largest side."""
    return int(np.clip(700 * max(size), 150, MAX_FACES))

#: nyuClass label -> catalogue model names (lower case) that depict it.
MODEL_NAMES: dict[str, tuple[str, ...]] = {
    "bed": ("bed", "double bed", "iron bed", "captain's bed", "day bed", "child bed"),
    "chair": ("chair", "oak chair", "osaka chair", "cafe chair", "chair with cushion", "teck chair",
              "plastic chair", "folding chair", "armchair", "modern armchair", "winchester armchair"),
    "stool": ("stool", "bar stool", "bar chair"),
    "sofa": ("sofa", "couch", "corner sofa", "winchester sofa", "burlap sofa", "sofa 2 seats",
             "sofa 3 seats", "futon couch", "rattan sofa"),
    "table": ("table", "oak table", "round table", "glass table", "cafe table", "wooden table",
              "black table", "wooden alder table", "wooden teak table", "table with tablecloth"),
    "coffee table": ("coffee table",),
    "desk": ("desk", "wooden desk", "desk table"),
    "night stand": ("bedside table",),
    "dresser": ("dresser with drawers", "drawers cabinet", "dressing table"),
    "wardrobe": ("wardrobe",),
    "cabinet": ("cupboard", "high cabinet", "lower cabinet", "small lower cabinet",
                "glass door cabinet", "filing cabinet"),
    "bookshelf": ("bookcase", "full bookcase"),
    "shelves": ("shelves", "vertical shelves"),
    "toilet": ("toilets unit",),
    "sink": ("washbasin", "sink", "basin", "small lavatory"),
    "bathtub": ("bath", "corner bathtub", "island bath"),
    "shower head": ("shower head and faucet",),
    "refrigerator": ("refrigerator", "large fridge", "fridge"),
    "stove": ("stove", "cooktop", "large stove", "cooker"),
    "oven": ("oven", "double oven", "small oven"),
    "microwave": ("microwave",),
    "range hood": ("range hood", "hood"),
    "washing machine": ("washing machine", "clothes washing machine", "dryer machine"),
    "television": ("tv", "tv 16:9", "wall flat tv"),
    "tv stand": ("tv stand", "television cabinet"),
    "lamp": ("lamp", "desk lamp", "little lamp", "pedestal vase lamp"),
    "chandelier": ("chandelier lamp",),
    "plant": ("plant", "decorative plant", "indoor plant", "little plant", "spathiphyllum",
              "spider plant", "yucca", "ficus", "orchids", "succulent plant", "bonsai tree"),
    "piano": ("grand piano", "upright piano"),
    "pool table": ("pool table",),
    "ping pong table": ("table tennis",),
    "foosball table": ("football table",),
    "treadmill": ("treadmill",),
    "exercise equipment": ("abdominal bench", "fitness tower", "indoor bike", "punching ball"),
    "bicycle": ("bike", "bicycle"),
    "car": ("ford focus", "vw new beetle", "smart car", "renault scenic", "seat leon"),
    "garbage bin": ("dustbin", "residential trashcan", "recycling bin", "bullet trash can"),
    "towel": ("towel",),
    "clothes": ("hanging clothes", "folded clothes", "suit", "dress", "jacket"),
    "fireplace": ("fireplace",),
    "radiator": ("radiator",),
    "laptop": ("laptop", "apple ibook"),
    "computer": ("apple imac 1998", "apple imac 2004"),
    "bench": ("bench", "piano bench"),
    "box": ("box", "cardboard box", "crate"),
    "vase": ("vase",),
    "clock": ("clock", "cuckoo clock"),
    "curtain": ("curtain",),
    "ladder": ("step ladder", "small step ladder"),
    "speaker": ("speaker",),
    "fan": ("ceiling fan", "table fan"),
    "water heater": ("electric water heater", "boiler", "gaz water heater"),
    "furnace": ("furnace",),
    "whiteboard": ("white board",),
    "printer": ("inkjet printer and scanner",),
    "telephone": ("phone", "wireless phone"),
    "crib": ("crib",),
    "ottoman": ("armchair ottoman", "puff"),
    "laundry basket": ("clothes basket",),
    "stuffed animal": ("teddy bear",),
    "bowl": ("bowl",),
    "bottle": ("bottle",),
    "wine bottle": ("wine bottle",),
    "guitar": ("electric guitar",),
    "projector": ("video projector",),
    "toaster": ("toaster",),
    "coffee machine": ("coffee machine", "coffee maker", "coffee brewer"),
    "fire extinguisher": ("extinguisher",),
    "kitchen island": ("island",),
    "cup": ("cup", "coffee cup", "coffee mug"),
    "plate": ("plate", "oval plate"),
    "backpack": ("backpack",),
    "luggage": ("suitcase",),
    "candle": ("candle",),
    "book": ("book",),
    "scale": ("electronic scale",),
    "water cooler": ("water cooler",),
}


@dataclass(frozen=True)
class CatalogueEntry:
    collection: str
    index: int
    name: str
    model: str            # path of the OBJ inside the .sh3f zip
    size: tuple[float, float, float]  # width, depth, height in metres
    creator: str
    license: str
    rotation: tuple[float, ...] | None
    door_or_window: bool

    @property
    def key(self) -> str:
        return f"{self.collection}#{self.index}"

    def attribution(self) -> str:
        return f"'{self.name}' by {self.creator} ({self.collection}, {self.license})"


def _unescape(value: str) -> str:
    value = re.sub(r"\\u([0-9a-fA-F]{4})", lambda m: chr(int(m.group(1), 16)), value)
    return value.replace("\\:", ":").replace("\\=", "=").replace("\\ ", " ").strip()


def parse_catalogue(path: Path) -> list[CatalogueEntry]:
    """Entries of one ``.sh3f`` archive (its ``PluginFurnitureCatalog.properties``)."""
    collection = path.stem
    with zipfile.ZipFile(path) as archive:
        text = archive.read("PluginFurnitureCatalog.properties").decode("latin-1")
    props: dict[int, dict[str, str]] = {}
    for line in text.splitlines():
        match = re.match(r"^(\w+)#(\d+)=(.*)$", line)
        if match:
            props.setdefault(int(match.group(2)), {})[match.group(1)] = _unescape(match.group(3))
    entries = []
    for index, p in sorted(props.items()):
        try:
            size = tuple(float(p[k]) / 100.0 for k in ("width", "depth", "height"))
            model = p["model"].lstrip("/")
        except (KeyError, ValueError):
            continue
        rotation = tuple(float(x) for x in p["modelRotation"].split()) if "modelRotation" in p else None
        entries.append(CatalogueEntry(
            collection, index, p.get("name", "?"), model, size, p.get("creator", "unknown"),
            COLLECTIONS[collection], rotation, p.get("doorOrWindow", "false") == "true"))
    return entries


@dataclass
class FurnitureModel:
    """A model in its local frame: its coloured faces as one mesh (face colours), and the faces of
    each texture it draws with as one more mesh each (texture coordinates and the image), keyed by
    the texture's :func:`texture_key`."""

    coloured: trimesh.Trimesh | None
    textured: dict[str, trimesh.Trimesh]

    def meshes(self) -> list[trimesh.Trimesh]:
        return ([self.coloured] if self.coloured is not None else []) + [self.textured[k] for k in sorted(self.textured)]

    def bounds(self) -> np.ndarray:
        """(2, 3): the corners of the box around the vertices the faces use."""
        points = np.concatenate([np.asarray(m.vertices)[np.unique(np.asarray(m.faces))] for m in self.meshes()])
        return np.stack([points.min(axis=0), points.max(axis=0)])

    @property
    def extents(self) -> np.ndarray:
        lo, hi = self.bounds()
        return hi - lo

    def copy(self) -> "FurnitureModel":
        return FurnitureModel(None if self.coloured is None else self.coloured.copy(),
                              {k: m.copy() for k, m in self.textured.items()})

    def apply_transform(self, transform: np.ndarray) -> "FurnitureModel":
        for mesh in self.meshes():
            mesh.apply_transform(transform)
        return self

    def scaled(self, factors) -> "FurnitureModel":
        model = self.copy()
        for mesh in model.meshes():
            mesh.vertices = np.asarray(mesh.vertices) * np.asarray(factors)
        return model

    def merged(self) -> trimesh.Trimesh:
        """Every face as one mesh with face colours (a texture's faces in the image's mean colour)."""
        meshes = [] if self.coloured is None else [self.coloured]
        for mesh in self.textured.values():
            flat = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
            flat.visual = trimesh.visual.ColorVisuals(flat, face_colors=np.tile(_image_mean(mesh.visual.material.image),
                                                                                (len(mesh.faces), 1)))
            meshes.append(flat)
        return trimesh.util.concatenate(meshes)


def texture_key(entry: "CatalogueEntry", member: str) -> str:
    """A model texture's name: its collection and its path inside the collection's archive."""
    return f"{entry.collection}/{member}"


def texture_source(key: str) -> dict:
    """The metadata entry of a model texture: its file, package and licence."""
    collection = key.split("/", 1)[0]
    return {"texture": key, "package": PACKAGE, "license": COLLECTIONS[collection]}


class FurnitureLibrary:
    """Models by nyuClass label, loaded lazily from the catalogues and cached once decimated."""

    def __init__(self, furniture_dir: Path | None = FURNITURE_DIR):
        self.entries: dict[str, list[CatalogueEntry]] = {}
        self.directory = Path(furniture_dir) if furniture_dir else None
        self._archives: dict[str, zipfile.ZipFile] = {}
        found = self.directory is not None and all(
            (self.directory / f"{c}.sh3f").is_file() for c in COLLECTIONS)
        if not found:
            warnings.warn(
                f"sweethome3d-furniture not found in {self.directory}; houses use primitive shapes "
                "(install it with: apt-get install sweethome3d-furniture)", stacklevel=2)
            return
        by_name: dict[str, list[CatalogueEntry]] = {}
        for collection in COLLECTIONS:
            for entry in parse_catalogue(self.directory / f"{collection}.sh3f"):
                if not entry.door_or_window:
                    by_name.setdefault(entry.name.lower(), []).append(entry)
        for label, names in MODEL_NAMES.items():
            candidates = [e for n in names for e in by_name.get(n, [])]
            if candidates:
                self.entries[label] = candidates

    @property
    def available(self) -> bool:
        return bool(self.entries)

    def candidates(self, label: str) -> list[CatalogueEntry]:
        return self.entries.get(label, [])

    def model(self, entry: CatalogueEntry) -> FurnitureModel:
        """The decimated model in its local frame, its textures kept."""
        return _load_model(self, entry).copy()

    def mesh(self, entry: CatalogueEntry) -> trimesh.Trimesh:
        """The decimated model in its local frame as one mesh with per-face colours."""
        return _load_model(self, entry).merged()

    def texture(self, key: str) -> Image.Image:
        """A model texture by its :func:`texture_key`, RGB, at most TEXTURE_PIXELS a side."""
        return _model_texture(self, key)

    def _archive(self, collection: str) -> zipfile.ZipFile:
        if collection not in self._archives:
            self._archives[collection] = zipfile.ZipFile(self.directory / f"{collection}.sh3f")
        return self._archives[collection]

    def close(self):
        for archive in self._archives.values():
            archive.close()
        self._archives.clear()


@functools.lru_cache(maxsize=512)
def _load_model(library: FurnitureLibrary, entry: CatalogueEntry) -> FurnitureModel:
    """Decimated model, from the on-disk model cache when it was converted before."""
    path = cache_dir("models") / f"{entry.collection}_{entry.index}_{face_budget(entry.size)}_{MODEL_FORMAT}.npz"
    if path.is_file():
        with np.load(path) as data:
            return _model_from_arrays(library, dict(data))
    model = _convert_model(library, entry)
    arrays = _model_arrays(model)
    write_file_atomically(path, lambda out: np.savez_compressed(out, **arrays))
    return model


def _model_arrays(model: FurnitureModel) -> dict[str, np.ndarray]:
    arrays = {}
    if model.coloured is not None:
        arrays.update(vertices=model.coloured.vertices, faces=model.coloured.faces,
                      colors=np.asarray(model.coloured.visual.face_colors, dtype=np.uint8))
    keys = sorted(model.textured)
    arrays["texture_keys"] = np.array(keys, dtype=str)
    for i, key in enumerate(keys):
        mesh = model.textured[key]
        arrays.update({f"t{i}_vertices": mesh.vertices, f"t{i}_faces": mesh.faces,
                       f"t{i}_uv": np.asarray(mesh.visual.uv, dtype=np.float32)})
    return arrays


def _model_from_arrays(library: FurnitureLibrary, data: dict) -> FurnitureModel:
    coloured = None
    if "vertices" in data:
        coloured = trimesh.Trimesh(data["vertices"], data["faces"], process=False)
        coloured.visual = trimesh.visual.ColorVisuals(coloured, face_colors=data["colors"])
    textured = {}
    for i, key in enumerate(str(k) for k in data["texture_keys"]):
        textured[key] = _textured_mesh(data[f"t{i}_vertices"], data[f"t{i}_faces"], data[f"t{i}_uv"],
                                       library.texture(key))
    return FurnitureModel(coloured, textured)


def _textured_mesh(vertices, faces, uv, image: Image.Image) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    mesh.visual = trimesh.visual.TextureVisuals(uv=uv, material=trimesh.visual.material.SimpleMaterial(image=image))
    return mesh


@functools.lru_cache(maxsize=256)
def _model_texture(library: FurnitureLibrary, key: str) -> Image.Image:
    collection, member = key.split("/", 1)
    try:
        with Image.open(io.BytesIO(library._archive(collection).read(member))) as image:
            image = _opaque(image)
    except (KeyError, OSError) as error:
        raise RoomenvError(f"{library.directory / (collection + '.sh3f')}: model texture {member!r} cannot be read "
                           f"({error}); reinstall sweethome3d-furniture") from None
    if max(image.size) > TEXTURE_PIXELS:
        scale = TEXTURE_PIXELS / max(image.size)
        image = image.resize((max(1, round(image.width * scale)), max(1, round(image.height * scale))), Image.LANCZOS)
    return image


def _convert_model(library: FurnitureLibrary, entry: CatalogueEntry) -> FurnitureModel:
    archive = library._archive(entry.collection)
    folder = entry.model.rsplit("/", 1)[0]
    resources = {n: io.BytesIO(archive.read(n)) for n in archive.namelist()
                 if n.startswith(folder + "/") and not n.endswith("/")}
    loaded = trimesh.load(io.BytesIO(archive.read(entry.model)), file_type="obj", force="scene",
                          resolver=trimesh.resolvers.ZipResolver(resources, folder),
                          process=False, skip_materials=False)
    parts = [g for _, g in sorted(loaded.geometry.items()) if len(g.faces)]
    total = sum(len(g.faces) for g in parts)
    target = face_budget(entry.size)
    coloured, textured = [], {}
    members = set(archive.namelist())
    for part in parts:
        budget = max(8, int(target * len(part.faces) / total))
        member = _texture_member(part, folder, members)
        uv = getattr(part.visual, "uv", None)
        vertices, faces = np.asarray(part.vertices, dtype=np.float64), np.asarray(part.faces)
        if member is not None and uv is not None and len(uv) == len(vertices):
            vertices, faces, uv = _decimate(vertices, faces, budget, np.asarray(uv, dtype=np.float64))
            textured.setdefault(texture_key(entry, member), []).append((vertices, faces, uv))
            continue
        vertices, faces, _ = _decimate(vertices, faces, budget)
        mesh = trimesh.Trimesh(vertices, faces, process=False)
        mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=np.tile(_part_colour(part), (len(faces), 1)))
        coloured.append(mesh)
    n_faces = sum(len(m.faces) for m in coloured) + sum(len(f) for pieces in textured.values() for _, f, _ in pieces)
    textured = {key: _join_textured(pieces, library.texture(key)) for key, pieces in textured.items()}
    model = FurnitureModel(trimesh.util.concatenate(coloured) if coloured else None, textured)
    if n_faces > 1.5 * target:  # many tiny parts resist decimation: cluster vertices (in colours only)
        model = FurnitureModel(_cluster_vertices(model.merged(), target), {})
    return _to_local_frame(model, entry)


def _texture_member(part, folder: str, members: set[str]) -> str | None:
    """The archive path of the image a model part is drawn with (its MTL ``map_Kd``), or None."""
    image = getattr(getattr(part.visual, "material", None), "image", None)
    name = image.info.get("file_path") if image is not None else None   # trimesh keeps the map_Kd path
    if not isinstance(name, str):
        return None
    member = f"{folder}/{name.strip().replace(chr(92), '/')}"
    return member if member in members else None


def _decimate(vertices, faces, budget: int, uv=None):
    """Quadric decimation to about ``budget`` faces; texture coordinates follow each kept vertex (the
    coordinates of the original vertex nearest to where the vertex it collapsed into ends up).
    Vertices no face uses are dropped (decimation leaves some, and a model may hold some): they
    would count in the model's size."""
    if len(faces) > budget:
        vertices, faces, uv = _simplify(vertices, faces, budget, uv)
    return _compact(vertices, faces, uv)


def _compact(vertices, faces, uv=None):
    """The vertices (and texture coordinates) the faces use, the faces renumbered."""
    used, faces = np.unique(np.asarray(faces), return_inverse=True)
    return vertices[used], faces.reshape(-1, 3), None if uv is None else uv[used]


def _simplify(vertices, faces, budget: int, uv=None):
    import fast_simplification

    points, triangles = vertices.astype(np.float32), faces.astype(np.int32)
    if uv is None:
        new_points, new_faces = fast_simplification.simplify(points, triangles, target_reduction=1.0 - budget / len(faces))
        return np.asarray(new_points, dtype=np.float64), new_faces, None
    _, _, collapses = fast_simplification.simplify(points, triangles, target_reduction=1.0 - budget / len(faces),
                                                   return_collapses=True)
    new_points, new_faces, mapping = fast_simplification.replay_simplification(points, triangles, collapses)
    distance = np.linalg.norm(vertices - new_points[mapping], axis=1)
    order = np.lexsort((distance, mapping))            # by new vertex, nearest original first
    first = order[np.r_[True, mapping[order][1:] != mapping[order][:-1]]]
    new_uv = np.zeros((len(new_points), 2))
    new_uv[mapping[first]] = uv[first]
    return np.asarray(new_points, dtype=np.float64), new_faces, new_uv


def _join_textured(pieces, image: Image.Image) -> trimesh.Trimesh:
    vertices, faces, uvs, offset = [], [], [], 0
    for v, f, uv in pieces:
        vertices.append(v)
        faces.append(np.asarray(f) + offset)
        uvs.append(uv)
        offset += len(v)
    return _textured_mesh(np.concatenate(vertices), np.concatenate(faces), np.concatenate(uvs).astype(np.float32), image)


def _to_local_frame(model: FurnitureModel, entry: CatalogueEntry) -> FurnitureModel:
    """Turned by the entry's ``modelRotation``, OBJ's y up and +z front to z up and -y front, the
    footprint centred on the origin, the base at z = 0, scaled to the entry's size."""
    meshes = model.meshes()
    for mesh in meshes:
        v = np.asarray(mesh.vertices, dtype=np.float64)
        if entry.rotation:
            v = v @ np.array(entry.rotation).reshape(3, 3).T
        mesh.vertices = np.column_stack([v[:, 0], -v[:, 2], v[:, 1]])
    lo, hi = model.bounds()
    scale = np.array(entry.size) / np.maximum(hi - lo, 1e-6)
    for mesh in meshes:
        mesh.vertices = (np.asarray(mesh.vertices) - [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]]) * scale
    return model


def _cluster_vertices(mesh: trimesh.Trimesh, target: int) -> trimesh.Trimesh:
    """Snap vertices to ever coarser grids until at most ~1.5 x target faces remain."""
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    colors = np.asarray(mesh.visual.face_colors)
    extent = float(np.max(mesh.extents))
    for cells in (48, 32, 24, 16, 12, 8):
        cell = extent / cells
        keys = np.floor(vertices / cell).astype(np.int64)
        _, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.ravel()
        snapped = np.zeros((inverse.max() + 1, 3))
        np.add.at(snapped, inverse, vertices)
        snapped /= np.bincount(inverse)[:, None]
        new_faces = inverse[faces]
        keep = ((new_faces[:, 0] != new_faces[:, 1]) & (new_faces[:, 1] != new_faces[:, 2])
                & (new_faces[:, 0] != new_faces[:, 2]))
        _, first = np.unique(np.sort(new_faces[keep], axis=1), axis=0, return_index=True)
        first = np.sort(first)
        if len(first) <= 1.5 * target or cells == 8:
            result = trimesh.Trimesh(*_compact(snapped, new_faces[keep][first])[:2], process=False)
            result.visual = trimesh.visual.ColorVisuals(result, face_colors=colors[keep][first])
            return result
    raise AssertionError("unreachable")


def _opaque(image: Image.Image) -> Image.Image:
    """RGB: an image with transparent pixels (a chair's cane weave, a plant's leaves on a clear
    ground) gets its opaque pixels' mean colour where it is transparent. The renderers draw every
    surface opaque, so holes become that colour rather than black."""
    if image.mode not in ("RGBA", "LA", "PA") and not (image.mode == "P" and "transparency" in image.info):
        return image.convert("RGB")
    rgba = np.asarray(image.convert("RGBA"), dtype=np.float64)
    alpha = rgba[..., 3:] / 255.0
    weight = float(alpha.sum())
    ground = (rgba[..., :3] * alpha).reshape(-1, 3).sum(axis=0) / weight if weight > 0 else np.full(3, 180.0)
    return Image.fromarray(np.round(rgba[..., :3] * alpha + ground * (1 - alpha)).astype(np.uint8), "RGB")


def _image_mean(image: Image.Image) -> np.ndarray:
    pixels = np.asarray(_opaque(image).resize((16, 16))).reshape(-1, 3)
    return np.append(pixels.mean(axis=0), 255).astype(np.uint8)


def _part_colour(part: trimesh.Trimesh) -> np.ndarray:
    """One RGBA colour for a model part: its texture's mean colour or its material colour."""
    visual = part.visual
    material = getattr(visual, "material", None)
    image = getattr(material, "image", None)
    if image is not None:
        return _image_mean(image)
    for attr in ("main_color", "diffuse"):
        colour = getattr(material, attr, None)
        if colour is not None:
            colour = np.asarray(colour, dtype=np.float64).ravel()
            if colour.max() <= 1.0:
                colour = colour * 255
            return np.append(colour[:3], 255).astype(np.uint8)
    return np.array([180, 180, 180, 255], dtype=np.uint8)


#: Primitive sizes (width, depth, height in metres) and colours for labels without a model.
PRIMITIVES: dict[str, tuple[tuple[float, float, float], tuple[int, int, int]]] = {
    "picture": ((0.7, 0.03, 0.5), (150, 90, 60)),
    "mirror": ((0.6, 0.02, 0.9), (200, 220, 230)),
    "pillow": ((0.5, 0.35, 0.15), (230, 220, 200)),
    "counter": ((1.8, 0.6, 0.9), (200, 195, 185)),
    "kitchen counter": ((2.2, 0.6, 0.9), (190, 180, 170)),
    "stairs": ((1.0, 2.6, 1.5), (150, 110, 80)),
    "banister": ((0.06, 2.6, 0.9), (90, 60, 40)),
    "railing": ((0.06, 1.5, 0.9), (90, 90, 90)),
    "column": ((0.3, 0.3, 2.4), (230, 230, 225)),
    "blinds": ((1.0, 0.04, 1.0), (235, 235, 225)),
    "shower curtain": ((0.05, 1.2, 1.8), (220, 230, 240)),
    "floor mat": ((0.8, 0.5, 0.01), (120, 90, 80)),
    "door": ((0.9, 0.12, 2.1), (120, 80, 50)),
    "window": ((1.2, 0.05, 1.2), (170, 200, 230)),
    "board": ((1.2, 0.03, 0.9), (240, 240, 240)),
    "blackboard": ((1.8, 0.03, 1.0), (40, 60, 50)),
    "light switch": ((0.08, 0.02, 0.12), (245, 245, 245)),
    "thermostat": ((0.1, 0.03, 0.1), (230, 230, 230)),
}
DEFAULT_PRIMITIVE = ((0.35, 0.35, 0.35), (160, 150, 140))


def primitive_mesh(label: str, size: tuple[float, float, float] | None = None) -> trimesh.Trimesh:
    """A box (tables get legs, stairs get steps) in the local frame, coloured per label."""
    (default_size, colour) = PRIMITIVES.get(label, DEFAULT_PRIMITIVE)
    w, d, h = size or default_size
    if label == "stairs":
        steps = max(3, int(round(h / 0.18)))
        parts = [trimesh.creation.box((w, d * (steps - i) / steps, h / steps)).apply_translation(
            (0, d / 2 - d * (steps - i) / steps / 2, h / steps * (i + 0.5))) for i in range(steps)]
        mesh = trimesh.util.concatenate(parts)
    else:
        mesh = trimesh.creation.box((w, d, h)).apply_translation((0, 0, h / 2))
    rgba = np.array([*colour, 255], dtype=np.uint8)
    mesh.visual = trimesh.visual.ColorVisuals(mesh, face_colors=np.tile(rgba, (len(mesh.faces), 1)))
    return mesh


def primitive_size(label: str) -> tuple[float, float, float]:
    return PRIMITIVES.get(label, DEFAULT_PRIMITIVE)[0]
