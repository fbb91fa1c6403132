"""Image-agent inference speed (prints a table; not a test).

    python benchmarks/bench_image_agents.py [--resolution 224] [--rooms 4]

Renders the views of a few built-in test rooms (the paper's every fourth pose, up to 25), trains
each image agent briefly on them, then times ``batch_scores`` over each room's views (one batch
per room, as ``roomenv bench`` scores them), fresh features each pass (the feature caches are
cleared), and prints images per second. Target: >= 30 images/s at 224x224 on 2 cores.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import roomenv  # noqa: F401
from agents import make_agent
from agents import depth_geometry, image_features


def room_views(env, index):
    obs, info = env.reset(seed=0, options={"episode_index": index})
    views = [obs]
    for _ in range(info["n_views"] - 1):
        views.append(env.step(0)[0])
    return views, info["label_index"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=224)
    parser.add_argument("--rooms", type=int, default=4)
    parser.add_argument("--agents", default="color-histogram,depth-geometry,cnn,fused")
    args = parser.parse_args(argv)
    env = gym.make("RoomClassify-v0", split="test", resolution=args.resolution, views_per_room=25, view_stride=4,
                   obs_keys=("rgb", "depth", "objects", "visible_objects"))
    rooms = [room_views(env, i) for i in range(args.rooms)]
    env.close()
    train = [(view, label) for views, label in rooms for view in views]
    labels = env.unwrapped.room_labels
    vocabulary = env.unwrapped.object_vocabulary
    print(f"| agent | images/s ({args.resolution}x{args.resolution}, batch = a room's views) | views |")
    print("|---|---|---|")
    for name in args.agents.split(","):
        agent = make_agent(name, labels, vocabulary, "nyuClass", progress=False).fit(train)
        rates = []
        for _ in range(3):
            image_features._CACHE.clear()
            depth_geometry._CACHE.clear()
            start = time.perf_counter()
            for views, _ in rooms:
                agent.batch_scores(views)
            rates.append(len(train) / (time.perf_counter() - start))
        print(f"| {name} | {np.median(rates):.1f} | {len(train)} |")


if __name__ == "__main__":
    main()
