"""Soak check: many RoomClassify-v0 episodes in one process without memory growth.

    python benchmarks/soak_env.py [--episodes 2000]

Every episode renders its views; scenes are switched (GL buffers released and re-created) as the
episodes cycle through the split. Prints resident memory over time and exits 1 when the RSS after
warm-up grows by more than --max-growth-mb.
"""

from __future__ import annotations

import argparse
import sys
import time


def rss_mb() -> float:
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * 4096 / 2**20


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--split", default="test")
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--views", type=int, default=2)
    parser.add_argument("--max-growth-mb", type=float, default=50.0)
    args = parser.parse_args()

    import gymnasium as gym

    import roomenv  # noqa: F401

    env = gym.make("RoomClassify-v0", split=args.split, resolution=args.resolution,
                   views_per_room=args.views, shuffle=True)
    env.reset(seed=0)
    start, samples = time.perf_counter(), []
    for episode in range(args.episodes):
        env.reset()
        done = False
        while not done:
            *_, terminated, truncated, _ = env.step(env.action_space.sample())
            done = terminated or truncated
        if episode % 200 == 0 or episode == args.episodes - 1:
            samples.append((episode, rss_mb()))
            print(f"episode {episode:>5}: RSS {samples[-1][1]:7.1f} MB, {time.perf_counter() - start:6.1f} s",
                  flush=True)
    env.close()
    env.close()  # closing twice is safe
    warm = samples[min(2, len(samples) - 1)][1]
    growth = samples[-1][1] - warm
    print(f"{args.episodes} episodes in {time.perf_counter() - start:.1f} s; RSS growth after warm-up: "
          f"{growth:+.1f} MB (limit {args.max_growth_mb} MB)")
    return 0 if growth <= args.max_growth_mb else 1


if __name__ == "__main__":
    sys.exit(main())
