"""roomenv.sim.openings: objects seen through a doorway are told from those in the camera's room
by the wall above them (hand-built depth images whose geometry is known)."""

import math

import numpy as np

from roomenv.sim import openings
from roomenv.sim.camera import Camera
from roomenv.sim.openings import nearest_surface_above, seen_through_opening, surface_points

SIZE = 64
CAMERA = Camera((0.0, 0.0, 1.5), 0.0, 0.0, 90.0, SIZE, SIZE)   # looking along +x, 1.5 m up


def plane_depth(distance: float) -> np.ndarray:
    """Depth of a wall facing the camera ``distance`` metres ahead (depth is along the view axis)."""
    return np.full((SIZE, SIZE), distance, np.float32)


def room_with_a_door():
    """A wall 2 m ahead with a doorway (0.9 m wide, 2.1 m high) in its middle, through which a wall
    5 m ahead shows; a box in the room 1.2 m ahead left of the door and one beyond the door 4.5 m
    ahead. Returns (depth, surface mask, in-room box mask, far box mask)."""
    _, height = surface_points(plane_depth(2.0), CAMERA)
    lateral = (np.arange(SIZE) + 0.5) / SIZE * 2 - 1   # tan of the angle right of the view axis
    door_columns = np.abs(lateral * 2.0) < 0.45         # 0.9 m wide at 2 m
    doorway = door_columns[None, :] & (height < 2.1)
    depth = np.where(doorway, 5.0, 2.0).astype(np.float32)
    surface = np.ones((SIZE, SIZE), bool)
    far_box = doorway & (np.abs(lateral * 4.5) < 0.3)[None, :] & (surface_points(plane_depth(4.5), CAMERA)[1] < 1.0)
    depth[far_box] = 4.5
    near_box = (np.abs(lateral * 1.2 + 0.6) < 0.2)[None, :] & (surface_points(plane_depth(1.2), CAMERA)[1] < 0.8)
    depth[near_box] = 1.2
    surface &= ~far_box & ~near_box
    return depth, surface, near_box, far_box


def test_surface_points_are_the_pixels_3d_points():
    horizontal, height = surface_points(plane_depth(2.0), CAMERA)
    # the centre column looks straight ahead: 2 m away at every row; the top row is 45 degrees up
    np.testing.assert_allclose(horizontal[:, SIZE // 2 - 1], horizontal[:, SIZE // 2], rtol=1e-5)
    assert abs(horizontal[10, SIZE // 2] - math.hypot(2.0, 2.0 * (1 / SIZE))) < 0.01
    np.testing.assert_allclose(height[0, 32], 1.5 + 2.0 * (1 - 1 / SIZE), rtol=1e-5)
    no_depth = surface_points(np.zeros((SIZE, SIZE), np.float32), CAMERA)[0]
    assert np.isinf(no_depth).all()


def test_an_object_beyond_a_doorway_is_seen_through_it_and_one_in_the_room_is_not():
    depth, surface, near_box, far_box = room_with_a_door()
    horizontal, height = surface_points(depth, CAMERA)
    above = nearest_surface_above(horizontal, height, surface)
    assert seen_through_opening(far_box, horizontal, above)        # the lintel above it is 2 m away, it 4.5 m
    assert not seen_through_opening(near_box, horizontal, above)   # above it only the wall behind it
    # without the lintel (an opening to the ceiling) nothing gives the far box away
    no_lintel = surface & ~((depth == 2.0) & (np.abs((np.arange(SIZE) + 0.5) / SIZE * 2 - 1) * 2.0 < 0.45)[None, :])
    assert not seen_through_opening(far_box, horizontal, nearest_surface_above(horizontal, height, no_lintel))


def test_the_ceiling_above_an_object_is_no_opening(monkeypatch):
    """A box 3 m ahead under a ceiling 2.5 m high: the ceiling pixels above it are nearer than it
    (they start 1 m ahead), but they are the ceiling, not a wall above an opening."""
    rows = (np.arange(SIZE) + 0.5) / SIZE * 2 - 1   # tan of the angle below the view axis, per row
    ceiling_distance = np.where(rows < 0, 1.0 / np.maximum(-rows, 1e-6), np.inf)   # 1 m above the camera
    depth = np.minimum(np.full(SIZE, 3.0), ceiling_distance).astype(np.float32)[:, None].repeat(SIZE, axis=1)
    box = (depth == 3.0) & (rows > 0.1)[:, None] & (np.abs(np.arange(SIZE) - 32) < 6)[None, :]
    surface = ~box
    horizontal, height = surface_points(depth, CAMERA)
    assert height[surface].max() > 2.49
    assert not seen_through_opening(box, horizontal, nearest_surface_above(horizontal, height, surface))
    # were the ceiling band not left out, the ceiling would count as a lintel
    monkeypatch.setattr(openings, "CEILING_BAND_M", -1.0)
    assert seen_through_opening(box, horizontal, nearest_surface_above(horizontal, height, surface))
