"""Views of the same poses in two versions of the built-in houses, one room per type: the picture
in docs/images/builtin_before_after.png.

    python scripts/before_after_views.py OLD_SET_DIR NEW_SET_DIR --out docs/images/builtin_before_after.png

Both directories hold the same scenes: built-in houses of the same seeds (``procedural_0000NN``,
the test split's are used; a house's floor plan comes first from its seed, so its rooms stand in
the same place in every version and a pose means the same spot), or the same imported homes (e.g.
imported with ``ROOMENV_BAKE_LIGHT=0`` and without: unlit and baked). Each row: one room type, its
poses in the old set (left) and the new (right).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from roomenv.scene.builtin import split_seeds
from roomenv.scene.mp3d import load_scene
from roomenv.sim.simulator import Simulator

ROOM_TYPES = ("bedroom", "kitchen", "bathroom", "living room", "dining room", "office")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--size", type=int, default=160)
    parser.add_argument("--poses", type=int, default=2)
    args = parser.parse_args(argv)
    rows, found = [], set()
    test = {f"procedural_{seed:06d}" for seed in split_seeds("test")}
    shared = sorted(p.name for p in args.new.iterdir() if (args.old / p.name).is_dir())
    for index, name in enumerate(n for n in shared if n in test or not n.startswith("procedural_")):
        seed = int(name.split("_")[1]) if name.startswith("procedural_") else index
        old, new = load_scene(args.old / name), load_scene(args.new / name)
        wanted = [r for r in new.labelled_rooms() if r.label in ROOM_TYPES and r.label not in found]
        if not wanted:
            continue
        simulators = [Simulator(old, args.size, args.size), Simulator(new, args.size, args.size)]
        for room in wanted:
            poses = [p for p in simulators[1].sample_poses(room.id, np.random.default_rng(seed), 40)
                     if simulators[0].free_space(room.id).is_free(p.x, p.y)][:args.poses]
            if len(poses) < args.poses:
                continue
            found.add(room.label)
            images = [sim.render(pose)["rgb"] for sim in simulators for pose in poses]
            rows.append((room.label, np.concatenate(images, axis=1)))
        for sim in simulators:
            sim.close()
    order = {label: i for i, label in enumerate(ROOM_TYPES)}
    rows.sort(key=lambda row: order[row[0]])
    grid = Image.fromarray(np.concatenate([image for _, image in rows], axis=0))
    draw = ImageDraw.Draw(grid)
    for i, (label, _) in enumerate(rows):
        draw.text((4, i * args.size + 4), f"{label}: before", fill=(255, 255, 0))
        draw.text((args.poses * args.size + 4, i * args.size + 4), "after", fill=(255, 255, 0))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    grid.save(args.out)
    print(f"wrote {args.out}: {', '.join(label for label, _ in rows)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
