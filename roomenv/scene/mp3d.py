"""Scenes in Matterport3D's habitat layout: ``{scene}/{scene}.house``, ``{scene}.glb``,
``{scene}_semantic.ply`` (plus roomenv's optional ``{scene}_roomenv.json`` metadata sidecar)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import trimesh

from roomenv.cache import staging_dir
from roomenv.errors import MissingFileError, RoomenvError
from roomenv.scene import materials
from roomenv.scene.house_file import read_house, write_house
from roomenv.scene.light_bake import bake_parts, light_path, write_light
from roomenv.scene.mesh import MeshPart, SceneMesh, load_scene_mesh, mean_colour, write_glb, write_semantic_ply
from roomenv.scene.model import Scene


class SceneNotFoundError(MissingFileError):
    pass


class SceneFormatError(RoomenvError, ValueError):
    """A malformed scene sidecar file (``_roomenv.json``); the message names the file."""


def scene_paths(path: str | Path) -> dict[str, Path]:
    """The files of a scene given its directory or its ``.house`` file."""
    path = Path(path)
    if path.is_dir():
        houses = sorted(path.glob("*.house"))
        if not houses:
            raise SceneNotFoundError(f"no .house file in scene directory {path}")
        house = path / f"{path.name}.house" if (path / f"{path.name}.house").is_file() else houses[0]
    elif path.suffix == ".house":
        if not path.is_file():
            raise SceneNotFoundError(f"house file not found: {path}")
        house = path
    else:
        raise SceneNotFoundError(f"not a scene directory or .house file: {path}")
    stem = house.with_suffix("")
    return {"house": house, "glb": stem.with_suffix(".glb"),
            "semantic": stem.parent / f"{stem.name}_semantic.ply",
            "metadata": stem.parent / f"{stem.name}_roomenv.json"}


def load_scene(path: str | Path) -> Scene:
    paths = scene_paths(path)
    scene = read_house(paths["house"])
    scene.mesh_path = paths["glb"] if paths["glb"].is_file() else None
    scene.semantic_mesh_path = paths["semantic"] if paths["semantic"].is_file() else None
    if paths["metadata"].is_file():
        scene.metadata.update(read_metadata(paths["metadata"]))
        scene.metadata["house_file"] = str(paths["house"])
    return scene


def read_metadata(path: Path) -> dict:
    """roomenv's ``{scene}_roomenv.json`` sidecar: a JSON object (source, seed, attributions)."""
    try:
        metadata = json.loads(Path(path).read_bytes().decode("utf-8"))
    except UnicodeDecodeError as error:
        raise SceneFormatError(f"{path}: not UTF-8 text (byte {error.start + 1})") from None
    except json.JSONDecodeError as error:
        raise SceneFormatError(f"{path}:{error.lineno}: not valid JSON ({error.msg})") from None
    except RecursionError:
        raise SceneFormatError(f"{path}: JSON nested too deeply") from None
    if not isinstance(metadata, dict):
        raise SceneFormatError(f"{path}: expected a JSON object of scene metadata, got {type(metadata).__name__}")
    for key in ("source", "house_file"):
        if key in metadata and not isinstance(metadata[key], str):
            raise SceneFormatError(f"{path}: field {key!r} must be a string, got {metadata[key]!r:.60}")
    if "reassigned_objects" in metadata and (isinstance(metadata["reassigned_objects"], bool)
                                             or not isinstance(metadata["reassigned_objects"], int)):
        raise SceneFormatError(f"{path}: field 'reassigned_objects' must be an integer, "
                               f"got {metadata['reassigned_objects']!r:.60}")
    return metadata


def load_mesh(scene: Scene) -> SceneMesh:
    return load_scene_mesh(scene.mesh_path, scene.semantic_mesh_path)


def find_scenes(dataset: str | Path) -> list[Path]:
    """Scene directories of a dataset in the habitat layout (``DIR/{scene}/{scene}.house``)."""
    dataset = Path(dataset)
    if not dataset.is_dir():
        raise SceneNotFoundError(f"dataset directory not found: {dataset}")
    scenes = sorted(p.parent for p in dataset.glob("*/*.house"))
    if not scenes and any(dataset.glob("*.house")):
        scenes = [dataset]
    if not scenes:
        raise SceneNotFoundError(f"no scenes in {dataset}: expected {dataset}/<scene>/<scene>.house")
    return scenes


