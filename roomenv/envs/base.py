"""What both room environments share: data sources, observations, scene simulators, rendering."""

from __future__ import annotations

import inspect
import os
import warnings
import zlib

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from roomenv import labels, options as options_
from roomenv.errors import ConfigError
from roomenv.name_mapping import NameReport
from roomenv.rooms import OBJECT_NAMES, DataSourceError, RoomRecord, load_records
from roomenv.sim.freespace import Pose, draw_free_space
from roomenv.sim.lighting import apply_light, room_light_gain
from roomenv.sim.openings import nearest_surface_above, seen_through_opening, surface_points
from roomenv.sim.renderer import create_egl_context
from roomenv.sim.simulator import BACKENDS, Simulator

IMAGE_KEYS = ("rgb", "depth", "semantic")
#: per-view keys computed from the rendered images (not whole-room facts)
VIEW_KEYS = (*IMAGE_KEYS, "visible_objects", "visible_distance", "visible_in_room")
STRUCTURE_KEYS = ("room_size", "object_labels", "object_positions", "object_mask")
ALL_KEYS = (*IMAGE_KEYS, "visible_objects", "visible_distance", "visible_in_room", "objects", *STRUCTURE_KEYS)
DEFAULT_KEYS = ("rgb", "objects", *STRUCTURE_KEYS)
LANGUAGE_KEYS = ("objects", "object_labels", "object_mask")
MAX_DISTANCE = 1000.0  # metres: bound of depth, sizes and positions (the far plane is at 100 m)
#: ``visible_distance`` / ``seen_distance`` of a label no visible object has
NOT_VISIBLE = MAX_DISTANCE
#: the surfaces that bound a room (an opening is a hole in one): ``visible_in_room`` looks for them
ROOM_SURFACES = frozenset({"wall", "floor", "ceiling", "door", "window"})


CEILING_CLEARANCE = 0.05  # metres: the camera stays at least this far below a room's top


def _check_camera_height(records: list[RoomRecord], camera_height: float):
    """The camera must stand inside every room: below its ceiling (the top of its box)."""
    for record in records:
        height = float(record.room_size[2])
        if camera_height > height - CEILING_CLEARANCE:
            raise ConfigError(
                f"camera_height {camera_height:g} m is at or above the ceiling of room "
                f"{record.scene_id}/{record.room_id} ({record.label}, {height:.2f} m high); "
                f"use at most {max(0.1, height - CEILING_CLEARANCE):.2f} m")


