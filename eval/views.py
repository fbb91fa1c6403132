"""Rendered views streamed from an environment, one room at a time, so memory stays bounded when
a split has thousands of views: nothing here holds more than one room's images. With the env's
``view_cache`` a second pass (a second agent, a second epoch) reads the views back from disk.
"""

from __future__ import annotations

from roomenv.envs.base import VIEW_KEYS


def stream_room_views(env, episode_index: int):
    """The per-view part of each observation (rgb, depth, semantic, visible_objects) of one room."""
    obs, info = env.reset(options={"episode_index": episode_index})
    yield {k: v for k, v in obs.items() if k in VIEW_KEYS}
    for _ in range(info["n_views"] - 1):
        obs, *_ = env.step(0)
        yield {k: v for k, v in obs.items() if k in VIEW_KEYS}


class RoomViews:
    """The views of one room, rendered (or read from the cache) on each iteration."""

    def __init__(self, env, episode_index: int, n_views: int):
        self.env, self.episode_index, self.n_views = env, episode_index, n_views

    def __len__(self) -> int:
        return self.n_views

    def __iter__(self):
        return stream_room_views(self.env, self.episode_index)


class ViewExamples:
    """Training examples ``({**room observation, **view}, label)`` over the views of some rooms,
    streamed room by room on each iteration (re-iterable; ``len`` is the number of views)."""

    def __init__(self, env, rooms: list[tuple[int, dict, int]], views_per_room: list[int]):
        self.env, self.rooms, self.views_per_room = env, rooms, views_per_room

    def __len__(self) -> int:
        return sum(self.views_per_room)

    def __iter__(self):
        for (index, obs, label), _ in zip(self.rooms, self.views_per_room):
            for view in stream_room_views(self.env, index):
                yield {**obs, **view}, label
