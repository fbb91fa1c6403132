"""A generated house's floor plan: its rooms (:class:`PlanRoom`), doors and windows
(:class:`Opening`), where each piece stands (:class:`Placement`), and what a room holds so far
(:class:`RoomOccupancy`: floor footprints, wall spans, surfaces, door clearances and the standing
room the agent keeps)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy import ndimage

from roomenv.scene.furniture import CatalogueEntry
from roomenv.scene.materials import RoomSurfaces

WALL = 0.06          # half-thickness of a wall, inside each room
DOOR_WIDTH, DOOR_HEIGHT = 0.9, 2.1
WINDOW_SILL, WINDOW_TOP = 0.9, 2.1
DOOR_CLEARANCE = 1.0
MAX_FLOOR_COVER = 0.5
CORRIDOR = 0.8       # width kept free along a hallway
#: floor a room keeps for the agent to stand on: its cells (STANDING_CELL a side) at least
#: STANDING_CLEARANCE from the walls and from every floor piece's footprint (the agent's radius,
#: as roomenv.sim.freespace keeps it), in square metres
MIN_STANDING_AREA, STANDING_CELL, STANDING_CLEARANCE = 1.0, 0.1, 0.25
#: what hangs lower than this (metres above the floor) is in the agent's way, as floor pieces are
AGENT_HEIGHT = 1.5


def _front(yaw: float) -> tuple[float, float]:
    """The direction a placement with this yaw faces (yaw 0 faces -y; see HouseGenerator._try_wall)."""
    return (math.sin(yaw), -math.cos(yaw))


def _along(yaw: float) -> tuple[float, float]:
    """The direction along its back, to its right."""
    return (math.cos(yaw), math.sin(yaw))


@dataclass
class Opening:
    """A door or window cut into the wall line ``axis`` = ``coord`` between s0 and s1."""

    kind: str          # "door" or "window"
    axis: str          # "x": wall at x = coord (runs along y); "y": wall at y = coord (runs along x)
    coord: float
    s0: float
    s1: float
    rooms: tuple[int, ...]

    @property
    def z_range(self) -> tuple[float, float]:
        return (0.0, DOOR_HEIGHT) if self.kind == "door" else (WINDOW_SILL, WINDOW_TOP)


@dataclass
class PlanRoom:
    index: int
    label: str
    rect: tuple[float, float, float, float]   # x0, y0, x1, y1
    level: int
    floor_z: float
    height: float
    surfaces: RoomSurfaces | None = None   # its floor's, walls' and ceiling's materials


@dataclass
class Placement:
    """A placed object: footprint centre, size (w, d, h) in its local frame, yaw (radians), base z."""

    label: str
    room: int
    center: tuple[float, float]
    size: tuple[float, float, float]
    yaw: float
    z: float
    entry: CatalogueEntry | None = None   # furniture model; None: a primitive (or ``mesh``)
    mesh: trimesh.Trimesh | None = None    # explicit geometry (door frames, windows, stairs)

    def footprint(self) -> tuple[float, float, float, float]:
        w, d = self.size[:2]
        if abs(math.sin(self.yaw)) > 0.5:
            w, d = d, w
        return (self.center[0] - w / 2, self.center[1] - d / 2, self.center[0] + w / 2,
                self.center[1] + d / 2)


def _overlap(a, b, margin=0.0) -> bool:
    return a[0] < b[2] - margin and b[0] < a[2] - margin and a[1] < b[3] - margin and b[1] < a[3] - margin


def _interpenetrate(a: Placement, b: Placement, margin: float = 1e-3) -> bool:
    """Whether two placements' boxes share volume (more than ``margin`` deep on every axis): one
    resting on another, or hung flush beside it, only touches it."""
    fa, fb = a.footprint(), b.footprint()
    return _overlap(fa, fb, margin) and min(a.z + a.size[2], b.z + b.size[2]) - max(a.z, b.z) > margin


def _area(r) -> float:
    return max(0.0, r[2] - r[0]) * max(0.0, r[3] - r[1])


class RoomOccupancy:
    """What is already in a room: floor footprints, wall spans, surface items, clearances."""

    def __init__(self, room: PlanRoom, inner):
        self.room, self.inner = room, inner
        self.placed: list[Placement] = []
        self.floor: list[tuple] = []       # footprints of floor-standing things
        self.low: list[tuple] = []         # footprints of wall-hung things lower than AGENT_HEIGHT
        self.keepout: list[tuple] = []     # door clearances
        self.wall_spans: list[tuple] = []  # (axis, coord, s0, s1, z0, z1) on the room's walls
        self.surface: list[tuple] = []     # (footprint, z) of things on hosts
        self.ceiling: list[tuple] = []
        self.openings: list[Opening] = []

    def add_opening(self, opening: Opening):
        self.openings.append(opening)
        z0, z1 = opening.z_range
        self.wall_spans.append((opening.axis, opening.coord, opening.s0 - 0.05, opening.s1 + 0.05, z0, z1))
        if opening.kind == "door":
            x0, y0, x1, y1 = self.room.rect
            s0, s1 = opening.s0 - 0.15, opening.s1 + 0.15
            if opening.axis == "y":
                self.keepout.append((s0, opening.coord - DOOR_CLEARANCE, s1, opening.coord + DOOR_CLEARANCE))
            else:
                self.keepout.append((opening.coord - DOOR_CLEARANCE, s0, opening.coord + DOOR_CLEARANCE, s1))

    def _walls_reached(self, p: Placement) -> list[tuple]:
        """Every wall of the room the placement's footprint reaches, as (axis, coord, s0, s1): a
        piece in a corner stands against two."""
        fx0, fy0, fx1, fy1 = p.footprint()
        x0, y0, x1, y1 = self.room.rect
        tol = WALL + 0.1
        walls = [("y", y0, fx0, fx1, fy0 - y0), ("y", y1, fx0, fx1, y1 - fy1),
                 ("x", x0, fy0, fy1, fx0 - x0), ("x", x1, fy0, fy1, x1 - fx1)]
        return [(axis, coord, s0, s1) for axis, coord, s0, s1, gap in walls if gap < tol]

    def _wall_of(self, p: Placement):
        """The wall a placement backs onto (its back is the side opposite its front), as
        (axis, coord, s0, s1), or None where its back is not against a wall."""
        back = -_front(p.yaw)[0], -_front(p.yaw)[1]
        x0, y0, x1, y1 = self.room.rect
        if abs(back[1]) > 0.5:
            behind = ("y", y0 if back[1] < 0 else y1)
        else:
            behind = ("x", x0 if back[0] < 0 else x1)
        return next((w for w in self._walls_reached(p) if w[:2] == behind), None)

    def _wall_conflict(self, p: Placement, z0: float, z1: float, skip_windows: bool = False) -> bool:
        """Whether the placement meets, on any wall it reaches, something already on that wall
        (a door, a window unless ``skip_windows``, a piece against it or hung on it)."""
        windows = {(o.axis, o.coord, o.s0 - 0.05, o.s1 + 0.05) for o in self.openings
                   if o.kind == "window"} if skip_windows else set()
        return any(a == axis and abs(c - coord) < 1e-6 and s0 < t1 and t0 < s1 and z0 < w1 and w0 < z1
                   and (a, c, t0, t1) not in windows
                   for axis, coord, s0, s1 in self._walls_reached(p)
                   for a, c, t0, t1, w0, w1 in self.wall_spans)

    def accept(self, p: Placement, kind: str) -> bool:
        fp = p.footprint()
        ix0, iy0, ix1, iy1 = self.inner
        inside = fp[0] >= ix0 - 1e-6 and fp[1] >= iy0 - 1e-6 and fp[2] <= ix1 + 1e-6 and fp[3] <= iy1 + 1e-6
        if not inside or any(_interpenetrate(p, q) for q in self.placed):
            return False
        z0, z1 = p.z, p.z + p.size[2]
        if kind in ("mounted", "curtain"):
            if self._wall_of(p) is None or self._wall_conflict(p, z0, z1, skip_windows=kind == "curtain"):
                return False
            if any(_overlap(fp, f) for f, top in self._floor_tops() if top > z0):
                return False
            if z0 < AGENT_HEIGHT:
                if not self._leaves_standing_room([*self.floor, *self.low, fp]):
                    return False
                self.low.append(fp)
            self._record_wall(p, z0, z1)
        elif kind == "ceiling":
            if any(_overlap(fp, c) for c in self.ceiling):
                return False
            self.ceiling.append(fp)
        elif kind in ("surface", "soft"):
            if any(_overlap(fp, s) for s, _ in self.surface):
                return False
            self.surface.append((fp, z0))
        else:
            if any(_overlap(fp, f) for f in self.floor) or any(_overlap(fp, k) for k in self.keepout):
                return False
            if self._wall_conflict(p, z0, z1):
                return False
            cover = sum(_area(f) for f in self.floor) + _area(fp)
            if cover > MAX_FLOOR_COVER * _area(self.inner) or \
                    not self._leaves_standing_room([*self.floor, *self.low, fp]):
                return False
            self.floor.append(fp)
            self._record_wall(p, z0, z1)
        self.placed.append(p)
        return True

    def standing_cells(self, footprints) -> np.ndarray:
        """The cells (STANDING_CELL a side) of the inner floor the agent could stand on with these
        floor footprints: at least STANDING_CLEARANCE from its edges and from every footprint."""
        ix0, iy0, ix1, iy1 = self.inner
        r = STANDING_CLEARANCE
        xs = np.arange(ix0 + r, ix1 - r, STANDING_CELL) + STANDING_CELL / 2
        ys = np.arange(iy0 + r, iy1 - r, STANDING_CELL) + STANDING_CELL / 2
        free = np.ones((len(ys), len(xs)), bool)
        for fx0, fy0, fx1, fy1 in footprints:
            free[np.ix_((ys > fy0 - r) & (ys < fy1 + r), (xs > fx0 - r) & (xs < fx1 + r))] = False
        return free

    def standing_area(self, footprints) -> float:
        """Square metres of :meth:`standing_cells`."""
        return float(self.standing_cells(footprints).sum()) * STANDING_CELL ** 2

    def _leaves_standing_room(self, footprints) -> bool:
        """Whether the room keeps MIN_STANDING_AREA to stand on with these footprints, all of it one
        region (8-connected cells): furniture never walls off a pocket the agent could not walk to."""
        cells = self.standing_cells(footprints)
        if cells.sum() * STANDING_CELL ** 2 < MIN_STANDING_AREA:
            return False
        return ndimage.label(cells, structure=np.ones((3, 3), bool))[1] <= 1

    def floor_cover(self) -> float:
        """The share of the room's inner floor that floor-standing things cover."""
        return sum(_area(f) for f in self.floor) / max(_area(self.inner), 1e-9)

    def wall_cover(self) -> float:
        """The share of the room's wall length that furniture (not doors or windows) stands against."""
        x0, y0, x1, y1 = self.room.rect
        perimeter = 2 * ((x1 - x0) + (y1 - y0))
        openings = {(o.axis, o.coord, o.s0 - 0.05, o.s1 + 0.05) for o in self.openings}
        spans = {(a, c, s0, s1) for a, c, s0, s1, _, _ in self.wall_spans if (a, c, s0, s1) not in openings}
        return sum(s1 - s0 for _, _, s0, s1 in spans) / perimeter

    def _floor_tops(self):
        """(footprint, top height) of the floor-standing things placed so far."""
        standing = set(self.floor)
        return [(fp, p.z + p.size[2]) for p in self.placed if (fp := p.footprint()) in standing]

    def _record_wall(self, p: Placement, z0: float, z1: float):
        for axis, coord, s0, s1 in self._walls_reached(p):
            self.wall_spans.append((axis, coord, s0, s1, z0, z1))
