"""What the views give a vision model to read, for any scene set (prints a table; not a test).

    python benchmarks/bench_views.py                                  # built-in houses, test split
    python benchmarks/bench_views.py --source mp3d --data DIR --split all   # imported homes, Matterport3D

The paper's image protocol on ``RoomClassify-v0``: 8 views per room at pose stride 4, the semantic
channel and the env's ``visible_instances``. Per view: the share of the image covered by furniture
(pixels of labelled objects other than door, window and picture), and the labels visible; per room:
its distinct labels (nyuClass). Render speed: frames/s of the env's renderer alone over the same
poses (RGB, depth and ids in one pass), after a warm-up.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

import roomenv  # noqa: F401  (registers the envs)

#: labels that are part of the architecture rather than furniture
NOT_FURNITURE = ("door", "window", "picture")


def view_statistics(env, progress: bool = True) -> dict:
    """Furniture share of every view, labels per view, distinct labels per room, render speed."""
    base = env.unwrapped
    vocabulary = base.object_vocabulary
    not_furniture = [vocabulary.index(name) for name in NOT_FURNITURE if name in vocabulary]
    shares, per_view, per_room, poses = [], [], [], []
    for index in tqdm(range(len(base.records)), desc="rooms", disable=not progress):
        obs, info = env.reset(options={"episode_index": index})
        per_room.append(int(np.count_nonzero(obs["objects"])))
        for _ in range(info["n_views"]):
            semantic = obs["semantic"]
            label_of = base._id_to_label
            known = (semantic >= 0) & (semantic < len(label_of))
            labels_ = np.where(known, label_of[np.where(known, semantic, 0)], -1)
            furniture = (labels_ >= 0) & ~np.isin(labels_, not_furniture)
            shares.append(float(furniture.mean()))
            per_view.append(len(set(base.visible_instances(semantic)[1].tolist())))
            poses.append((base.record.scene_id, base._pose()))
            obs, _, terminated, truncated, info = env.step(0)
            if terminated or truncated:
                break
    shares = np.array(shares)
    return {"rooms": len(per_room), "views": len(shares),
            "furniture_share_median": float(np.median(shares)), "furniture_share_mean": float(shares.mean()),
            "views_under_5pct": float(np.mean(shares < 0.05)), "labels_per_view": float(np.mean(per_view)),
            "distinct_labels_per_room": float(np.mean(per_room)),
            "render_fps": render_speed(env, poses)}


def render_speed(env, poses, passes: int = 2) -> float:
    """Frames/s of the simulator's renderer over ``poses`` (grouped by scene), after a warm-up."""
    base = env.unwrapped
    by_scene: dict[str, list] = {}
    for scene_id, pose in poses:
        by_scene.setdefault(scene_id, []).append(pose)
    frames, seconds = 0, 0.0
    for scene_id, scene_poses in by_scene.items():
        record = next(r for r in base.records if r.scene_id == scene_id)
        base.reset(options={"scene_id": record.scene_id, "room_id": record.room_id})
        sim = base.simulator()
        cameras = [sim.camera(pose) for pose in scene_poses]
        sim.renderer.render(cameras[0])   # warm-up (shader variants compile on first use)
        for _ in range(passes):
            start = time.perf_counter()
            for camera in cameras:
                sim.renderer.render(camera)
            seconds += time.perf_counter() - start
            frames += len(cameras)
    return frames / seconds if seconds else float("nan")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", default="builtin", choices=["builtin", "mp3d"])
    parser.add_argument("--data", help="mp3d: a directory of habitat-layout scenes (imported homes, Matterport3D)")
    parser.add_argument("--split", default="test")
    parser.add_argument("--views", type=int, default=8)
    parser.add_argument("--stride", type=int, default=4)
    parser.add_argument("--resolution", type=int, default=224)
    parser.add_argument("--json", action="store_true", help="print the numbers as JSON")
    args = parser.parse_args(argv)
    env = gym.make("RoomClassify-v0", source=args.source, data_path=args.data, split=args.split,
                   views_per_room=args.views, view_stride=args.stride, resolution=args.resolution,
                   obs_keys=("rgb", "semantic", "objects"), progress=False)
    stats = view_statistics(env)
    env.close()
    if args.json:
        print(json.dumps(stats, indent=1))
        return 0
    print(f"{args.source} {args.data or ''} {args.split}: {stats['rooms']} rooms, {stats['views']} views")
    print("| furniture share median / mean | views < 5% | labels per view | distinct labels per room | render fps |")
    print("|---|---|---|---|---|")
    print(f"| {100 * stats['furniture_share_median']:.1f}% / {100 * stats['furniture_share_mean']:.1f}% | "
          f"{100 * stats['views_under_5pct']:.0f}% | {stats['labels_per_view']:.2f} | "
          f"{stats['distinct_labels_per_room']:.1f} | {stats['render_fps']:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
