"""``RoomClassify-v0``: one episode per room, one view per step, a room label answered per step.

The reward is 1 for a right answer and 0 otherwise, so an episode's return over its views counts
its image-wise correct answers. Language-only sources (room->object lists) have one step per room.
"""

from __future__ import annotations

from gymnasium import spaces

from roomenv import options
from roomenv.envs.base import RoomEnvBase
from roomenv.errors import EnvStateError


class RoomClassifyEnv(RoomEnvBase):
    """Room classification from views and scene-graph objects (the paper's benchmark).

    ## Description
    One episode is one room of a house: the agent sees the room's views one at a time and answers a
    room label at each. Sources: the built-in procedural houses, Matterport3D in its habitat layout,
    room->object lists (one step per room, no images) and Hydra scene graphs.

    ## Observation Space
    A ``Dict``; by default ``rgb`` (H x W x 3 uint8), ``objects`` (multi-hot over the object
    vocabulary), ``room_size`` (the room box's x, y, z lengths), ``object_labels`` (vocabulary indices,
    -1 padded to ``max_objects``), ``object_positions`` (relative to the room centre) and
    ``object_mask``. On request (``obs_keys``): ``depth`` (float32 metres, 0 = nothing), ``semantic``
    (int32 object ids, -1 = nothing), ``visible_objects``, ``visible_distance``, ``visible_in_room``.

    ## Action Space
    ``Discrete(23)``: the index of a room label in ``room_labels``.

    ## Rewards
    1 for a right answer (any of ``info["labels"]``), else 0: the return counts the right views.

    ## Starting State
    The next room of the split (in split order, or permuted by the reset seed with ``shuffle``); its
    views are the paper's poses: free-space cells and uniform yaw, drawn from the room and seed.

    ## Episode End
    Terminated after ``views_per_room`` views (one for a source without meshes); never truncated.

    ## Arguments
    ``views_per_room`` (8) and ``view_stride`` (1: every sampled pose; the paper evaluates every
    4th), and the options every room env takes: ``source``, ``data_path``, ``split``,
    ``label_space``, ``resolution``, ``obs_keys``, ``hfov_deg``, ``camera_height``, ``max_objects``,
    ``backend``, ``shuffle``, ``render_mode``, ``progress``, ``view_cache``, ``visible_min_pixels``,
    ``visible_range``, ``lighting_jitter``, ``object_names``, ``antialias`` (README.md has the table).

    ## Registered Configurations
    ``RoomClassify-v0``.
    """

    def __init__(self, views_per_room: int = 8, view_stride: int = 1, **kwargs):
        super().__init__(**kwargs)
        views_per_room = options.integer("views_per_room", views_per_room, 1, 100)
        self.view_stride = options.integer("view_stride", view_stride, 1, 100)
        self.views_per_room = views_per_room if self.has_images else 1
        self.action_space = spaces.Discrete(len(self.room_labels))
        self.poses = []
        self.view_index = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        record = self._start_episode(seed, options)
        self.label_index = self.room_labels.index(record.label)
        #: every right answer (a scene-graph room may be both dining room and kitchen)
        self.label_indices = tuple(self.room_labels.index(label) for label in record.labels)
        self.view_index = 0
        self._view = None
        if self.has_images:
            sim = self.simulator()
            self.poses = sim.sample_poses(record.room_id, self._episode_rng(), 100, self.camera_height)
            self.poses = self.poses[:: self.view_stride][: self.views_per_room]
            self._free = sim.free_space(record.room_id)
        else:
            self.poses = []
        self._obs = self._observation(self._pose())
        return self._copy_obs(), self._info()

    @property
    def n_views(self) -> int:
        return max(1, len(self.poses))

    def _pose(self):
        return self.poses[self.view_index] if self.poses else None

    def _info(self, **extra) -> dict:
        pose = self._pose()
        return {"scene_id": self.record.scene_id, "room_id": self.record.room_id,
                "label": self.record.label, "label_index": self.label_index,
                "labels": list(self.record.labels), "label_indices": list(self.label_indices),
                "episode_index": self.episode_index, "view_index": self.view_index,
                "n_views": self.n_views, "pose": None if pose is None else
                (pose.x, pose.y, pose.z, pose.yaw), **extra}

    def step(self, action):
        if self.record is None:
            raise EnvStateError("call reset() before step()")
        if self.view_index >= self.n_views:
            raise EnvStateError("episode is over: call reset()")
        answer = self._check_action(action)
        correct = answer in self.label_indices
        info = self._info(answer=answer, correct=correct)
        self.view_index += 1
        terminated = self.view_index >= self.n_views
        if not terminated:
            self._obs = self._observation(self._pose())
        return self._copy_obs(), float(correct), terminated, False, info

    def render(self):
        if self.render_mode != "rgb_array" or self.record is None:
            return None
        current = self.poses[min(self.view_index, len(self.poses) - 1)] if self.poses else None
        return self._render_frame(self.poses, current)
