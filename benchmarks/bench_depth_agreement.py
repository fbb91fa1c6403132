"""Renderer against ray-caster at every free-space pose of every room of a built-in split (prints
a table; tests/test_sim.py runs the same check on a few houses).

    python benchmarks/bench_depth_agreement.py [--split test] [--resolution 48]

For each pose: the share of pixels where both hit the same object and their depths agree within
1 cm, and the same with ties left out: pixels where the two name different objects at the same
depth (within 1 mm), i.e. two surfaces that coincide (a mirror hung flush over a picture), which
each renderer breaks its own way; and, at poses under 99%, the same with rounding left out:
disagreeing pixels where a ray through a point within SUBPIXEL (1/20) of a pixel's width of the
centre meets what the rasteriser drew, at its depth. There the centre lies on an outline (a door
frame's side seen edge-on covers a column of pixel centres for the rasteriser and none for the
rays) or on a gap in a model narrower than that (a cabinet handle whose sides are not closed,
0.02 px wide at 48 x 48), and the two renderers' answers are float rounding: neither is wrong.
Reports the worst poses, so a disagreement can be looked at (house, room, x, y, yaw).
"""

from __future__ import annotations

import argparse

import numpy as np
from tqdm.auto import tqdm

from roomenv.scene import builtin
from roomenv.scene.mp3d import load_scene
from roomenv.sim.simulator import Simulator


def depth_agreement(raster: dict, rays: dict, ties: bool = True, leave_out: np.ndarray | None = None) -> float:
    """The share of pixels whose object and depth (within 1 cm) both renderers agree on; with
    ``ties=False`` coinciding surfaces (other objects, depth within 1 mm) count as agreeing; pixels
    in ``leave_out`` are not counted."""
    same = raster["semantic"] == rays["semantic"]
    gap = np.abs(raster["depth"] - rays["depth"])
    agree = same & (gap <= 0.01)
    agree = agree if ties else agree | (~same & (gap <= 0.001))
    if leave_out is not None:
        return float(agree[~leave_out].mean()) if (~leave_out).any() else 1.0
    return float(np.mean(agree))


#: how far (a share of a pixel's width) from a pixel's centre the rasteriser's answer may be found
SUBPIXEL = 0.05
#: the probe points within SUBPIXEL of a centre, on a grid of 1/100 of a pixel (81 points)
_PROBES = [(i / 100, j / 100) for i in range(-5, 6) for j in range(-5, 6) if i * i + j * j <= 25]


def met_nearby(raycaster, camera, raster: dict, pixels: np.ndarray) -> np.ndarray:
    """(H, W) bool: the pixels of ``pixels`` (an (H, W) bool mask) where a ray through some point
    within SUBPIXEL of a pixel's width of the centre meets the object the rasteriser drew there, at
    the rasteriser's depth (within 1 cm). Such a disagreement is float rounding: the centre lies on
    an outline, or on a gap in a model narrower than the probes' spacing on either side, and the
    two renderers settle the tie their own ways."""
    right, up, forward = camera.axes()
    grid_x, grid_y = camera.image_plane()
    step_x = abs(grid_x[0, 1] - grid_x[0, 0]) if camera.width > 1 else 1.0
    step_y = abs(grid_y[1, 0] - grid_y[0, 0]) if camera.height > 1 else 1.0
    rows, columns = np.nonzero(pixels)
    met = np.zeros(pixels.shape, bool)
    if not len(rows):
        return met
    want_id, want_depth = raster["semantic"][rows, columns], raster["depth"][rows, columns]
    found = np.zeros(len(rows), bool)
    origins = np.broadcast_to(np.asarray(camera.position, dtype=np.float64), (len(rows), 3))
    for dx, dy in _PROBES:
        rays = ((grid_x[rows, columns] + dx * step_x)[:, None] * right
                + (grid_y[rows, columns] + dy * step_y)[:, None] * up + forward)
        triangles, distance = raycaster.cast(origins, rays)
        ids = np.where(triangles >= 0, raycaster.face_ids[np.maximum(triangles, 0)], -1)
        depth = np.where(triangles >= 0, distance, 0.0)
        found |= (ids == want_id) & (np.abs(depth - want_depth) <= 0.01)
    met[rows, columns] = found
    return met


def disagreeing(raster: dict, rays: dict) -> np.ndarray:
    """(H, W) bool: pixels where the two name different objects or depths more than 1 cm apart."""
    return (raster["semantic"] != rays["semantic"]) | (np.abs(raster["depth"] - rays["depth"]) > 0.01)


def house_agreements(directory, resolution: int) -> list[tuple[float, str, int, tuple]]:
    scene = load_scene(directory)
    simulator = Simulator(scene, resolution, resolution)
    rows = []
    try:
        for room in scene.labelled_rooms():
            for pose in simulator.sample_poses(room.id, np.random.default_rng(room.id), 100):
                camera = simulator.camera(pose)
                raster, rays = simulator.renderer.render(camera), simulator.raycaster.render(camera)
                without_ties = depth_agreement(raster, rays, ties=False)
                without_rounding = without_ties
                if without_ties < 0.99:
                    rounding = met_nearby(simulator.raycaster, camera, raster, disagreeing(raster, rays))
                    without_rounding = depth_agreement(raster, rays, ties=False, leave_out=rounding)
                rows.append((without_ties, depth_agreement(raster, rays), without_rounding, scene.id,
                             room.id, (round(pose.x, 2), round(pose.y, 2), round(pose.yaw, 3))))
    finally:
        simulator.close()
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="test", choices=list(builtin.SPLIT_NAMES))
    parser.add_argument("--resolution", type=int, default=48)
    args = parser.parse_args(argv)
    rows = []
    for directory in tqdm(builtin.ensure_split(args.split), desc="houses"):
        rows += house_agreements(directory, args.resolution)
    for column, what in ((1, "every pixel"), (0, "coinciding surfaces left out"),
                         (2, f"coinciding surfaces and rounding (the raster's answer met within {SUBPIXEL} px) left out")):
        values = np.array([r[column] for r in rows])
        print(f"{len(rows)} poses of the {args.split} split at {args.resolution}x{args.resolution}, {what}: agreement "
              f"min {values.min():.3f}, median {np.median(values):.3f}; poses under 0.99: {int((values < 0.99).sum())}")
    for agreement, with_ties, without_rounding, scene_id, room_id, pose in sorted(rows)[:5]:
        print(f"  {agreement:.3f} ({with_ties:.3f} with ties, {without_rounding:.3f} without rounding)  "
              f"{scene_id} room {room_id} pose (x, y, yaw) {pose}")
    for agreement, with_ties, without_rounding, scene_id, room_id, pose in sorted(rows, key=lambda r: r[2])[:3]:
        if without_rounding < 0.99:
            print(f"  under 0.99 without rounding: {without_rounding:.3f}  {scene_id} room {room_id} pose (x, y, yaw) {pose}")
    return 0 if min(r[2] for r in rows) >= 0.99 else 1


if __name__ == "__main__":
    raise SystemExit(main())
