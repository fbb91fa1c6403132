"""Where a benchmark's heavy steps run: episode collection (rendering every evaluation view into
the view cache), training-view rendering and per-room scoring. :class:`SerialExecutor` runs them
in this process; :class:`eval.ray_executor.RayExecutor` (``roomenv bench --workers N``) runs them as
Ray tasks, one scene per task, with the same results. Both speak in record indices of the
benchmark's envs, so an executor never needs to know which source the rooms came from."""

from __future__ import annotations

import time

import numpy as np
from tqdm.auto import tqdm

from eval.views import RoomViews, stream_room_views
from roomenv.envs.base import VIEW_KEYS

#: the env every benchmark step runs on
ENV_ID = "RoomClassify-v0"


def episode_of(env, obs: dict, info: dict) -> dict:
    """The light part of an episode (no views): what transforms and language agents read, and
    the camera poses (x, y, z, yaw) of its views."""
    return {"label": info["label_index"], "labels": info["label_indices"], "scene_id": info["scene_id"],
            "room_id": info["room_id"], "index": info["episode_index"],
            "obs": {k: v for k, v in obs.items() if k not in VIEW_KEYS}, "n_views": info["n_views"],
            "poses": [[round(float(v), 4) for v in (p.x, p.y, p.z, p.yaw)] for p in env.unwrapped.poses]}


def collect_rooms(env, indices, need_images: bool, progress=None) -> list[dict]:
    """Episodes of some rooms; with ``need_images`` each view is rendered once (into the view cache)."""
    episodes = []
    for index in indices:
        obs, info = env.reset(seed=0, options={"episode_index": index})   # poses: seed and room only
        if need_images:
            for _ in stream_room_views(env, index):
                pass
        episodes.append(episode_of(env, obs, info))
        if progress is not None:
            progress.update(1)
    return episodes


def render_rooms(env, indices, progress=None) -> list[int]:
    """Render (or find in the cache) every view of some rooms; the number of views of each."""
    counts = []
    env.reset(seed=0, options={"episode_index": indices[0]} if indices else None)
    for index in indices:
        counts.append(sum(1 for _ in stream_room_views(env, index)))
        if progress is not None:
            progress.update(1)
    return counts


def score_rooms(agent, env, episodes, reads_views: bool, progress=None) -> tuple[list[np.ndarray], float, int]:
    """(each room's view x label scores, seconds spent scoring, images scored). Language agents see
    the same objects in every view of a room, so one score row is repeated over its views."""
    scores, seconds, n_images = [], 0.0, 0
    for episode in episodes:
        agent.reset()
        if reads_views:
            images = list(RoomViews(env, episode["index"], episode["n_views"]))   # one room's views at a time
            start = time.perf_counter()
            room = _score_views(agent, [{**episode["obs"], **view} for view in images])
            n_images += len(images)
        else:
            start = time.perf_counter()
            room = np.tile(agent.scores(episode["obs"]), (episode["n_views"], 1))
        seconds += time.perf_counter() - start
        scores.append(room)
        if progress is not None:
            progress.update(1)
    return scores, seconds, n_images


def _score_views(agent, observations: list[dict]) -> np.ndarray:
    """Scores of a room's views, batched where the agent can (``batch_scores``)."""
    if hasattr(agent, "batch_scores"):
        return np.asarray(agent.batch_scores(observations))
    return np.stack([agent.scores(obs) for obs in observations])


class SerialExecutor:
    """Everything in this process, on the benchmark's own envs."""

    def __init__(self, progress: bool = True):
        self.progress = progress

    def collect_episodes(self, env, env_kwargs: dict, need_images: bool) -> list[dict]:
        n = len(env.unwrapped.records)
        with tqdm(total=n, desc="episodes", disable=not self.progress) as bar:
            return collect_rooms(env, range(n), need_images, bar)

    def render_views(self, env, env_kwargs: dict, indices: list[int]) -> list[int]:
        with tqdm(total=len(indices), desc="training views", disable=not self.progress) as bar:
            return render_rooms(env, indices, bar)

    def score(self, agent, env, env_kwargs: dict, episodes, reads_views: bool):
        with tqdm(total=len(episodes), desc=agent.name, disable=not self.progress) as bar:
            return score_rooms(agent, env, episodes, reads_views, bar)

    def close(self):
        pass
