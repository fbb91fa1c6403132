"""Top-down free space of a room and camera-pose sampling (the paper's image protocol).

For a room: a grid of 0.1 m cells at the room's floor height over its bounding box. A ray cast down
from ``band_top`` (1.5 m) above the floor finds, per cell, the highest surface below that height:
the cell is floor when that surface is the floor itself (an upward face within 0.1 m of the floor
height), occupied when it is something 0.2-1.5 m above the floor. A second ray cast up from the
floor marks cells under something lower than 1.5 m (a table top) and cells inside solids (it meets
an upward face from within, as in a wall). Occupied cells and the room's edges are dilated by the agent's radius (AGENT_RADIUS, as habitat
erodes its navmesh); free cells are the floor cells that stay, in the room's largest connected region
of them (as habitat keeps its navmesh's largest island): a pocket walled in by furniture is not
free, so every pose can be walked to from every other. Poses: up to 100 free cells sampled without
replacement, each with a uniformly random yaw, the camera ``camera_height`` above the floor.

Vertical rays cannot see into hollow models (a fridge shell without a bottom face), so cells inside
an annotated object's oriented box within the band (walls, floors, doors and windows aside) are
occupied too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from roomenv.errors import RoomenvError
from roomenv.scene.model import Room
from roomenv.sim.raycast import RayCaster

CELL = 0.1
MAX_CELLS = 4_000_000   # 200 m x 200 m at 0.1 m: bigger rooms are corrupt data, not rooms
BAND = (0.2, 1.5)
FLOOR_TOLERANCE = 0.1
#: metres the agent keeps from every wall and piece of furniture (habitat erodes its navmesh by the
#: agent's radius the same way): a camera never stands within the renderer's near plane of a surface
AGENT_RADIUS = 0.25


class FreeSpaceError(RoomenvError, ValueError):
    """A room whose free space cannot be computed (implausibly large)."""


@dataclass
class FreeSpaceGrid:
    """Boolean maps over a room's box; row i is y = origin_y + (i + 0.5) * cell, column j is x."""

    origin: np.ndarray      # (x, y) of the grid corner
    cell: float
    floor_z: float
    floor: np.ndarray       # (H, W) standable floor seen from above
    occupied: np.ndarray    # (H, W) something 0.2-1.5 m above the floor
    free: np.ndarray        # (H, W) floor, not within the agent's radius of occupied, one region

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape

    def cell_center(self, rows, cols) -> np.ndarray:
        rows, cols = np.asarray(rows), np.asarray(cols)
        return np.stack([self.origin[0] + (cols + 0.5) * self.cell,
                         self.origin[1] + (rows + 0.5) * self.cell], axis=-1)

    def cell_of(self, x: float, y: float) -> tuple[int, int] | None:
        col = int(np.floor((x - self.origin[0]) / self.cell))
        row = int(np.floor((y - self.origin[1]) / self.cell))
        if 0 <= row < self.free.shape[0] and 0 <= col < self.free.shape[1]:
            return row, col
        return None

    def is_free(self, x: float, y: float) -> bool:
        cell = self.cell_of(x, y)
        return cell is not None and bool(self.free[cell])


PASSABLE = {None, "door", "window"}  # labels whose boxes do not block (structure, doorways)


def _inside_objects(centers: np.ndarray, objects, floor_z: float, band) -> np.ndarray:
    """Cells whose column meets an object's oriented box between band[0] and band[1]."""
    inside = np.zeros(len(centers), dtype=bool)
    heights = np.linspace(band[0], band[1], 6) + floor_z
    for obj in objects:
        if obj.nyu_class in PASSABLE:
            continue
        obb = obj.obb
        axes = np.stack([obb.axis0, obb.axis1, np.cross(obb.axis0, obb.axis1)])
        reach = np.abs(axes[:, :2]).T @ obb.radii   # half the box's extent in x and y
        near = np.flatnonzero(np.all(np.abs(centers - obb.center[:2]) <= reach + 1e-9, axis=1))
        if not len(near):   # only cells under the box's footprint can be inside it
            continue
        for z in heights:
            local = (np.column_stack([centers[near], np.full(len(near), z)]) - obb.center) @ axes.T
            inside[near] |= np.all(np.abs(local) <= obb.radii, axis=1)
    return inside


