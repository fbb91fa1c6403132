"""``roomenv render``: save a room's sampled views (RGB, depth, ids) and its free-space map."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image
from roomenv.errors import ConfigError


def add_parser(sub):
    parser = sub.add_parser("render", help="render a room's sampled views and free-space map")
    parser.add_argument("scene", help="scene directory or .house file (with .glb/_semantic.ply)")
    parser.add_argument("--room", type=int, required=True, help="region index")
    parser.add_argument("--views", type=int, default=8)
    parser.add_argument("--out", required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--resolution", type=int, default=224)
    parser.add_argument("--hfov", type=float, default=90.0)
    parser.add_argument("--camera-height", type=float, default=1.5)
    parser.set_defaults(func=run)


def id_colours(ids: np.ndarray) -> np.ndarray:
    """A stable colour per object id (black for no hit)."""
    rng = np.random.default_rng(12345)
    palette = rng.integers(40, 255, size=(int(ids.max()) + 2, 3), dtype=np.uint8)
    palette[0] = 0
    return palette[ids + 1]


def run(args):
    from roomenv.scene.mp3d import load_scene
    from roomenv.sim.freespace import draw_free_space
    from roomenv.sim.simulator import Simulator

    if args.views < 1:
        raise ConfigError(f"--views must be positive, got {args.views}")
    scene = load_scene(args.scene)
    room = scene.room(args.room)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sim = Simulator(scene, args.resolution, args.resolution, args.hfov)
    try:
        poses = sim.sample_poses(room.id, np.random.default_rng(args.seed), 100, args.camera_height)
        chosen = poses[: args.views]
        for i, pose in enumerate(chosen):
            view = sim.render(pose)
            Image.fromarray(view["rgb"]).save(out / f"view_{i:03d}_rgb.png")
            depth_mm = np.clip(view["depth"] * 1000.0, 0, 65535).astype(np.uint16)
            Image.fromarray(depth_mm).save(out / f"view_{i:03d}_depth.png")       # millimetres
            Image.fromarray((view["semantic"] + 1).astype(np.uint16)).save(out / f"view_{i:03d}_ids.png")
            Image.fromarray(id_colours(view["semantic"])).save(out / f"view_{i:03d}_ids_colour.png")
        grid = sim.free_space(room.id)
        Image.fromarray(draw_free_space(grid, chosen, None, 512)).save(out / "free_space.png")
        (out / "poses.json").write_text(json.dumps({
            "scene": scene.id, "room": room.id, "label": room.label,
            "free_cells": int(grid.free.sum()), "cell": grid.cell,
            "poses": [{"x": p.x, "y": p.y, "z": p.z, "yaw": p.yaw} for p in chosen]}, indent=1))
    finally:
        sim.close()
    print(f"{scene.id} room {room.id} ({room.label}): {len(chosen)} views, {int(grid.free.sum())} free "
          f"cells -> {out}")
