"""Which objects a view shows through an opening - a doorway or a window - rather than in the room
the camera stands in, from the view's depth and semantic images alone.

A doorway is a hole in a wall with the wall going on above it (the lintel); a window, a hole with
wall above and below. So an object seen through one has, above it in the image, a wall, door or
window surface *nearer* to the camera than itself, below the ceiling. An object in the camera's
room has above it only what stands behind it (its wall) or the ceiling. An object counts as seen
through an opening when, in at least half of the image columns it covers, the nearest such surface
above its top pixel is at least ``MARGIN_M`` nearer (in horizontal distance) than the object's
median. The ceiling is the highest surface point the view shows; points within ``CEILING_BAND_M``
of it do not count (a ceiling seen above a far object is nearer than it, yet no opening).

On the built-in val houses (77 rooms x 2 start poses x 12 headings at 128 x 128), a fifth of the
labels a view showed had no object in the agent's room (1,264 of 6,377); the env's
``visible_in_room`` left out 92% of those and 0.4% of the others (22 of 5,113), so 98% of what it
left out was of other rooms (test houses: 88%, 0.8%, 96%).
"""

from __future__ import annotations

import numpy as np

from roomenv.sim.camera import Camera

MARGIN_M = 0.3
CEILING_BAND_M = 0.08


def surface_points(depth: np.ndarray, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """(horizontal distance from the camera, height) of each pixel's 3-D point, (H, W) each, float32;
    pixels without depth get an infinite distance."""
    offset = camera.depth_offsets(depth)
    horizontal = np.hypot(offset[0], offset[1]).astype(np.float32)
    horizontal[np.asarray(depth) <= 0] = np.inf
    return horizontal, (camera.position[2] + offset[2]).astype(np.float32)


def nearest_surface_above(horizontal: np.ndarray, height: np.ndarray, surface: np.ndarray) -> np.ndarray:
    """Per pixel, the horizontal distance of the nearest ``surface`` pixel above it in its column
    (rows above it; infinity where there is none), leaving out the ceiling band."""
    counted = surface & np.isfinite(horizontal)
    if counted.any():
        counted &= height < height[counted].max() - CEILING_BAND_M
    distance = np.where(counted, horizontal, np.inf)
    above = np.full_like(distance, np.inf)
    above[1:] = np.minimum.accumulate(distance, axis=0)[:-1]
    return above


def seen_through_opening(mask: np.ndarray, horizontal: np.ndarray, above: np.ndarray) -> bool:
    """Whether the object of pixel ``mask`` is seen through an opening (see the module's docstring)."""
    columns = np.flatnonzero(mask.any(axis=0))
    if not len(columns):
        return False
    tops = mask.argmax(axis=0)[columns]
    median = float(np.median(horizontal[mask]))
    return float(np.mean(above[tops, columns] < median - MARGIN_M)) >= 0.5
