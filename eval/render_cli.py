"""``roomenv render``: save a room's sampled views (RGB, depth, ids) and its free-space map."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image

from eval import arguments
from eval.output import atomic_path, atomic_write, prepare_dir
from roomenv import options
from roomenv.envs.base import CEILING_CLEARANCE
from roomenv.errors import ConfigError
from roomenv.scene.mp3d import load_scene
from roomenv.sim.freespace import draw_free_space
from roomenv.sim.simulator import Simulator


def add_parser(sub):
    parser = sub.add_parser("render", help="render a room's sampled views and free-space map")
    parser.add_argument("scene", help="scene directory or .house file (with .glb/_semantic.ply)")
    parser.add_argument("--room", type=int, required=True, help="region index")
    parser.add_argument("--views", type=int, default=8)
    parser.add_argument("--out", required=True)
    parser.add_argument("--seed", type=arguments.seed, default=0)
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


def _save_png(array: np.ndarray, path: Path):
    with atomic_path(path) as temporary:
        Image.fromarray(array).save(temporary, format="PNG")


def run(args):
    options.integer("--views", args.views, 1, 100)
    options.integer("--resolution", args.resolution, 8, 4096)
    options.number("--hfov", args.hfov, 1.0, 170.0)
    options.number("--camera-height", args.camera_height, 0.1, 10.0)
    scene = load_scene(args.scene)
    room = scene.room(args.room)
    if room.box.size[2] - CEILING_CLEARANCE < args.camera_height:
        raise ConfigError(f"--camera-height {args.camera_height:g} m is at or above the ceiling of room {room.id} "
                          f"({room.label}, {room.box.size[2]:.2f} m high)")
    if scene.mesh_path is None and scene.semantic_mesh_path is None:
        raise ConfigError(f"scene {scene.id} has no mesh to render (.glb or _semantic.ply beside its .house)")
    out = prepare_dir(args.out)
    sim = Simulator(scene, args.resolution, args.resolution, args.hfov)
    try:
        poses = sim.sample_poses(room.id, np.random.default_rng(args.seed), 100, args.camera_height)
        chosen = poses[: args.views]
        for i, pose in enumerate(chosen):
            view = sim.render(pose)
            _save_png(view["rgb"], out / f"view_{i:03d}_rgb.png")
            depth_mm = np.clip(view["depth"] * 1000.0, 0, 65535).astype(np.uint16)
            _save_png(depth_mm, out / f"view_{i:03d}_depth.png")       # millimetres
            _save_png((view["semantic"] + 1).astype(np.uint16), out / f"view_{i:03d}_ids.png")
            _save_png(id_colours(view["semantic"]), out / f"view_{i:03d}_ids_colour.png")
        grid = sim.free_space(room.id)
        _save_png(draw_free_space(grid, chosen, None, 512), out / "free_space.png")
        atomic_write(out / "poses.json", json.dumps({
            "scene": scene.id, "room": room.id, "label": room.label,
            "free_cells": int(grid.free.sum()), "cell": grid.cell,
            "poses": [{"x": p.x, "y": p.y, "z": p.z, "yaw": p.yaw} for p in chosen]}, indent=1))
    finally:
        sim.close()
    print(f"{scene.id} room {room.id} ({room.label}): {len(chosen)} views, {int(grid.free.sum())} free "
          f"cells -> {out}")
