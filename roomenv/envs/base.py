"""What both room environments share: data sources, observations, scene simulators, rendering."""

from __future__ import annotations

import zlib

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from roomenv import labels
from roomenv.rooms import DataSourceError, RoomRecord, load_records
from roomenv.sim.freespace import Pose, draw_free_space

IMAGE_KEYS = ("rgb", "depth", "semantic")
STRUCTURE_KEYS = ("room_size", "object_labels", "object_positions", "object_mask")
ALL_KEYS = (*IMAGE_KEYS, "objects", *STRUCTURE_KEYS)
DEFAULT_KEYS = ("rgb", "objects", *STRUCTURE_KEYS)
LANGUAGE_KEYS = ("objects", "object_labels", "object_mask")
MAX_DISTANCE = 1000.0  # metres: bound of depth, sizes and positions (the far plane is at 100 m)


def _resolution(value) -> tuple[int, int]:
    if isinstance(value, int):
        value = (value, value)
    try:
        width, height = (int(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"resolution must be an int or (width, height), got {value!r}") from None
    if not (8 <= width <= 4096 and 8 <= height <= 4096):
        raise ValueError(f"resolution must be within 8..4096 pixels, got {width}x{height}")
    return width, height


class RoomEnvBase(gym.Env):
    """Loads rooms from a source, builds the observation space and renders views of rooms."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, source: str = "builtin", data_path: str | None = None, split: str = "train",
                 label_space: str = "nyuClass", resolution=(224, 224), obs_keys=None,
                 hfov_deg: float = 90.0, camera_height: float = 1.5, max_objects: int = 64,
                 backend: str = "opengl", shuffle: bool = False, render_mode: str | None = None,
                 progress: bool = True):
        self.label_space = labels.check_label_space(label_space)
        self.source, self.split, self.shuffle = source, split, bool(shuffle)
        self.width, self.height = _resolution(resolution)
        if not 1.0 <= float(hfov_deg) <= 170.0:
            raise ValueError(f"hfov_deg must be within [1, 170], got {hfov_deg!r}")
        if not 0.1 <= float(camera_height) <= 3.0:
            raise ValueError(f"camera_height must be within [0.1, 3.0] m, got {camera_height!r}")
        if int(max_objects) < 1:
            raise ValueError(f"max_objects must be positive, got {max_objects!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"unsupported render_mode {render_mode!r}; expected None or 'rgb_array'")
        self.hfov_deg, self.camera_height, self.max_objects = float(hfov_deg), float(camera_height), int(max_objects)
        self.backend, self.render_mode = backend, render_mode
        self.records: list[RoomRecord] = load_records(source, data_path, split, label_space, progress)
        self.has_images = all(r.has_geometry for r in self.records)
        if obs_keys is None:
            obs_keys = DEFAULT_KEYS if self.has_images else LANGUAGE_KEYS
        obs_keys = tuple(obs_keys)
        unknown = [k for k in obs_keys if k not in ALL_KEYS]
        if unknown or not obs_keys:
            raise ValueError(f"unknown observation keys {unknown}; choose from {list(ALL_KEYS)}")
        if not self.has_images:
            missing = [k for k in obs_keys if k in IMAGE_KEYS or k in ("room_size", "object_positions")]
            if missing:
                raise ValueError(f"source {source!r} has no geometry, so no {missing} observations; "
                                 f"use obs_keys from {list(LANGUAGE_KEYS)}")
        if backend == "raycast" and "rgb" in obs_keys:
            raise ValueError("backend 'raycast' renders depth and semantic only; drop 'rgb' or use 'opengl'")
        self.obs_keys = obs_keys
        self.room_labels: tuple[str, ...] = labels.ROOM_LABELS
        self.object_vocabulary: tuple[str, ...] = labels.vocabulary(label_space)
        self._vocab_index = {label: i for i, label in enumerate(self.object_vocabulary)}
        self.observation_space = spaces.Dict({k: self._space(k) for k in obs_keys})
        self._sim = None
        self._sim_scene = None
        self._gl_context = None
        self._pose_seed = 0
        self._cursor = -1
        self._order = np.arange(len(self.records))
        self.record: RoomRecord | None = None
        self._obs = None
        self._view = None
        self._free = None

    # ------------------------------------------------------------------ spaces
    def _space(self, key: str) -> spaces.Space:
        h, w, n, v = self.height, self.width, self.max_objects, len(self.object_vocabulary)
        return {
            "rgb": lambda: spaces.Box(0, 255, (h, w, 3), np.uint8),
            "depth": lambda: spaces.Box(0.0, MAX_DISTANCE, (h, w), np.float32),
            "semantic": lambda: spaces.Box(-1, np.iinfo(np.int32).max, (h, w), np.int32),
            "objects": lambda: spaces.MultiBinary(v),
            "room_size": lambda: spaces.Box(0.0, MAX_DISTANCE, (3,), np.float32),
            "object_labels": lambda: spaces.Box(-1, v - 1, (n,), np.int64),
            "object_positions": lambda: spaces.Box(-MAX_DISTANCE, MAX_DISTANCE, (n, 3), np.float32),
            "object_mask": lambda: spaces.MultiBinary(n),
        }[key]()

    # ------------------------------------------------------------------ episodes
    def _start_episode(self, seed, options) -> RoomRecord:
        if seed is not None:
            self._pose_seed = int(seed)
            self._cursor = -1
            self._order = (self.np_random.permutation(len(self.records)) if self.shuffle
                           else np.arange(len(self.records)))
        options = dict(options or {})
        unknown = set(options) - {"episode_index", "scene_id", "room_id"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; use episode_index or scene_id + room_id")
        if "episode_index" in options:
            index = int(options["episode_index"])
            if not 0 <= index < len(self.records):
                raise ValueError(f"episode_index {index} out of range [0, {len(self.records)})")
        elif "scene_id" in options or "room_id" in options:
            matches = [i for i, r in enumerate(self.records)
                       if r.scene_id == options.get("scene_id") and r.room_id == options.get("room_id")]
            if not matches:
                raise ValueError(f"no room scene_id={options.get('scene_id')!r} room_id={options.get('room_id')!r} "
                                 f"in split {self.split!r}")
            index = matches[0]
        else:
            self._cursor = (self._cursor + 1) % len(self.records)
            index = int(self._order[self._cursor])
        self.episode_index = index
        self.record = self.records[index]
        return self.record

    def _episode_rng(self) -> np.random.Generator:
        """Poses depend on the reset seed and the room only, not on the episode order."""
        key = zlib.crc32(f"{self.record.scene_id}/{self.record.room_id}".encode())
        return np.random.default_rng([self._pose_seed, key])

    def simulator(self):
        """The simulator of the current record's scene (one scene is kept loaded at a time)."""
        if self._sim_scene != self.record.scene_id:
            from roomenv.sim.simulator import Simulator

            if self._sim is not None:
                self._sim.close()
            if self.backend == "opengl" and self._gl_context is None:
                from roomenv.sim.renderer import create_egl_context

                self._gl_context = create_egl_context()
            self._sim = Simulator(self.record.scene_path, self.width, self.height, self.hfov_deg,
                                  self.backend, gl_context=self._gl_context)
            self._sim_scene = self.record.scene_id
        return self._sim

    # ------------------------------------------------------------------ observations
    def language_observation(self, index: int) -> dict:
        """The non-image observation of episode ``index`` (no rendering): for training agents."""
        obs = self._language_obs(self.records[index])
        return {k: obs[k] for k in self.obs_keys if k in obs}

    def _language_obs(self, record: RoomRecord | None = None) -> dict:
        record, obs = record or self.record, {}
        names = record.object_labels[self.label_space][: self.max_objects]
        if "objects" in self.obs_keys:
            hot = np.zeros(len(self.object_vocabulary), dtype=np.int8)
            hot[[self._vocab_index[n] for n in names]] = 1
            obs["objects"] = hot
        if "object_labels" in self.obs_keys:
            ids = np.full(self.max_objects, -1, dtype=np.int64)
            ids[: len(names)] = [self._vocab_index[n] for n in names]
            obs["object_labels"] = ids
        if "object_mask" in self.obs_keys:
            mask = np.zeros(self.max_objects, dtype=np.int8)
            mask[: len(names)] = 1
            obs["object_mask"] = mask
        if "object_positions" in self.obs_keys:
            positions = np.zeros((self.max_objects, 3), dtype=np.float32)
            got = record.object_positions[self.label_space][: self.max_objects]
            positions[: len(got)] = got
            obs["object_positions"] = positions
        if "room_size" in self.obs_keys:
            obs["room_size"] = record.room_size.astype(np.float32)
        return obs

    def _view_obs(self, pose: Pose, pitch: float = 0.0) -> dict:
        wanted = [k for k in IMAGE_KEYS if k in self.obs_keys]
        if not wanted and self.render_mode is None:
            return {}
        view = self.simulator().render(pose, pitch)
        self._view = view
        return {k: view[k] for k in wanted}

    def _observation(self, pose: Pose | None, pitch: float = 0.0) -> dict:
        obs = self._language_obs()
        if pose is not None:
            obs.update(self._view_obs(pose, pitch))
        return {k: obs[k] for k in self.obs_keys}

    def _copy_obs(self) -> dict:
        """A fresh copy of the current observation (callers may keep what they get)."""
        return {k: v.copy() for k, v in self._obs.items()}

    def _check_action(self, action) -> int:
        array = np.asarray(action)
        if array.shape != () or array.dtype.kind not in "iu" or not self.action_space.contains(int(array)):
            raise ValueError(f"invalid action {action!r}: expected an integer in [0, {self.action_space.n})")
        return int(array)

    # ------------------------------------------------------------------ rendering
    def _render_frame(self, poses: list[Pose], current: Pose | None) -> np.ndarray:
        height = self.height
        view = self._view["rgb"] if self._view is not None and "rgb" in self._view else \
            np.zeros((height, self.width, 3), np.uint8)
        if self._free is None:
            top_down = np.full((height, height, 3), 235, dtype=np.uint8)
        else:
            top_down = draw_free_space(self._free, poses, current, height)
        return np.concatenate([view, top_down], axis=1)

    def close(self):
        if self._sim is not None:
            self._sim.close()
            self._sim = None
            self._sim_scene = None
        if self._gl_context is not None:
            self._gl_context.release()
            self._gl_context = None
        super().close()


__all__ = ["RoomEnvBase", "DataSourceError"]