def compute_free_space(raycaster: RayCaster, room: Room, cell: float = CELL, band=BAND,
                       objects=()) -> FreeSpaceGrid:
    lo, hi = room.box.lo[:2], room.box.hi[:2]
    cols = max(1, int(np.ceil((hi[0] - lo[0]) / cell - 1e-6)))
    rows = max(1, int(np.ceil((hi[1] - lo[1]) / cell - 1e-6)))
    if rows * cols > MAX_CELLS:
        raise FreeSpaceError(f"room {room.id} is {hi[0] - lo[0]:.1f} x {hi[1] - lo[1]:.1f} m: its free-space grid "
                             f"would have {rows * cols:,} cells of {cell} m, more than {MAX_CELLS:,}")
    centers = np.stack(np.meshgrid(lo[0] + (np.arange(cols) + 0.5) * cell,
                                   lo[1] + (np.arange(rows) + 0.5) * cell), axis=-1).reshape(-1, 2)
    top = room.floor_z + band[1]
    origins = np.column_stack([centers, np.full(len(centers), top)])
    directions = np.tile([0.0, 0.0, -1.0], (len(centers), 1))
    triangles, distance = raycaster.cast(origins, directions)
    hit = triangles >= 0
    height = np.where(hit, band[1] - distance, -np.inf)          # above the floor
    facing_up = np.zeros(len(centers), dtype=bool)
    facing_up[hit] = raycaster.normals[triangles[hit], 2] > 0.5
    inside_solid = hit & ~facing_up & (raycaster.normals[np.maximum(triangles, 0), 2] < -0.5)
    # A ray cast up from just above the floor that meets an upward face started inside a solid
    # (a wall standing on the floor, whose bottom face is coplanar with the floor's top).
    up_origins = np.column_stack([centers, np.full(len(centers), room.floor_z + 0.02)])
    up_tri, up_distance = raycaster.cast(up_origins, -directions)
    up_hit = up_tri >= 0
    inside_solid |= up_hit & (raycaster.normals[np.maximum(up_tri, 0), 2] > 0.5)
    inside_solid |= up_hit & (up_distance + 0.02 < band[1])   # something overhead, lower than the band top
    in_room = np.all((centers >= room.box.lo[:2]) & (centers <= room.box.hi[:2]), axis=1)
    if room.floor_polygon is not None and len(room.floor_polygon) >= 3:   # an L-shaped room's box holds
        import shapely                                                     # part of its neighbours

        in_room &= shapely.contains_xy(shapely.Polygon(room.floor_polygon).buffer(cell / 2), centers[:, 0], centers[:, 1])
    floor = hit & facing_up & (np.abs(height) <= FLOOR_TOLERANCE) & in_room
    occupied = (hit & (height >= band[0])) | inside_solid | _inside_objects(centers, objects, room.floor_z, band)
    floor, occupied = floor.reshape(rows, cols), occupied.reshape(rows, cols)
    blocked = ndimage.binary_dilation(occupied | ~floor, structure=agent_disk(cell), border_value=0)
    free = largest_region(floor & ~blocked)
    return FreeSpaceGrid(np.asarray(lo, dtype=np.float64), cell, room.floor_z, floor, occupied, free)


def largest_region(cells: np.ndarray) -> np.ndarray:
    """The largest 8-connected region of the True cells (the first in row-major order of those
    tied for largest); all False where there are none."""
    regions, count = ndimage.label(cells, structure=np.ones((3, 3), bool))
    if count <= 1:
        return cells.copy()
    sizes = np.bincount(regions.ravel())[1:]
    return regions == int(np.argmax(sizes)) + 1


def agent_disk(cell: float, radius: float = AGENT_RADIUS) -> np.ndarray:
    """The cells whose centres lie within ``radius`` of a cell's centre (at least its 3x3 block): what
    dilating the obstacles by it keeps the agent from."""
    reach = max(1, int(np.floor(radius / cell + 1e-9)))
    offsets = np.arange(-reach, reach + 1)
    distance = np.hypot(*np.meshgrid(offsets, offsets)) * cell
    return (distance <= radius + 1e-9) | (np.abs(np.meshgrid(offsets, offsets)).max(axis=0) <= 1)


@dataclass(frozen=True)
class Pose:
    x: float
    y: float
    z: float
    yaw: float

    @property
    def position(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.z)


def sample_camera_poses(grid: FreeSpaceGrid, rng: np.random.Generator, max_poses: int = 100,
                        camera_height: float = 1.5) -> list[Pose]:
    """Up to ``max_poses`` free cells without replacement, each with a uniform random yaw."""
    rows, cols = np.nonzero(grid.free)
    if len(rows) == 0:
        return []
    count = min(max_poses, len(rows))
    chosen = rng.choice(len(rows), size=count, replace=False)
    yaws = rng.uniform(0.0, 2 * np.pi, size=count)
    centers = grid.cell_center(rows[chosen], cols[chosen])
    z = grid.floor_z + camera_height
    return [Pose(float(x), float(y), float(z), float(yaw)) for (x, y), yaw in zip(centers, yaws)]


def draw_free_space(grid: FreeSpaceGrid, poses: list[Pose], current: Pose | None = None,
                    size: int = 256) -> np.ndarray:
    """A top-down RGB map (north up): free white, occupied dark, other grey; poses as blue dots
    with a heading tick, the current pose in red."""
    image = np.full((size, size, 3), 235, dtype=np.uint8)
    rows, cols = grid.shape
    scale = size / max(rows, cols)
    yy, xx = np.mgrid[0:size, 0:size]
    r = np.clip(((size - 1 - yy) / scale).astype(int), 0, rows - 1)
    c = np.clip((xx / scale).astype(int), 0, cols - 1)
    inside = (yy >= size - rows * scale) & (xx < cols * scale)
    colour = np.where(grid.free[r, c, None], [255, 255, 255],
                      np.where(grid.occupied[r, c, None], [70, 70, 80], [160, 160, 160]))
    image[inside] = colour[inside]

    def mark(pose: Pose, rgb, radius):
        px = (pose.x - grid.origin[0]) / grid.cell * scale
        py = size - 1 - (pose.y - grid.origin[1]) / grid.cell * scale
        image[(xx - px) ** 2 + (yy - py) ** 2 <= radius ** 2] = rgb
        for t in np.linspace(0, radius * 3, 12):
            x, y = int(px + t * np.cos(pose.yaw)), int(py - t * np.sin(pose.yaw))
            if 0 <= x < size and 0 <= y < size:
                image[y, x] = rgb

    for pose in poses:
        mark(pose, (40, 120, 220), max(1, size // 120))
    if current is not None:
        mark(current, (220, 40, 40), max(2, size // 60))
    return image
