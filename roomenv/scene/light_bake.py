"""Light baked into a scene's vertices when the scene is built: the lights homes have, with soft
shadows and one diffuse bounce, computed once on the embree ray-caster and stored beside the mesh.

Lights (:func:`scene_lights`): a ceiling lamp in every room (two in a long one), the lamps,
chandeliers and lights among its objects, and daylight through its windows (a few sample points
on each pane, emitting to both sides, brightest straight through the pane). For every vertex
(:func:`bake_light`): direct light from each light of the vertex's room (``reach``), through
SHADOW_RAYS shadow rays to points spread over the light's radius (the same points for every vertex:
soft shadows without speckle), times the cosine at the vertex (both sides of a
surface: furniture models are often open or inconsistently wound) over the distance squared; then
one diffuse bounce gathered along BOUNCE_RAYS stratified cosine-weighted rays over the vertex's
open side, each ray bringing the direct light and albedo of the face it meets (nothing from a face's
unlit side) (so corners, the floor under a table, the
inside of a cupboard get less). Nothing else adds light: a sealed box with its lamp outside is
black inside. The result is irradiance in linear RGB (1 ~ a well-lit surface), deterministic for a
seed: the renderer multiplies each surface's linear albedo by it, tone-maps and writes sRGB.

Matterport3D scans carry their real light in their textures and are never baked.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from roomenv.scene.model import Scene

#: linear RGB colour of each kind of light
COLOURS = {"ceiling": (1.0, 0.93, 0.82), "lamp": (1.0, 0.82, 0.62), "daylight": (0.82, 0.9, 1.0)}
#: intensity (irradiance at 1 m, head on) of each kind of light
POWER = {"ceiling": 2.2, "lamp": 0.7, "daylight": 1.1}
#: labels of objects that give light
LIGHT_LABELS = ("lamp", "chandelier", "light")
#: metres beyond which a light is left out of a vertex's sum (walls stop it long before)
REACH = 9.0
BOUNCE_RAYS = 16
SHADOW_RAYS = 2
#: metres beyond its room's box that a room's lights reach (through the wall's thickness, a doorway)
MARGIN = 0.5
#: metres: a side of a surface whose rays stop this soon on average (a ray stopped d < 1 m off
#: counts d, later or never 1) is inside something
CLOSED = 0.25
#: metres a ray starts off its surface
OFFSET = 2e-3
#: metres: a surface this close in front of a vertex and facing back at it is the model's second
#: copy of the same surface (some models carry a surface twice, millimetres apart, wound oppositely)
TWIN = 0.01
#: a light's distance is never taken below this (no singular hot spots at a lamp's shade)
MIN_DISTANCE = 0.3
#: metres: the longest edge of a triangle the bake lights (its resolution on walls, floors, ceilings)
LIGHT_CELL = 0.4
#: triangles a mesh is split into at most for the bake
MAX_SPLIT_TRIANGLES = 4_000_000
#: file beside a scene's mesh that holds its baked light (float16, one RGB per vertex of the glb)
SUFFIX = "_light.npy"


def bake_enabled() -> bool:
    """Whether generated houses get their light baked: on unless ``ROOMENV_BAKE_LIGHT=0`` (the test
    suite's houses, which are drawn with flat shading and generated in a third of the time)."""
    return os.environ.get("ROOMENV_BAKE_LIGHT", "1") != "0"


@dataclass(frozen=True)
class Light:
    position: tuple[float, float, float]
    colour: tuple[float, float, float]
    power: float
    radius: float                             # metres over which its shadow rays spread (soft shadows)
    facing: tuple[float, float, float] | None = None   # a window's pane normal (emits along +-facing)
    #: (lo, hi) corners of the box it lights (its room, a little beyond its walls): walls stop the rest
    reach: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None


def scene_lights(scene: Scene, lamps=None) -> list[Light]:
    """The lights of a scene: a ceiling lamp per room, its lamp objects, daylight through windows.

    ``lamps``: the scene's own lights as (object, power) pairs (an imported home's ``<light>``
    pieces, power 0-1 with Sweet Home 3D's default 0.5 giving a generated lamp's light), in place of
    the objects labelled as lamps. Every room gets its ceiling lamp, as a generated house's rooms
    do (so that a home and a generated house are lit alike)."""
    lights = []
    boxes = {room.id: (tuple(map(float, room.box.lo - MARGIN)), tuple(map(float, room.box.hi + MARGIN)))
             for room in scene.rooms}
    if lamps is None:
        powers = {obj.id: 0.5 for obj in scene.objects if obj.nyu_class in LIGHT_LABELS}
    else:
        powers = {obj.id: power for obj, power in lamps}
    for room in scene.rooms:
        lights += _ceiling_lamps(room, boxes[room.id])
    for obj in scene.objects:
        if obj.id in powers:
            top = obj.obb.center + np.array([0, 0, 0.8 * obj.obb.radii[2]])
            lights.append(Light(tuple(map(float, top)), COLOURS["lamp"], POWER["lamp"] * float(powers[obj.id]) / 0.5,
                                0.1, reach=boxes.get(obj.room_id)))
        elif obj.nyu_class == "window":
            lights += _daylight(obj, boxes.get(obj.room_id))
    return lights


def _ceiling_lamps(room, reach) -> list[Light]:
    """One lamp under the ceiling at the room's middle; two along a long room."""
    lo, hi = room.box.lo, room.box.hi
    size = hi - lo
    z = lo[2] + room.height - 0.25
    long_axis = int(np.argmax(size[:2]))
    count = 2 if size[long_axis] > 1.9 * max(size[1 - long_axis], 1.0) and size[long_axis] > 4.0 else 1
    lights = []
    for k in range(count):
        point = (lo + hi) / 2
        if count == 2:
            point[long_axis] = lo[long_axis] + size[long_axis] * (k + 0.5) / 2
        lights.append(Light((float(point[0]), float(point[1]), float(z)), COLOURS["ceiling"], POWER["ceiling"],
                            0.25, reach=reach))
    return lights


def _daylight(window, reach) -> list[Light]:
    """A few points over a window's pane, emitting to both sides, brightest straight through it."""
    obb = window.obb
    axes = np.stack([obb.axis0, obb.axis1, np.cross(obb.axis0, obb.axis1)])
    thin = int(np.argmin(obb.radii))
    along = int(np.argmax(np.where(np.arange(3) == 2, -1, obb.radii)))   # its horizontal extent
    width = 2 * obb.radii[along]
    n = max(1, min(4, int(round(width / 0.6))))
    return [Light(tuple(map(float, obb.center + axes[along] * obb.radii[along] * ((k + 0.5) / n * 2 - 1))),
                  COLOURS["daylight"], POWER["daylight"] * width / n, 0.3, tuple(map(float, axes[thin])), reach)
            for k in range(n)]


def split_long_triangles(mesh: trimesh.Trimesh, ids: np.ndarray, max_edge: float = LIGHT_CELL,
                         max_triangles: int | None = None):
    """(mesh, per-face ids) with every triangle whose longest edge exceeds ``max_edge`` cut in four,
    again until none does (at most 8 rounds): the bake stores light per vertex, so a wall of two
    triangles would take one light over its whole length. Texture coordinates and vertex colours
    are interpolated at the new vertices, each new face keeps its triangle's id, the texture image
    is kept. A mesh that would pass ``max_triangles`` (default MAX_SPLIT_TRIANGLES) stops short of
    it (with a warning): a kilometre-wide floor is baked on larger triangles rather than exhausting
    memory."""
    limit = MAX_SPLIT_TRIANGLES if max_triangles is None else max_triangles
    vertices, faces, ids = np.asarray(mesh.vertices), np.asarray(mesh.faces), np.asarray(ids)
    textured = isinstance(mesh.visual, trimesh.visual.TextureVisuals) and mesh.visual.uv is not None
    attributes = {"uv": np.asarray(mesh.visual.uv, dtype=np.float64)} if textured else \
        {"colour": np.asarray(mesh.visual.vertex_colors, dtype=np.float64)}
    for _ in range(8):
        corners = vertices[faces]
        longest = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)
        long = longest > max_edge
        if not long.any():
            break
        if len(faces) + 3 * int(long.sum()) > limit:
            warnings.warn(f"a mesh of {len(faces):,} triangles would pass {limit:,} split to "
                          f"{max_edge} m edges: its light is baked on triangles up to {longest.max():.1f} m", stacklevel=2)
            break
        vertices, new_faces, attributes = trimesh.remesh.subdivide(vertices, faces, np.nonzero(long)[0], attributes)
        ids = np.concatenate([ids[~long], np.repeat(ids[long], 4)])   # subdivide's order: kept faces, then 4 each
        faces = new_faces
    split = trimesh.Trimesh(vertices, faces, process=False)
    if textured:
        split.visual = trimesh.visual.TextureVisuals(uv=attributes["uv"], material=mesh.visual.material)
    else:
        split.visual = trimesh.visual.ColorVisuals(split, vertex_colors=np.round(attributes["colour"]).astype(np.uint8))
    return split, ids


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(vertex normals, face normals) of a triangle mesh."""
    face_normals = np.asarray(trimesh.Trimesh(vertices, faces, process=False).face_normals)
    normals = np.zeros_like(vertices)
    np.add.at(normals, faces.reshape(-1), np.repeat(face_normals, 3, axis=0))
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    return np.where(length > 1e-9, normals / np.maximum(length, 1e-9), [0.0, 0.0, 1.0]), face_normals


def _cosine_directions(normals: np.ndarray, rng: np.random.Generator, count: int) -> np.ndarray:
    """(V, count, 3) cosine-weighted directions about each normal: one stratified pattern of
    ``count`` directions for every vertex (neighbours sample alike, so the result is smooth, not
    speckled)."""
    strata = int(np.ceil(np.sqrt(count)))
    cells = np.arange(count)
    u1 = ((cells % strata) + rng.random(count)) / strata
    u2 = ((cells // strata) + rng.random(count)) / int(np.ceil(count / strata))
    u1, u2 = np.broadcast_to(u1, (len(normals), count)), np.broadcast_to(u2, (len(normals), count))
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    local = np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u1)], axis=-1)
    helper = np.where(np.abs(normals[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    tangent = np.cross(helper, normals)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    bitangent = np.cross(normals, tangent)
    return (local[..., :1] * tangent[:, None] + local[..., 1:2] * bitangent[:, None]
            + local[..., 2:] * normals[:, None])


def bake_light(vertices: np.ndarray, faces: np.ndarray, albedo: np.ndarray, lights: list[Light],
               seed: int = 0, bounce_rays: int = BOUNCE_RAYS, shadow_rays: int = SHADOW_RAYS) -> np.ndarray:
    """(V, 3) float32 linear irradiance at each vertex of the triangle mesh (``albedo``: (V, 3)
    linear reflectance, for the bounce)."""
    vertices, faces, intersector, normals, face_normals, first, shared = _surface(vertices, faces)
    rng = np.random.default_rng([int(seed), 7])
    direct = _direct_and_bounce(intersector, vertices[first], normals[first], faces, face_normals, shared, albedo,
                                lights, rng, bounce_rays, shadow_rays)
    return direct[shared].astype(np.float32)


def open_sides(vertices: np.ndarray, faces: np.ndarray, seed: int = 0) -> np.ndarray:
    """(V, 3) the unit normal of the side of the surface that :func:`bake_light` lights at each vertex
    (the same for the same seed): a path tracer given these sides computes the same quantity
    (benchmarks/bench_baker.py)."""
    vertices, faces, intersector, normals, face_normals, first, shared = _surface(vertices, faces)
    side, _ = _open_side(intersector, vertices[first], normals[first], face_normals,
                         np.random.default_rng([int(seed), 7]))
    return side[shared]


def _surface(vertices, faces):
    """(vertices, faces, embree scene, vertex normals, face normals, first, shared) of a mesh: its
    corners that coincide and face the same way share one result (``first``: the corner standing for
    each such point, ``shared``: each corner's point), so the light varies smoothly across a surface
    instead of by the triangle."""
    from embreex import mesh_construction, rtcore_scene

    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    intersector = rtcore_scene.EmbreeScene()
    mesh_construction.TriangleMesh(intersector, vertices.astype(np.float32), faces.astype(np.int32))
    corner_normals, face_normals = _vertex_normals(vertices, faces)
    key = np.concatenate([np.round(vertices, 4), np.round(corner_normals, 2)], axis=1)
    _, first, shared = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return vertices, faces, intersector, corner_normals, face_normals, first, shared.ravel()


def _direct_and_bounce(intersector, vertices, normals, faces, face_normals, shared, albedo, lights, rng, bounce_rays,
                       shadow_rays):
    """Irradiance at ``vertices`` (unique points with their ``normals``); ``faces`` index the
    corners, ``shared`` maps each corner to its point, ``albedo`` is per corner."""
    side, start = _open_side(intersector, vertices, normals, face_normals, rng)
    origins = vertices + start[:, None] * side
    direct = np.zeros((len(vertices), 3))
    for light in lights:
        position = np.asarray(light.position)
        within = np.linalg.norm(vertices - position, axis=1) < REACH
        if light.reach is not None:
            within &= np.all((vertices >= light.reach[0]) & (vertices <= light.reach[1]), axis=1)
        near = np.flatnonzero(within)
        if not len(near):
            continue
        for _ in range(shadow_rays):   # points spread over the light: soft shadows
            target = position + rng.normal(size=3) * light.radius / 2   # the same point for all vertices
            offset = target - origins[near]
            distance = np.linalg.norm(offset, axis=1)
            direction = offset / np.maximum(distance, 1e-9)[:, None]
            cosine = np.abs(np.einsum("ij,ij->i", direction, side[near]))
            if light.facing is not None:   # a window shines through its pane, little along it
                cosine *= np.abs(direction @ np.asarray(light.facing))
            visible = ~_occluded(intersector, origins[near], direction, distance - 0.05)
            amount = light.power * cosine * visible / np.maximum(distance, MIN_DISTANCE) ** 2 / shadow_rays
            direct[near] += amount[:, None] * np.asarray(light.colour)
    # one bounce: what the cosine-weighted rays meet gives back its albedo times its direct light
    rays = _cosine_directions(side, rng, bounce_rays).reshape(-1, 3)
    hit, _ = _cast(intersector, np.repeat(origins, bounce_rays, axis=0), rays)
    face_light = (direct[shared][faces] * albedo[faces]).mean(axis=1)   # outgoing (x pi) of each face
    face_side = side[shared][faces].sum(axis=1)   # the side of each face its light is on
    # a ray meeting a face from its unlit side (the inside of a wall) brings nothing back
    front = np.einsum("ij,ij->i", rays, face_side[np.maximum(hit, 0)]) < 0
    gathered = np.where(((hit >= 0) & front)[:, None], face_light[np.maximum(hit, 0)], 0.0)
    bounce = gathered.reshape(len(vertices), bounce_rays, 3).mean(axis=1)
    return direct + bounce


def _open_side(intersector, vertices, normals, face_normals, rng) -> tuple[np.ndarray, np.ndarray]:
    """((V, 3) the normal of each vertex's open side, (V,) metres its rays start off the surface
    there): the side its surface faces, unless rays from
    there are soon stopped (mean distance under CLOSED: the inside of a model whose winding is the
    wrong way round) and the other side is more open. A ray that leaves the scene counts as open (a
    floor with open sky below it keeps its room side, though rays from there meet the walls).

    Where the surface has a twin (most probe rays meet, within TWIN, a face turned back at it), both
    sides are judged beyond the twin: the copy under a model's outer surface and the copy over it
    then take the same, outer, side and get the same light (judged at the twin, the under copy
    would take the model's inside and z-fight dark with the lit copy); their rays start beyond
    the twin, which would otherwise shadow them."""
    probe = _cosine_directions(normals, rng, 4)

    def openness(start: float, rows: np.ndarray, sign: float):
        hit, distance = _cast(intersector, np.repeat(vertices[rows] + sign * start * normals[rows], 4, axis=0),
                              (sign * probe[rows]).reshape(-1, 3))
        return hit, distance, np.where(hit < 0, 1.0, np.minimum(distance, 1.0)).reshape(-1, 4).mean(axis=1)

    every = np.arange(len(vertices))
    hit, distance, front = openness(OFFSET, every, 1.0)
    back = openness(OFFSET, every, -1.0)[2]
    flip = (front < CLOSED) & (back > front)
    facing_back = np.einsum("ij,ij->i", face_normals[np.maximum(hit, 0)], np.repeat(normals, 4, axis=0)) < -0.9
    twinned = np.flatnonzero(((hit >= 0) & (distance < TWIN) & facing_back).reshape(-1, 4).sum(axis=1) >= 3)
    if len(twinned):
        beyond_front, beyond_back = (openness(TWIN, twinned, sign)[2] for sign in (1.0, -1.0))
        flip[twinned] = beyond_back > beyond_front
    start = np.full(len(vertices), OFFSET)
    start[twinned] = TWIN
    return np.where(flip, -1.0, 1.0)[:, None] * normals, start


def _cast(scene, origins, directions):
    """(first triangle hit or -1, distance) of unit-direction rays, on embree directly."""
    result = scene.run(np.ascontiguousarray(origins, dtype=np.float32),
                       np.ascontiguousarray(directions, dtype=np.float32), output=1)
    triangles = result["primID"].astype(np.int64)
    return triangles, np.where(triangles >= 0, result["tfar"].astype(np.float64), np.inf)


def _occluded(scene, origins, directions, distance) -> np.ndarray:
    """Whether anything lies along each unit-direction ray within ``distance``."""
    return scene.run(np.ascontiguousarray(origins, dtype=np.float32), np.ascontiguousarray(directions, dtype=np.float32),
                     dists=np.ascontiguousarray(np.maximum(distance, 1e-4), dtype=np.float32), query="OCCLUDED") >= 0


def write_light(path: Path, light: np.ndarray):
    np.save(path, np.asarray(light, dtype=np.float16), allow_pickle=False)


def light_path(glb_path: Path) -> Path:
    glb_path = Path(glb_path)
    return glb_path.with_name(glb_path.stem + SUFFIX)


def read_light(path: Path, n_vertices: int) -> np.ndarray | None:
    """The baked light beside a mesh (None where there is none); a file that is not one light per
    vertex of the mesh is warned about and left unused (the mesh is drawn with flat shading)."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        light = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as error:
        warnings.warn(f"{path}: baked light cannot be read ({type(error).__name__}): drawn unlit", stacklevel=2)
        return None
    if light.shape != (n_vertices, 3) or not np.isfinite(light).all() or (light < 0).any():
        warnings.warn(f"{path}: baked light of shape {light.shape} does not fit the mesh's {n_vertices} vertices "
                      "(or holds negative or non-finite values): drawn unlit", stacklevel=2)
        return None
    return light.astype(np.float32)


def bake_parts(parts, lights: list[Light], seed: int) -> np.ndarray:
    """The baked light of a scene's mesh parts (MeshPart with vertices, faces, sRGB colours), in
    their order: what :func:`write_light` stores."""
    vertices, faces, albedo, offset = [], [], [], 0
    for part in parts:
        vertices.append(part.vertices)
        faces.append(part.faces + offset)
        offset += len(part.vertices)
        albedo.append(srgb_to_linear(np.asarray(part.colors[:, :3], dtype=np.float64) / 255.0))
    return bake_light(np.concatenate(vertices), np.concatenate(faces), np.concatenate(albedo), lights, seed)


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