class RoomEnvBase(gym.Env):
    """Loads rooms from a source, builds the observation space and renders views of rooms."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}
    #: subclasses: their default observation keys (with images), keys of their own, keys they refuse
    default_obs_keys: tuple[str, ...] | None = None
    extra_obs_keys: tuple[str, ...] = ()
    excluded_obs_keys: tuple[str, ...] = ()
    excluded_reason = ""
    #: the env observes only rendered views (a source without meshes is refused)
    needs_meshes = False

    def __init__(self, source: str = "builtin", data_path: str | None = None, split: str = "train",
                 label_space: str = "nyuClass", resolution=(224, 224), obs_keys=None,
                 hfov_deg: float = 90.0, camera_height: float = 1.5, max_objects: int = 64,
                 backend: str = "opengl", shuffle: bool = False, render_mode: str | None = None,
                 progress: bool = True, view_cache: str | None = None, visible_min_pixels: int | None = None,
                 visible_range: float | None = None, lighting_jitter: float = 0.3, object_names: str = "labels",
                 antialias: bool = False, **unknown):
        if unknown:
            raise ConfigError(f"{type(self).__name__} has no option {', '.join(map(repr, sorted(unknown)))}; its options "
                              f"are {', '.join(env_options(type(self)))}")
        self.label_space = labels.check_label_space(label_space)
        self.source, self.split = source, split
        self.shuffle = options_.boolean("shuffle", shuffle)
        self.width, self.height = options_.resolution(resolution)
        self.hfov_deg = options_.number("hfov_deg", hfov_deg, 1.0, 170.0)
        self.camera_height = options_.number("camera_height", camera_height, 0.1, 10.0)
        self.max_objects = options_.integer("max_objects", max_objects, 1, 100_000)
        options_.choice("backend", backend, BACKENDS)
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"unsupported render_mode {render_mode!r}; expected None or 'rgb_array'")
        self.backend, self.render_mode = backend, render_mode
        if view_cache is not None and (not isinstance(view_cache, (str, os.PathLike)) or not str(view_cache)):
            raise ConfigError(f"view_cache must be a directory path, got {view_cache!r}")
        self.view_cache = None if view_cache is None else str(view_cache)
        self.lighting_jitter = options_.number("lighting_jitter", lighting_jitter, 0.0, 0.9)
        #: 4x multisampled colour (depth and ids stay exact); about half the frame rate on llvmpipe
        self.antialias = options_.boolean("antialias", antialias)
        self.visible_min_pixels = (max(1, round(self.width * self.height / 2000)) if visible_min_pixels is None
                                   else options_.integer("visible_min_pixels", visible_min_pixels, 1))
        #: a detector's range: object pixels farther than this (metres) do not count as visible
        self.visible_range = (None if visible_range is None
                              else options_.number("visible_range", visible_range, 0.1, MAX_DISTANCE))
        #: what free-text object names became (scene graphs, rooms-jsonl with object_names="free")
        self.name_report = NameReport(self.label_space)
        self.records: list[RoomRecord] = load_records(source, data_path, split, label_space,
                                                      options_.boolean("progress", progress),
                                                      options_.choice("object_names", object_names, OBJECT_NAMES),
                                                      self.name_report)
        self.has_images = all(r.has_mesh for r in self.records)
        self.has_positions = all(r.has_positions for r in self.records)
        if self.needs_meshes and not self.has_images:
            raise ConfigError(f"{type(self).__name__} observes only what its camera shows, so it needs a source with "
                              f"meshes (builtin, or mp3d with .glb/_semantic.ply); source {source!r} has only object "
                              "lists here: use RoomClassify-v0")
        if self.has_images:
            _check_camera_height(self.records, self.camera_height)
        self.obs_keys = self._checked_obs_keys(obs_keys, source, backend)
        self.room_labels: tuple[str, ...] = labels.ROOM_LABELS
        self.object_vocabulary: tuple[str, ...] = labels.vocabulary(label_space)
        self._vocab_index = {label: i for i, label in enumerate(self.object_vocabulary)}
        self.observation_space = spaces.Dict({k: self._space(k) for k in self.obs_keys})
        self._start_state()

    def _checked_obs_keys(self, obs_keys, source: str, backend: str) -> tuple[str, ...]:
        """``obs_keys`` (the source's default where None), each a key this env and source can observe."""
        if obs_keys is None:
            obs_keys = (self.default_obs_keys or DEFAULT_KEYS) if self.has_images else \
                (("objects", *STRUCTURE_KEYS) if self.has_positions else LANGUAGE_KEYS)
        if not isinstance(obs_keys, (list, tuple)) or not all(isinstance(k, str) for k in obs_keys):
            raise ConfigError(f"obs_keys must be a list of key names, got {obs_keys!r}")
        obs_keys = tuple(obs_keys)
        known = [k for k in (*ALL_KEYS, *self.extra_obs_keys) if k not in self.excluded_obs_keys]
        excluded = [k for k in obs_keys if k in self.excluded_obs_keys]
        if excluded and self.has_images:   # (a source without meshes fails in the subclass, more clearly)
            raise ConfigError(f"{type(self).__name__} has no {excluded} observations: {self.excluded_reason}")
        unknown = [k for k in obs_keys if k not in known]
        if unknown or not obs_keys:
            raise ConfigError(f"unknown observation keys {unknown}; choose from {known}")
        missing = [k for k in obs_keys if (k in VIEW_KEYS and not self.has_images)
                   or (k in ("room_size", "object_positions") and not self.has_positions)]
        if missing:
            what = "meshes" if any(k in VIEW_KEYS for k in missing) else "object positions"
            raise ConfigError(f"source {source!r} has no {what} here, so no {missing} observations; "
                              f"use obs_keys from {list(LANGUAGE_KEYS)}")
        if backend == "raycast" and "rgb" in obs_keys:
            raise ConfigError("backend 'raycast' renders depth and semantic only; drop 'rgb' or use 'opengl'")
        return obs_keys

    def _start_state(self):
        """The episode state before the first reset."""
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
        self._capped_warned: set = set()

    # ------------------------------------------------------------------ spaces
    def _space(self, key: str) -> spaces.Space:
        h, w, n, v = self.height, self.width, self.max_objects, len(self.object_vocabulary)
        return {
            "rgb": lambda: spaces.Box(0, 255, (h, w, 3), np.uint8),
            "depth": lambda: spaces.Box(0.0, MAX_DISTANCE, (h, w), np.float32),
            "semantic": lambda: spaces.Box(-1, np.iinfo(np.int32).max, (h, w), np.int32),
            "objects": lambda: spaces.MultiBinary(v),
            "visible_objects": lambda: spaces.MultiBinary(v),
            "visible_distance": lambda: spaces.Box(0.0, NOT_VISIBLE, (v,), np.float32),
            "visible_in_room": lambda: spaces.MultiBinary(v),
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
        if options is not None and not isinstance(options, dict):
            raise ConfigError(f"reset options must be a dict, got {options!r}")
        options = dict(options or {})
        unknown = set(options) - {"episode_index", "scene_id", "room_id"}
        if unknown:
            raise ConfigError(f"unknown reset options {sorted(unknown)}; use episode_index or scene_id + room_id")
        by_room = {"scene_id", "room_id"} & set(options)
        if "episode_index" in options and by_room:
            raise ConfigError(f"reset options name the episode twice ({options!r}): give episode_index or "
                              "scene_id + room_id, not both")
        if by_room and by_room != {"scene_id", "room_id"}:
            raise ConfigError(f"reset option {sorted(by_room)[0]} needs {sorted({'scene_id', 'room_id'} - by_room)[0]} "
                              f"too: a room is named by scene_id + room_id (got {options!r})")
        if "episode_index" in options:
            index = options_.integer("reset option episode_index", options["episode_index"], 0, len(self.records) - 1)
        elif by_room:
            matches = [i for i, r in enumerate(self.records)
                       if r.scene_id == options.get("scene_id") and r.room_id == options.get("room_id")]
            if not matches:
                raise ConfigError(f"no room scene_id={options.get('scene_id')!r} room_id={options.get('room_id')!r} "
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
            if self._sim is not None:
                self._sim.close()
            if self.backend == "opengl" and self._gl_context is None:
                self._gl_context = create_egl_context()
            cache_keys = [k for k in IMAGE_KEYS if k in self.obs_keys]
            if self.needs_visible or self.needs_distance or self.needs_in_room or "visible_objects" in self.obs_keys:
                needed = ["semantic"] + (["depth"] if self.visible_range is not None or self.needs_distance
                                         or self.needs_in_room else [])
                cache_keys += [k for k in needed if k not in cache_keys]
            self._sim = Simulator(self.record.scene_path, self.width, self.height, self.hfov_deg,
                                  self.backend, gl_context=self._gl_context, view_cache=self.view_cache,
                                  cache_keys=cache_keys, samples=4 if self.antialias else 0)
            self._sim_scene = self.record.scene_id
            # object id -> vocabulary index (-1: no label in this space), for visible_objects
            objects = self._sim.scene.objects
            size = max((o.id for o in objects), default=-1) + 2
            self._id_to_label = np.full(size, -1, dtype=np.int64)
            #: object id -> whether it is a room surface (index -1: unlabelled geometry, e.g. a home's walls)
            self._id_is_surface = np.zeros(size, dtype=bool)
            self._id_is_surface[-1] = True
            for obj in objects:
                name = obj.label(self.label_space)
                if obj.id >= 0 and name in self._vocab_index:
                    self._id_to_label[obj.id] = self._vocab_index[name]
                if obj.id >= 0:
                    self._id_is_surface[obj.id] = bool(ROOM_SURFACES & {obj.nyu_class, obj.mpcat40, obj.raw_category})
        return self._sim

    # ------------------------------------------------------------------ observations
    def language_observation(self, index: int) -> dict:
        """The non-image observation of episode ``index`` (no rendering): for training agents."""
        obs = self._language_obs(self.records[index])
        return {k: obs[k] for k in self.obs_keys if k in obs}

    def _language_obs(self, record: RoomRecord | None = None) -> dict:
        """``objects`` holds every label of the room; the padded per-object arrays hold at most
        ``max_objects`` instances, chosen round-robin over the labels (one of each label first)."""
        record, obs = record or self.record, {}
        names = record.object_labels[self.label_space]
        if "objects" in self.obs_keys:
            hot = np.zeros(len(self.object_vocabulary), dtype=np.int8)
            hot[[self._vocab_index[n] for n in names]] = 1
            obs["objects"] = hot
        kept = self._capped_instances(record)
        kept_names = [names[i] for i in kept]
        if "object_labels" in self.obs_keys:
            ids = np.full(self.max_objects, -1, dtype=np.int64)
            ids[: len(kept)] = [self._vocab_index[n] for n in kept_names]
            obs["object_labels"] = ids
        if "object_mask" in self.obs_keys:
            mask = np.zeros(self.max_objects, dtype=np.int8)
            mask[: len(kept)] = 1
            obs["object_mask"] = mask
        if "object_positions" in self.obs_keys:
            positions = np.zeros((self.max_objects, 3), dtype=np.float32)
            positions[: len(kept)] = record.object_positions[self.label_space][kept]
            obs["object_positions"] = positions
        if "room_size" in self.obs_keys:
            obs["room_size"] = record.room_size.astype(np.float32)
        return obs

    def _capped_instances(self, record: RoomRecord) -> list[int]:
        """Indices of the object instances the padded arrays keep (all when they fit)."""
        names = record.object_labels[self.label_space]
        if len(names) <= self.max_objects:
            return list(range(len(names)))
        rank, seen = [], {}
        for i, name in enumerate(names):
            seen[name] = seen.get(name, -1) + 1
            rank.append((seen[name], i))
        kept = sorted(i for _, i in sorted(rank)[: self.max_objects])
        key = (record.scene_id, record.room_id)
        if key not in self._capped_warned:
            self._capped_warned.add(key)
            warnings.warn(f"room {record.scene_id}/{record.room_id} has {len(names)} object instances; "
                          f"object_labels/object_positions keep {self.max_objects} (max_objects), one of each "
                          f"label first; 'objects' keeps all {len(set(names))} labels", stacklevel=3)
        return kept

    def _view_obs(self, pose: Pose, pitch: float = 0.0) -> dict:
        wanted = [k for k in VIEW_KEYS if k in self.obs_keys or (k == "visible_objects" and self.needs_visible)
                  or (k == "visible_distance" and self.needs_distance)
                  or (k == "visible_in_room" and self.needs_in_room)]
        if not wanted and self.render_mode is None:
            return {}
        view = self.simulator().render(pose, pitch)
        if self.lighting_jitter and "rgb" in view and ("rgb" in wanted or self.render_mode is not None):
            gain = room_light_gain(self.record.scene_id, self.record.room_id, self.lighting_jitter)
            view = {**view, "rgb": apply_light(view["rgb"], gain)}
        self._view = view
        obs = {k: view[k] for k in wanted if k in IMAGE_KEYS}
        if "visible_objects" in wanted:
            obs["visible_objects"] = self.visible_objects(view["semantic"], view.get("depth"))
        if "visible_distance" in wanted:
            obs["visible_distance"] = self.visible_distance(view["semantic"], view["depth"])
        if "visible_in_room" in wanted:
            obs["visible_in_room"] = self.visible_in_room(view["semantic"], view["depth"],
                                                          self.simulator().camera(pose, pitch))
        return obs

    @property
    def needs_visible(self) -> bool:
        """Whether views compute ``visible_objects`` even when it is not an observation key."""
        return False

    @property
    def needs_distance(self) -> bool:
        """Whether views compute ``visible_distance`` (and so render depth) even when it is not an
        observation key."""
        return "visible_distance" in self.obs_keys

    @property
    def needs_in_room(self) -> bool:
        """Whether views compute ``visible_in_room`` (and so render depth) even when it is not an
        observation key."""
        return "visible_in_room" in self.obs_keys

    def visible_instances(self, semantic: np.ndarray, depth: np.ndarray | None = None) -> tuple:
        """The objects a view shows: (object ids, their vocabulary indices, the mask of the pixels that
        count), for objects with a label in this space covering at least ``visible_min_pixels``
        pixels (with ``visible_range``: pixels at most that far away, by ``depth``)."""
        near = semantic >= 0
        if self.visible_range is not None:
            if depth is None:
                raise ConfigError("visible_range needs the view's depth")
            near &= depth <= self.visible_range
        ids = semantic[near].ravel()
        if not ids.size:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), near
        counts = np.bincount(ids, minlength=len(self._id_to_label) - 1)
        seen = np.flatnonzero(counts >= self.visible_min_pixels)
        seen = seen[seen < len(self._id_to_label)]
        label = self._id_to_label[seen]
        return seen[label >= 0], label[label >= 0], near

    def visible_objects(self, semantic: np.ndarray, depth: np.ndarray | None = None) -> np.ndarray:
        """Multi-hot of the labels of the objects the view shows (:meth:`visible_instances`)."""
        hot = np.zeros(len(self.object_vocabulary), dtype=np.int8)
        hot[self.visible_instances(semantic, depth)[1]] = 1
        return hot

    def visible_distance(self, semantic: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Per label, how far away (metres of depth) the nearest object of that label the view shows
        is: the median depth of its pixels that count (what a detector with a depth camera reports);
        :data:`NOT_VISIBLE` for a label no visible object has."""
        ids, labels_, counted = self.visible_instances(semantic, depth)
        distance = np.full(len(self.object_vocabulary), NOT_VISIBLE, dtype=np.float32)
        for object_id, label in zip(ids, labels_):
            d = float(np.median(depth[counted & (semantic == object_id)]))
            distance[label] = min(distance[label], d)
        return distance

    def visible_in_room(self, semantic: np.ndarray, depth: np.ndarray, camera) -> np.ndarray:
        """Multi-hot of the labels with a visible object (:meth:`visible_instances`) seen in the
        camera's room, not through a doorway or window: no wall, door or window surface lies above
        it in the image nearer than itself (:mod:`roomenv.sim.openings`)."""
        ids, labels_, counted = self.visible_instances(semantic, depth)
        hot = np.zeros(len(self.object_vocabulary), dtype=np.int8)
        if not len(ids):
            return hot
        horizontal, height = surface_points(depth, camera)
        known = semantic < len(self._id_is_surface)   # (an id past the scene's objects: no surface)
        surface = known & self._id_is_surface[np.where(known, semantic, -1)]
        above = nearest_surface_above(horizontal, height, surface)
        for object_id, label in zip(ids, labels_):
            if not hot[label] and not seen_through_opening(counted & (semantic == object_id), horizontal, above):
                hot[label] = 1
        return hot

    def _observation(self, pose: Pose | None, pitch: float = 0.0) -> dict:
        obs = self._language_obs()
        if pose is not None:
            obs.update(self._view_obs(pose, pitch))
        return {k: obs[k] for k in self.obs_keys if k in obs}

    def _copy_obs(self) -> dict:
        """A fresh copy of the current observation (callers may keep what they get)."""
        return {k: v.copy() for k, v in self._obs.items()}

    def _check_action(self, action) -> int:
        array = np.asarray(action)
        if array.shape != () or array.dtype.kind not in "iu" or not self.action_space.contains(int(array)):
            raise ConfigError(f"invalid action {action!r}: expected an integer in [0, {self.action_space.n})")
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


def env_options(cls) -> list[str]:
    """The keyword options of an env class and the classes it builds on, in their order."""
    names = []
    for klass in cls.__mro__:
        if "__init__" in vars(klass):
            names += [n for n, p in inspect.signature(klass.__init__).parameters.items()
                      if p.kind is p.POSITIONAL_OR_KEYWORD and n != "self" and n not in names]
    return names
