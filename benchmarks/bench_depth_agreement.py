"""Renderer against ray-caster at every free-space pose of every room of a built-in split (prints
a table; tests/test_sim.py runs the same check on a few houses).

    python benchmarks/bench_depth_agreement.py [--split test] [--resolution 48]

For each pose: the share of pixels where both hit the same object and their depths agree within
1 cm, and the same with ties left out: pixels where the two name different objects at the same
depth (within 1 mm), i.e. two surfaces that coincide (a mirror hung flush over a picture), which
each renderer breaks its own way. Reports the worst poses, so a disagreement can be looked at
(house, room, x, y, yaw).
"""

from __future__ import annotations

import argparse

import numpy as np
from tqdm.auto import tqdm

from roomenv.scene import builtin
from roomenv.scene.mp3d import load_scene
from roomenv.sim.simulator import Simulator


def depth_agreement(raster: dict, rays: dict, ties: bool = True) -> float:
    """The share of pixels whose object and depth (within 1 cm) both renderers agree on; with
    ``ties=False`` coinciding surfaces (other objects, depth within 1 mm) count as agreeing."""
    same = raster["semantic"] == rays["semantic"]
    gap = np.abs(raster["depth"] - rays["depth"])
    agree = same & (gap <= 0.01)
    return float(np.mean(agree if ties else agree | (~same & (gap <= 0.001))))


def house_agreements(directory, resolution: int) -> list[tuple[float, str, int, tuple]]:
    scene = load_scene(directory)
    simulator = Simulator(scene, resolution, resolution)
    rows = []
    try:
        for room in scene.labelled_rooms():
            for pose in simulator.sample_poses(room.id, np.random.default_rng(room.id), 100):
                camera = simulator.camera(pose)
                raster, rays = simulator.renderer.render(camera), simulator.raycaster.render(camera)
                rows.append((depth_agreement(raster, rays, ties=False), depth_agreement(raster, rays), scene.id,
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
    for column, what in ((1, "every pixel"), (0, "coinciding surfaces left out")):
        values = np.array([r[column] for r in rows])
        print(f"{len(rows)} poses of the {args.split} split at {args.resolution}x{args.resolution}, {what}: agreement "
              f"min {values.min():.3f}, median {np.median(values):.3f}; poses under 0.99: {int((values < 0.99).sum())}")
    for agreement, with_ties, scene_id, room_id, pose in sorted(rows)[:5]:
        print(f"  {agreement:.3f} ({with_ties:.3f} with ties)  {scene_id} room {room_id} pose (x, y, yaw) {pose}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
