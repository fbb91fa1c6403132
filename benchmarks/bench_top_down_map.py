"""What ``roomenv.wrappers.TopDownMap`` costs per step (prints a table; not a test).

    python benchmarks/bench_top_down_map.py [--steps 300] [--resolution 128]

RoomClassifyActive-v0 on the built-in test houses with ``rgb``, ``depth``, ``gps`` and ``compass``,
random moves (resets included), with and without the map wrapper (12 x 12 m in 10 cm cells), each
measured three times in turn and the median kept; run it pinned to one core for the README's row
(``taskset -c 0``, ``OMP_NUM_THREADS=1``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def steps_per_second(env, steps: int, seed: int = 0) -> float:
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    for _ in range(steps):
        *_, terminated, truncated, _ = env.step(int(rng.integers(0, 3)))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--resolution", type=int, default=128)
    args = parser.parse_args()

    import gymnasium as gym

    import roomenv  # noqa: F401
    from roomenv.wrappers import TopDownMap

    options = dict(split="test", resolution=args.resolution, max_steps=40, progress=False,
                   obs_keys=("rgb", "depth", "gps", "compass"))
    envs = {"without the map": gym.make("RoomClassifyActive-v0", **options),
            "with TopDownMap": TopDownMap(gym.make("RoomClassifyActive-v0", **options))}
    for env in envs.values():
        steps_per_second(env, 30)   # warm-up: the first house's mesh and shaders
    rates = {name: [] for name in envs}
    for _ in range(3):
        for name, env in envs.items():
            rates[name].append(steps_per_second(env, args.steps))
    print(f"{'RoomClassifyActive-v0, ' + str(args.resolution) + 'x' + str(args.resolution):<44} {'steps/s':>8}")
    for name, values in rates.items():
        print(f"  {name:<42} {np.median(values):>8.1f}")
    for env in envs.values():
        env.close()


if __name__ == "__main__":
    main()
