"""Top-down floor plans of a Scene: room outlines coloured by label, object footprints and labels."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from roomenv import labels  # noqa: E402
from roomenv.scene.model import Scene  # noqa: E402
from roomenv.errors import ConfigError

ROOM_COLOURS = {label: plt.get_cmap("tab20", 23)(i) for i, label in enumerate(labels.ROOM_LABELS)}
SKIPPED_OBJECTS = {None}


def room_outline(room) -> np.ndarray:
    if room.floor_polygon is not None:
        return room.floor_polygon
    (x0, y0), (x1, y1) = room.box.lo[:2], room.box.hi[:2]
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def plot_plan(scene: Scene, ax, level: int | None = None, label_objects: bool = True):
    rooms = [r for r in scene.rooms if level is None or r.level_id == level]
    for room in rooms:
        colour = ROOM_COLOURS.get(room.label, (0.85, 0.85, 0.85, 1.0))
        ax.add_patch(Polygon(room_outline(room), closed=True, facecolor=(*colour[:3], 0.35),
                             edgecolor="black", linewidth=1.5))
        cx, cy = room.box.center[:2]
        ax.text(cx, cy, f"{room.label or room.region_code}\n#{room.id}", ha="center", va="center",
                fontsize=8, weight="bold", alpha=0.8)
    room_ids = {r.id for r in rooms}
    for obj in scene.objects:
        if obj.room_id not in room_ids or obj.nyu_class is None:
            continue
        corners = obj.obb.corners()
        footprint = corners[[0, 2, 6, 4], :2] if np.allclose(obj.obb.axis0[2], 0) else corners[:, :2]
        hull = _convex_hull(footprint)
        structural = obj.nyu_class in ("door", "window")
        ax.add_patch(Polygon(hull, closed=True, facecolor="white" if not structural else "none",
                             edgecolor="dimgray" if not structural else "tab:red", linewidth=0.7))
        if label_objects and not structural:
            x, y = obj.position[:2]
            ax.text(x, y, obj.nyu_class, fontsize=5, ha="center", va="center", color="black")
    all_xy = np.concatenate([room_outline(r) for r in rooms])
    pad = 0.5
    ax.set_xlim(all_xy[:, 0].min() - pad, all_xy[:, 0].max() + pad)
    ax.set_ylim(all_xy[:, 1].min() - pad, all_xy[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _convex_hull(points: np.ndarray) -> np.ndarray:
    points = np.unique(np.round(points, 6), axis=0)
    if len(points) < 3:
        return points
    from scipy.spatial import ConvexHull

    return points[ConvexHull(points).vertices]


def save_preview(scene: Scene, out: str | Path, dpi: int = 150) -> Path:
    """Write a PNG with one plan per level."""
    levels = sorted({r.level_id for r in scene.rooms})
    if not levels:
        raise ConfigError(f"scene {scene.id!r} has no rooms to draw")
    fig, axes = plt.subplots(1, len(levels), figsize=(8 * len(levels), 7), squeeze=False)
    for ax, level in zip(axes[0], levels):
        plot_plan(scene, ax, level)
        ax.set_title(f"{scene.id} - level {level}")
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out
