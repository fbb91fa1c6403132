"""Simulator and environment throughput (prints a table; not a test).

    python benchmarks/bench_sim.py [--frames 200] [--resolution 224] [--active-only]

Measures frames/s and peak memory of: the moderngl renderer and the embree ray-caster on a built-in
house; env.step for one RoomClassify-v0 env and for 2 async envs; the renderer on a ~1M-triangle
mesh (a grid of built-in houses) with frustum + occlusion culling, frustum culling only, and none;
and RoomClassifyActive-v0 wrapped in RoomBelief at 128x128 on one core (a child process pinned to
CPU 0 with LP_NUM_THREADS=1), driven by the rotate policy, resets included, with each belief of
BELIEFS.
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def poses_for(sim, scene, count, seed=0):
    rng = np.random.default_rng(seed)
    poses = []
    rooms = scene.labelled_rooms()
    while len(poses) < count:
        room = rooms[len(poses) % len(rooms)]
        poses.extend(sim.sample_poses(room.id, rng, 4))
    return poses[:count]


def timed(fn, items, passes: int = 3) -> float:
    """Items per second: the median of ``passes`` passes after a warm-up (shader variants compile
    on first use; the machine's other load comes and goes)."""
    for item in items[:10]:
        fn(item)
    rates = []
    for _ in range(passes):
        start = time.perf_counter()
        for item in items:
            fn(item)
        rates.append(len(items) / (time.perf_counter() - start))
    return float(np.median(rates))


def tiled_mesh(mesh, copies: int, spacing: float, textured: bool = True):
    """``copies`` copies of ``mesh`` on a grid; untextured, it is one vertex-coloured mesh with no
    textured architecture, as a Matterport3D semantic mesh is."""
    from roomenv.scene.mesh import MeshPart, SceneMesh

    parts = []
    side = int(np.ceil(np.sqrt(copies)))
    for k in range(copies):
        offset = np.array([(k % side) * spacing, (k // side) * spacing, 0.0], dtype=np.float32)
        for part in mesh.parts:
            if textured:
                parts.append(MeshPart(part.vertices + offset, part.faces, part.face_ids, part.colors, part.uv,
                                      part.texture, part.name))
            else:
                parts.append(MeshPart(part.vertices + offset, part.faces, part.face_ids, part.colors))
    return SceneMesh(parts)


#: the beliefs measured: the issue's logreg on whole rooms' objects, logreg-nearby (objects and how
#: near they were seen, trained on partial views: it also reads each view's distances), logreg-in-room
#: (and what each view shows through openings), fused (objects x depth: an image belief, summed
#: over the episode's views; it fits on the training rooms' partial views with their depth, ~1 min)
#: and fused-in-room (fused over logreg-in-room's objects): name -> (the agent, its options)
BELIEFS = {"logreg": ("logreg", {}), "logreg-nearby": ("logreg-nearby", {}), "logreg-in-room": ("logreg-in-room", {}),
           "fused": ("fused", {}),
           "fused-in-room": ("fused", {"objects": "logreg-in-room", "object_C": 0.1, "depth_weight": 1})}


def active_steps_per_second(frames: int, belief_name: str = "logreg") -> float:
    """RoomClassifyActive-v0 + RoomBelief at 128x128, rotate policy, resets included."""
    import gymnasium as gym

    import roomenv  # noqa: F401
    from agents.baselines import LogRegAgent
    from agents.policies import make_policy
    from eval.policy_eval import fit_belief_agent, make_active_env

    if belief_name == "logreg":
        rooms = gym.make("RoomClassify-v0", split="train", obs_keys=("objects",), progress=False)
        base = rooms.unwrapped
        belief = LogRegAgent.for_env(rooms).fit([(base.language_observation(i), base.room_labels.index(r.label))
                                                 for i, r in enumerate(base.records)])
    else:
        agent_name, belief_options = BELIEFS[belief_name]
        belief = fit_belief_agent(agent_name, progress=False, **belief_options)
    env = make_active_env("test", belief)
    policy = make_policy("rotate", env)
    obs, _ = env.reset(seed=0)
    for _ in range(20):   # warm-up: the first scene's mesh and shaders
        obs, *_ = env.step(1)
    obs, _ = env.reset(seed=0)
    steps, start = 0, time.perf_counter()
    while steps < frames:
        obs, _, terminated, truncated, _ = env.step(policy.act(obs))
        steps += 1
        if terminated or truncated:
            obs, _ = env.reset()
            policy.reset()
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def active_row(frames: int, belief_name: str = "logreg"):
    """The active-env rate measured in a child process on one core."""
    import os
    import subprocess
    import sys

    out = subprocess.run([sys.executable, __file__, "--active-only", "--frames", str(frames), "--belief", belief_name],
                         check=True, capture_output=True, text=True,
                         env={**os.environ, "LP_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
                         preexec_fn=lambda: os.sched_setaffinity(0, {0}))
    return (f"RoomClassifyActive-v0 + RoomBelief ({belief_name}), 128x128, 1 core (rotate policy, resets included)",
            float(out.stdout.strip().splitlines()[-1]), float("nan"))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--resolution", type=int, default=224)
    parser.add_argument("--house", type=int, default=32, help="built-in house seed (default: a test house)")
    parser.add_argument("--active-only", action="store_true", help="only the active-env rate (steps/s), in this process")
    parser.add_argument("--belief", default="logreg", choices=BELIEFS, help="the belief of --active-only (default logreg)")
    args = parser.parse_args()
    if args.active_only:
        print(f"{active_steps_per_second(max(args.frames, 300), args.belief):.2f}")
        return
    rows = renderer_rows(args.house, args.resolution, args.frames) + env_rows(args.resolution, args.frames)
    rows.extend(active_row(args.frames, name) for name in BELIEFS)
    print(f"\n{'what':<72} {'per s':>9} {'peak RSS MB':>12}")
    for name, rate, rss in rows:
        print(f"{name:<72} {rate:>9.1f} {rss:>12.0f}")


def renderer_rows(house: int, res: int, frames: int) -> list[tuple]:
    """The renderer and the ray-caster on a built-in house, then on a ~1M-triangle tiling of it with
    each kind of culling, textured and not."""
    from roomenv.scene.builtin import ensure_house
    from roomenv.scene.mp3d import load_scene
    from roomenv.sim.renderer import CHUNK_SIZE, Renderer
    from roomenv.sim.simulator import Simulator

    rows = []
    scene = load_scene(ensure_house(house))
    sim = Simulator(scene, res, res)
    cameras = [sim.camera(p) for p in poses_for(sim, scene, frames)]
    rows.append((f"renderer (moderngl/EGL) {res}x{res}, {sim.mesh.n_faces:,} triangles",
                 timed(sim.renderer.render, cameras), rss_mb()))
    rows.append((f"ray-caster (embree) {res}x{res}", timed(sim.raycaster.render, cameras[: max(20, frames // 5)]), rss_mb()))
    copies = int(np.ceil(1_000_000 / sim.mesh.n_faces))
    big = tiled_mesh(sim.mesh, copies, spacing=25.0)
    for culling, chunk, occlusion in (("frustum + occlusion", CHUNK_SIZE, True),
                                      ("frustum only", CHUNK_SIZE, False), ("off", 1e6, False)):
        r = Renderer(big, res, res, ctx=sim.renderer.ctx, cull_textured=True, occlusion_culling=occlusion,
                     chunk_size=chunk)
        rows.append((f"renderer, {big.n_faces:,} triangles, culling {culling}", timed(r.render, cameras[:50]), rss_mb()))
        r.close()
    plain = tiled_mesh(sim.mesh, copies, spacing=25.0, textured=False)
    for culling, occlusion in (("frustum + occlusion", True), ("frustum only", False)):
        r = Renderer(plain, res, res, ctx=sim.renderer.ctx, occlusion_culling=occlusion)
        rows.append((f"  same, untextured as a Matterport3D mesh, culling {culling}", timed(r.render, cameras[:50]),
                     rss_mb()))
        r.close()
    sim.close()
    return rows


def env_rows(res: int, frames: int) -> list[tuple]:
    """RoomClassify-v0's steps per second, one env and two async ones (resets included)."""
    import gymnasium as gym

    import roomenv  # noqa: F401

    env = gym.make("RoomClassify-v0", split="test", resolution=res, views_per_room=8)
    env.reset(seed=0)
    steps, start = 0, time.perf_counter()
    while steps < frames:
        *_, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        if terminated or truncated:
            env.reset()
    rows = [(f"RoomClassify-v0 env.step, 1 env ({res}x{res}, resets included)", steps / (time.perf_counter() - start),
             rss_mb())]
    env.close()
    envs = gym.make_vec("RoomClassify-v0", num_envs=2, vectorization_mode="async",
                        vector_kwargs={"context": "spawn"}, split="test", resolution=res, views_per_room=8)
    envs.reset(seed=0)
    envs.step(envs.action_space.sample())
    steps, start = 0, time.perf_counter()
    while steps < frames:
        envs.step(envs.action_space.sample())
        steps += 2
    rows.append(("RoomClassify-v0 env.step, 2 async envs (total steps/s)", steps / (time.perf_counter() - start),
                 rss_mb()))
    envs.close()
    return rows


if __name__ == "__main__":
    main()