def publish_scene(house, out_dir: str | Path, origin_key: str = "sweethome3d_file") -> Path:
    """Write ``house`` as ``out_dir/{id}/`` so that it is there whole or not at all: written into a
    folder beside it, read back through roomenv's own readers (``load_scene``, ``load_mesh``), then
    renamed into place. A scene folder already there from another origin (its metadata's
    ``origin_key`` differs: two homes whose names give the same id) is refused, never overwritten."""
    scene = house.scene
    target = Path(out_dir) / scene.id
    if target.exists():
        existing = scene_paths(target)["metadata"]
        before = read_metadata(existing).get(origin_key) if existing.is_file() else None
        if before != scene.metadata.get(origin_key):
            raise SceneExistsError(f"{target} already holds the scene of {before or 'another source'}; "
                                   f"{scene.metadata.get(origin_key)} would get the same id {scene.id!r}: "
                                   "rename one of them, or write it to another --out")
    with staging_dir(target) as staging:
        written = write_generated(house, staging)
        try:
            check_scene = load_scene(written)
            load_mesh(check_scene)
        except RoomenvError as error:
            raise SceneFormatError(f"{scene.metadata.get(origin_key) or scene.id}: the scene written from it fails "
                                   f"roomenv's own checks, so it is not written: {error}") from None
        old = staging / ".replaced"
        if target.exists():
            os.rename(target, old)
        os.rename(written, target)
    return target


class SceneExistsError(RoomenvError, FileExistsError):
    """A scene folder that another scene's files already occupy."""


def write_generated(house, out_dir: str | Path) -> Path:
    """Write a :class:`~roomenv.scene.procedural.GeneratedHouse` as ``out_dir/{id}/{id}.*``."""
    scene = house.scene
    directory = Path(out_dir) / scene.id
    directory.mkdir(parents=True, exist_ok=True)
    parts = []
    for name, (mesh, ids) in house.meshes.items():
        part = MeshPart(np.asarray(mesh.vertices, dtype=np.float32), np.asarray(mesh.faces, dtype=np.int32),
                        ids, name=name)
        image = getattr(getattr(mesh.visual, "material", None), "image", None)
        if name in materials.MATERIALS:
            part.uv = np.asarray(mesh.visual.uv, dtype=np.float32)
            part.texture = materials.texture(name)
            part.colors = np.tile(np.array(mean_colour(part.texture), dtype=np.uint8), (len(part.vertices), 1))
        elif isinstance(mesh.visual, trimesh.visual.TextureVisuals) and image is not None:
            # an imported home's textured surface, a picture or a furniture model's texture: the
            # semantic mesh gets the image's mean colour
            part.uv = np.asarray(mesh.visual.uv, dtype=np.float32)
            part.texture = image.convert("RGB")
            part.double_sided = bool(mesh.metadata.get("double_sided"))
            part.colors = np.tile(np.array(mean_colour(part.texture), dtype=np.uint8), (len(part.vertices), 1))
        else:
            part.colors = np.asarray(mesh.visual.vertex_colors, dtype=np.uint8)
        parts.append(part)
    write_house(scene, directory / f"{scene.id}.house")
    write_glb(directory / f"{scene.id}.glb", parts)
    lights = getattr(house, "lights", None)
    if lights is not None:   # light baked once, with the house (roomenv/scene/light_bake.py)
        write_light(light_path(directory / f"{scene.id}.glb"), bake_parts(parts, lights, scene.metadata.get("seed", 0)))
    merged = SceneMesh(parts).merged()
    colors = np.concatenate([p.colors for p in parts])
    write_semantic_ply(directory / f"{scene.id}_semantic.ply", *merged, colors)
    (directory / f"{scene.id}_roomenv.json").write_text(json.dumps(scene.metadata, indent=1) + "\n")
    return directory
