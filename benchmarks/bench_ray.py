"""Scaling of `roomenv bench --workers N` (prints a table; not a test).

    python benchmarks/bench_ray.py [--houses 12] [--views 8] [--workers 1,2] [--resolution 224]

Generates ``--houses`` houses (seeds 1000...), then for serial and each worker count, with an empty
view cache each time: renders ``--views`` views of every room (episode collection) and scores
every view with a cheap image agent (color-histogram, fitted once beforehand), timing each step.
Prints views/s, the speed-up over one worker, the per-view cost, and the hours the full
Matterport3D image protocol would take on 1, 8 and 64 workers at the measured per-worker rate.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

#: the paper's image protocol on Matterport3D: ~2,000 rooms (40% train, 20% val, 40% test); 16
#: training views per training room, every fourth of up to 100 poses (25 views) per evaluated room
MP3D_ROOMS = 2000
MP3D_VIEWS = int(MP3D_ROOMS * (0.4 * 16 + 0.6 * 25))


def generate(count: int, out: Path) -> Path:
    from roomenv.scene.mp3d import write_generated
    from roomenv.scene.procedural import generate_house

    for seed in range(1000, 1000 + count):
        if not (out / f"procedural_{seed:06d}").is_dir():
            write_generated(generate_house(seed), out)
    return out


def run(data: Path, workers: int, args, agent) -> dict:
    from eval.benchmark import BenchConfig, env_kwargs, make_env, make_executor

    with tempfile.TemporaryDirectory() as cache:
        os.environ["ROOMENV_CACHE"] = cache
        config = BenchConfig(source="mp3d", train=str(data), eval=str(data), eval_split="all", views=args.views,
                             eval_stride=1, resolution=args.resolution, progress=False, workers=workers)
        env = make_env(config, "eval", ("rgb",))
        kwargs = env_kwargs(config, "eval", ("rgb",))
        start = time.perf_counter()
        executor = make_executor(config)
        startup = time.perf_counter() - start
        try:
            start = time.perf_counter()
            episodes = executor.collect_episodes(env, kwargs, True)
            render = time.perf_counter() - start
            start = time.perf_counter()
            executor.score(agent, env, kwargs, episodes, True)
            score = time.perf_counter() - start
        finally:
            executor.close()
            env.close()
    views = sum(e["n_views"] for e in episodes)
    return {"workers": workers, "rooms": len(episodes), "views": views, "startup": startup, "render": render,
            "score": score, "views_per_s": views / (render + score)}


def fitted_agent(data: Path, args):
    """color-histogram fitted on a few rendered views (not timed)."""
    import gymnasium as gym

    import roomenv  # noqa: F401
    from agents import make_agent
    from eval.views import stream_room_views

    env = gym.make("RoomClassify-v0", source="mp3d", data_path=str(data), split="all", views_per_room=2,
                   resolution=args.resolution, obs_keys=("rgb", "objects"), progress=False)
    base = env.unwrapped
    examples = [({**view}, base.room_labels.index(r.label)) for i, r in enumerate(base.records[:12])
                for view in stream_room_views(env, i)]
    agent = make_agent("color-histogram", base.room_labels, base.object_vocabulary, base.label_space)
    agent.fit(examples)
    env.close()
    return agent


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--houses", type=int, default=12)
    parser.add_argument("--views", type=int, default=8)
    parser.add_argument("--workers", default="1,2")
    parser.add_argument("--resolution", type=int, default=224)
    parser.add_argument("--data", help="a directory of houses in the habitat layout (default: generate)")
    args = parser.parse_args()
    data = Path(args.data) if args.data else generate(args.houses, Path(tempfile.gettempdir()) / "roomenv-bench-ray")
    agent = fitted_agent(data, args)
    rows = [run(data, 0, args, agent)] + [run(data, int(w), args, agent) for w in args.workers.split(",")]
    one = next((r for r in rows if r["workers"] == 1), rows[0])
    print(f"{rows[0]['rooms']} rooms, {rows[0]['views']} views at {args.resolution}x{args.resolution}, "
          f"{os.cpu_count()} CPU cores\n")
    print("| workers | Ray start s | render s | score s | views/s | speed-up vs 1 worker |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        name = "serial (no Ray)" if r["workers"] == 0 else str(r["workers"])
        print(f"| {name} | {r['startup']:.1f} | {r['render']:.1f} | {r['score']:.1f} | {r['views_per_s']:.1f} | "
              f"{r['views_per_s'] / one['views_per_s']:.2f}x |")
    best = max(rows[1:], key=lambda r: r["views_per_s"] / max(1, r["workers"]), default=one)
    per_view = 1 / one["views_per_s"]
    efficiency = rows[-1]["views_per_s"] / (rows[-1]["workers"] * one["views_per_s"]) if rows[-1]["workers"] else 1
    print(f"\nper view (1 worker): {1000 * per_view:.1f} ms render + score; parallel efficiency at "
          f"{rows[-1]['workers']} workers: {efficiency:.2f} (best per-worker rate: {best['workers']} workers)")
    print(f"\nfull Matterport3D image protocol: ~{MP3D_VIEWS:,} views ({MP3D_ROOMS:,} rooms), at this per-view cost "
          "and parallel efficiency (procedural houses: Matterport3D meshes cost more per view):\n")
    print("| workers | hours |")
    print("|---|---|")
    for workers in (1, 8, 64):
        scale = 1 if workers == 1 else workers * efficiency
        print(f"| {workers} | {MP3D_VIEWS * per_view / scale / 3600:.2f} |")


if __name__ == "__main__":
    main()
