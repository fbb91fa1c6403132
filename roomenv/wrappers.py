"""Wrappers: make the room environments usable by Stable-Baselines3 and by text-based agents."""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from roomenv import options
from roomenv.envs.active import FORWARD, TURN_LEFT, TURN_RIGHT
from roomenv.envs.base import IMAGE_KEYS
from roomenv.sim.camera import Camera
from roomenv.errors import ConfigError


class SB3Observation(gym.ObservationWrapper):
    """A flat Dict of spaces SB3 accepts: uint8 images stay, everything else becomes a bounded
    float32 Box (depth clipped to ``max_depth`` metres, positions to ``max_extent``)."""

    def __init__(self, env: gym.Env, max_depth: float = 20.0, max_extent: float = 50.0):
        super().__init__(env)
        self.max_depth, self.max_extent = float(max_depth), float(max_extent)
        converted = {}
        for key, space in env.observation_space.spaces.items():
            if key == "rgb":
                converted[key] = space
            elif key == "depth":
                converted[key] = spaces.Box(0.0, self.max_depth, space.shape + (1,), np.float32)
            elif key == "semantic":
                continue  # instance ids carry no meaning across scenes
            elif isinstance(space, spaces.MultiBinary):
                converted[key] = spaces.Box(0.0, 1.0, space.shape, np.float32)
            elif key == "object_labels":
                converted[key] = spaces.Box(-1.0, float(space.high.max()), space.shape, np.float32)
            else:  # positions and sizes, flattened to 1-D
                converted[key] = spaces.Box(-self.max_extent, self.max_extent, (int(np.prod(space.shape)),),
                                            np.float32)
        self.observation_space = spaces.Dict(converted)

    def observation(self, observation):
        out = {}
        for key, space in self.observation_space.spaces.items():
            value = observation[key]
            if key == "rgb":
                out[key] = value
            elif key == "depth":
                out[key] = np.clip(value, 0.0, self.max_depth)[..., None].astype(np.float32)
            else:
                flat = np.asarray(value, dtype=np.float32).reshape(space.shape)
                out[key] = np.clip(flat, space.low, space.high)
        return out


def object_names(observation: dict, env: gym.Env) -> list[str]:
    """The object labels of an observation's multi-hot ``objects`` vector, as words."""
    vocabulary = env.unwrapped.object_vocabulary
    return [vocabulary[i] for i in np.flatnonzero(observation["objects"])]


#: what the active env accumulates over an episode that a belief's agent may read besides ``objects``
SEEN_KEYS = ("seen_distance", "seen_in_room")


def belief_seen_keys(agent) -> tuple[str, ...]:
    """The keys of :data:`SEEN_KEYS` a belief's agent reads (the active env must observe them)."""
    return tuple(k for k in SEEN_KEYS if k in getattr(agent, "needs", ()))


class RoomBelief(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Adds ``belief``: a frozen classifier's log-probabilities over the room labels for what has been
    seen so far. ``agent`` is any object with ``scores(observation)`` (an agent of ``agents/``, fitted);
    it reads the observation with ``objects`` set to ``obs[objects_key]`` (default ``seen_objects``,
    so the belief changes only when the camera shows something new; an agent that also reads
    ``seen_distance``, such as ``logreg-nearby``, changes when something is seen nearer too, and one
    that reads ``seen_in_room``, such as ``logreg-in-room``, when something is first seen in the room).
    Log-probabilities are clipped to [-clip, 0] so the space is bounded (SB3 accepts it).

    An agent that reads images too (``rgb``/``depth``/``semantic`` in its ``needs``, e.g. ``fused``:
    objects x depth) is an image agent summed over the views seen: the belief is the normalised sum
    of its scores for every distinct view of the episode so far, each read with the objects seen so
    far (as ``roomenv bench`` sums a room's view scores); it changes at every new view. Each view is
    scored once for what has been seen when it is first shown, and again only when something new is seen.

    ``held_out`` (optional) maps scene ids to agents to use in those houses instead of ``agent``:
    cross-fitting, where each training house gets a classifier that was trained without it, so a
    policy learns on a belief as often right (and as sure) as it will be in houses it has never seen."""

    #: beliefs kept for what was seen (a training run sees the same few object sets again and again)
    CACHE_SIZE = 4096

    def __init__(self, env: gym.Env, agent, objects_key: str = "seen_objects", clip: float = 30.0,
                 held_out: dict | None = None):
        gym.utils.RecordConstructorArgs.__init__(self, agent=agent, objects_key=objects_key, clip=clip,
                                                 held_out=held_out)
        gym.ObservationWrapper.__init__(self, env)
        if objects_key not in env.observation_space.spaces:
            raise ConfigError(f"RoomBelief reads {objects_key!r}, which the env does not observe "
                              f"(it has {sorted(env.observation_space.spaces)})")
        if not callable(getattr(agent, "scores", None)):
            raise ConfigError(f"RoomBelief needs an agent with scores(observation), got {type(agent).__name__}")
        base = env.unwrapped
        for each in (agent, *(held_out or {}).values()):
            for what, env_labels in (("object_vocabulary", base.object_vocabulary), ("room_labels", base.room_labels)):
                agent_labels = getattr(each, what, None)
                if agent_labels is not None and tuple(agent_labels) != tuple(env_labels):
                    raise ConfigError(
                        f"RoomBelief's agent {getattr(each, 'name', type(each).__name__)!r} has another {what} than the "
                        f"env ({len(agent_labels)} labels, label space {getattr(each, 'label_space', '?')!r}, against "
                        f"{len(env_labels)}, {base.label_space!r}): build and fit it for this env's label space")
        self.held_out = dict(held_out or {})
        unknown = sorted(set(self.held_out) - {r.scene_id for r in env.unwrapped.records})
        if unknown:
            raise ConfigError(f"RoomBelief's held_out names scenes this env does not have: {unknown[:5]}")
        self.agent, self.objects_key, self.clip = agent, objects_key, float(clip)
        needs = tuple(getattr(agent, "needs", ()))
        self.view_keys = tuple(k for k in IMAGE_KEYS if k in needs)
        #: what else the agent reads of the episode so far (e.g. ``seen_distance``): part of the cache key
        self.seen_keys = tuple(k for k in needs if k not in IMAGE_KEYS and k != "objects")
        missing = [k for k in (*self.view_keys, *self.seen_keys) if k not in env.observation_space.spaces]
        if missing:
            raise ConfigError(f"RoomBelief's agent reads {missing}, which the env does not observe: add them to "
                              "its obs_keys")
        n_labels = len(env.unwrapped.room_labels)
        self.observation_space = spaces.Dict({**env.observation_space.spaces,
                                              "belief": spaces.Box(-self.clip, 0.0, (n_labels,), np.float32)})
        self._cache: OrderedDict[tuple, np.ndarray] = OrderedDict()   # least recently used first
        self._views: dict[bytes, dict] = {}   # the episode's distinct views (image agents only)
        #: each view's scores with what had been seen when they were computed (``_seen_key``): a step
        #: that shows nothing new scores only its own view, if new, not every view again
        self._view_scores: dict[bytes, np.ndarray] = {}
        self._seen_key: tuple | None = None

    def reset(self, **kwargs):
        self._views, self._view_scores, self._seen_key = {}, {}, None
        return super().reset(**kwargs)

    def observation(self, observation):
        seen = np.asarray(observation[self.objects_key])
        scene = self.env.unwrapped.record.scene_id if self.held_out else None
        agent = self.held_out.get(scene, self.agent)
        if self.view_keys:
            return {**observation, "belief": self._views_belief(agent, observation, seen)}
        key = (scene if scene in self.held_out else None, seen.tobytes(),
               *(np.asarray(observation[k]).tobytes() for k in self.seen_keys))
        if key in self._cache:
            self._cache.move_to_end(key)
        else:
            scores = agent.scores({**observation, "objects": seen})
            self._cache[key] = np.clip(np.asarray(scores, dtype=np.float32), -self.clip, 0.0)
            if len(self._cache) > self.CACHE_SIZE:
                self._cache.popitem(last=False)
        return {**observation, "belief": self._cache[key].copy()}

    def _views_belief(self, agent, observation, seen) -> np.ndarray:
        view = {k: np.asarray(observation[k]) for k in self.view_keys}
        digest = hashlib.sha1(b"".join(np.ascontiguousarray(view[k]).tobytes() for k in self.view_keys)).digest()
        self._views.setdefault(digest, view)   # a blocked step shows the same view: it counts once
        seen_so_far = {"objects": seen, **{k: observation[k] for k in self.seen_keys}}
        seen_key = (id(agent), *(np.asarray(v).tobytes() for v in seen_so_far.values()))
        if seen_key != self._seen_key:   # something new was seen: every view is read again with it
            self._view_scores, self._seen_key = {}, seen_key
        missing = [d for d in self._views if d not in self._view_scores]
        if missing:
            batch = [{**self._views[d], **seen_so_far} for d in missing]
            scores = agent.batch_scores(batch) if hasattr(agent, "batch_scores") else [agent.scores(o) for o in batch]
            self._view_scores.update(zip(missing, (np.asarray(s, dtype=np.float64) for s in scores)))
        total = np.sum([self._view_scores[d] for d in self._views], axis=0)
        total -= total.max()
        return np.clip(total - np.log(np.exp(total).sum()), -self.clip, 0.0).astype(np.float32)


class AnswerFromBelief(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """The active env's motions plus one ``answer`` action that answers the belief's argmax: a
    policy learns where to look and when to answer; the frozen classifier says what. Needs
    :class:`RoomBelief` inside. Actions: the env's motions (0 .. n_moves-1), then ``answer``."""

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.ActionWrapper.__init__(self, env)
        base = env.unwrapped
        if not hasattr(base, "n_moves") or "belief" not in env.observation_space.spaces:
            raise ConfigError("AnswerFromBelief wraps RoomClassifyActive-v0 inside RoomBelief")
        self.n_moves = base.n_moves
        self.action_space = spaces.Discrete(self.n_moves + 1)
        self._belief = None

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._belief = obs["belief"]
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        self._belief = obs["belief"]
        return obs, reward, terminated, truncated, info

    def action(self, action):
        action = int(np.asarray(action))
        if not 0 <= action <= self.n_moves:
            raise ConfigError(f"invalid action {action!r}: expected an integer in [0, {self.n_moves}]")
        return action if action < self.n_moves else self.n_moves + int(np.argmax(self._belief))


class PolicyFeatures(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """What a learned policy reads, as bounded float32 boxes SB3's MultiInputPolicy takes: ``belief``
    (probabilities over room labels), ``confidence`` (top probability, its margin over the second),
    ``seen`` (distinct labels seen so far / 10), ``steps`` (steps / max_steps), ``depth`` (median
    depth of 8 vertical strips of the view's middle third / 10 m, where the env observes depth),
    ``novelty`` (labels first seen at this step / 5, steps since a step last showed a new label /
    12: a memoryless policy's cue that looking on has stopped paying), ``motion`` (the last move
    one-hot - forward, left, right - and the net turn so far in full turns, left positive, in
    [-1, 1]: a memoryless policy's way to keep turning the way it started) and optionally ``rgb``
    downscaled to ``rgb_size`` pixels."""

    DEPTH_BINS = 8

    def __init__(self, env: gym.Env, rgb_size: int | None = None):
        gym.utils.RecordConstructorArgs.__init__(self, rgb_size=rgb_size)
        gym.ObservationWrapper.__init__(self, env)
        keys = env.observation_space.spaces
        if "belief" not in keys or "seen_objects" not in keys or "steps" not in keys:
            raise ConfigError(f"PolicyFeatures reads belief, seen_objects and steps; the env has {sorted(keys)}")
        if rgb_size is not None and "rgb" not in keys:
            raise ConfigError("PolicyFeatures(rgb_size=...) needs 'rgb' in the env's observations")
        self.max_steps = float(env.unwrapped.max_steps)
        self.rgb_size = rgb_size
        n_labels = keys["belief"].shape[0]
        space = {"belief": spaces.Box(0.0, 1.0, (n_labels,), np.float32),
                 "confidence": spaces.Box(0.0, 1.0, (2,), np.float32),
                 "seen": spaces.Box(0.0, 10.0, (1,), np.float32),
                 "steps": spaces.Box(0.0, 1.0, (1,), np.float32),
                 "novelty": spaces.Box(0.0, 1.0, (2,), np.float32),
                 "motion": spaces.Box(-1.0, 1.0, (4,), np.float32)}
        if "depth" in keys:
            space["depth"] = spaces.Box(0.0, 1.0, (self.DEPTH_BINS,), np.float32)
        if rgb_size is not None:
            space["rgb"] = spaces.Box(0, 255, (rgb_size, rgb_size, 3), np.uint8)
        self.observation_space = spaces.Dict(space)

        self.novelty = Novelty()
        self.motion = Motion(env.unwrapped.turn)

    def step(self, action):
        self.motion.moved(action)
        return super().step(action)

    def observation(self, observation):
        return policy_features(observation, self.max_steps, self.observation_space, self.novelty, self.motion)


class Novelty:
    """What the episode's last steps added: (labels first seen at this step / 5, steps since a
    step last showed a new label / 12), both capped at 1; it starts over where ``steps`` is 0."""

    def __init__(self):
        self.seen, self.since = 0, 0

    def update(self, observation: dict) -> np.ndarray:
        seen = int(np.count_nonzero(observation["seen_objects"]))
        if int(np.asarray(observation["steps"]).ravel()[0]) == 0:
            self.seen, self.since = seen, 0
            return np.zeros(2, np.float32)
        new = max(0, seen - self.seen)
        self.seen, self.since = seen, 0 if new else self.since + 1
        return np.array([min(1.0, new / 5), min(1.0, self.since / 12)], dtype=np.float32)


class Motion:
    """How the episode has moved so far: (last move one-hot - forward, turn left, turn right - and
    the net turn in full turns, left positive, clipped to [-1, 1]). ``moved(action)`` records each
    action (the active env's: 0 forward, 1 left, 2 right; others leave the heading alone); it starts
    over where ``steps`` is 0."""

    def __init__(self, turn: float):
        self.full_turn = 2 * math.pi / float(turn)   # turns in a full circle
        self.last, self.net = None, 0

    def moved(self, action) -> None:
        self.last = int(np.asarray(action).ravel()[0])
        self.net += {TURN_LEFT: 1, TURN_RIGHT: -1}.get(self.last, 0)

    def update(self, observation: dict) -> np.ndarray:
        if int(np.asarray(observation["steps"]).ravel()[0]) == 0:
            self.last, self.net = None, 0
        out = np.zeros(4, np.float32)
        if self.last in (FORWARD, TURN_LEFT, TURN_RIGHT):
            out[[FORWARD, TURN_LEFT, TURN_RIGHT].index(self.last)] = 1.0
        out[3] = np.clip(self.net / self.full_turn, -1.0, 1.0)
        return out


#: how :class:`MirrorFrame` frames an episode for a policy: "random" - half the episodes, drawn at
#: random, are seen in a mirror (training augmentation); "deeper-left" - an episode is seen in a mirror
#: when its first view's right half is deeper, so that the policy's "turn left" turns toward the deeper
#: half of the room
MIRROR_MODES = ("random", "deeper-left")


class MirrorFrame:
    """An episode of :func:`policy_features` seen in a mirror, or not: mirrored, the depth strips and
    the view are reversed left to right, ``motion``'s left and right swap and its net turn changes
    sign, and the policy's turn actions swap (its left is the room's right). Belief, confidence,
    seen-object count, steps and novelty do not change under a mirror; a mirrored room is a room
    just as plausible. ``start(features, rng)`` decides it for a new episode (``mode``: see
    :data:`MIRROR_MODES`)."""

    def __init__(self, mode: str):
        if mode not in MIRROR_MODES:
            raise ConfigError(f"mirror mode must be one of {', '.join(MIRROR_MODES)}, got {mode!r}")
        self.mode, self.mirrored = mode, False

    def start(self, features: dict, rng: np.random.Generator | None = None) -> bool:
        if self.mode == "random":
            if rng is None:
                raise ConfigError("MirrorFrame('random') draws from a random generator: pass rng")
            self.mirrored = bool(rng.integers(2))
        else:
            if "depth" not in features:
                raise ConfigError("MirrorFrame('deeper-left') compares the view's depth strips: the policy must read depth")
            self.mirrored = deeper_on_right(features["depth"])
        return self.mirrored

    def features(self, features: dict) -> dict:
        if not self.mirrored:
            return features
        features = dict(features)
        if "depth" in features:
            features["depth"] = features["depth"][::-1].copy()
        if "rgb" in features:
            features["rgb"] = features["rgb"][:, ::-1].copy()
        if "motion" in features:
            forward, left, right, net = features["motion"]
            features["motion"] = np.array([forward, right, left, -net], dtype=np.float32)
        return features

    def action(self, action: int) -> int:
        """The policy's action as the env's (turns swap when mirrored)."""
        action = int(np.asarray(action))
        if self.mirrored and action in (TURN_LEFT, TURN_RIGHT):
            return TURN_LEFT + TURN_RIGHT - action
        return action


def deeper_on_right(strips) -> bool:
    """Whether a view's right half of depth strips is deeper on average than its left half."""
    strips = np.asarray(strips)
    return bool(strips[len(strips) // 2:].mean() > strips[:len(strips) // 2].mean())


def depth_strips(depth, bins: int | None = None) -> np.ndarray:
    """How far the camera sees across the view: the median depth of the middle third of the image
    rows in each of ``bins`` (:attr:`PolicyFeatures.DEPTH_BINS`) columns, in tens of metres, in [0, 1]."""
    depth = np.asarray(depth)
    band = depth[depth.shape[0] // 3: 2 * depth.shape[0] // 3]
    strips = np.array_split(band, bins or PolicyFeatures.DEPTH_BINS, axis=1)
    return np.clip([np.median(s) / 10.0 for s in strips], 0.0, 1.0).astype(np.float32)


def policy_features(observation: dict, max_steps: float, space: spaces.Dict, novelty: Novelty | None = None,
                    motion: Motion | None = None) -> dict:
    """:class:`PolicyFeatures`' transform, usable outside the wrapper (a loaded policy acting, with
    its own :class:`Novelty` and :class:`Motion` when the model reads ``novelty`` / ``motion``)."""
    belief = np.exp(np.asarray(observation["belief"], dtype=np.float64))
    belief = (belief / belief.sum()).astype(np.float32)
    top = np.sort(belief)[::-1]
    out = {"belief": belief, "confidence": np.array([top[0], top[0] - top[1]], dtype=np.float32),
           "seen": np.array([min(10.0, np.count_nonzero(observation["seen_objects"]) / 10)], dtype=np.float32),
           "steps": np.array([min(1.0, float(np.asarray(observation["steps"]).ravel()[0]) / max_steps)], dtype=np.float32)}
    if "novelty" in space.spaces:
        if novelty is None:
            raise ConfigError("policy_features needs a Novelty tracker for a space with 'novelty'")
        out["novelty"] = novelty.update(observation)
    if "motion" in space.spaces:
        if motion is None:
            raise ConfigError("policy_features needs a Motion tracker for a space with 'motion'")
        out["motion"] = motion.update(observation)
    if "depth" in space.spaces:
        out["depth"] = depth_strips(observation["depth"])
    if "rgb" in space.spaces:
        size = max(space["rgb"].shape)   # square; a trained SB3 model's space is channels first (3, N, N)
        from PIL import Image

        out["rgb"] = np.asarray(Image.fromarray(observation["rgb"]).resize((size, size), Image.BILINEAR))
    return out


MAX_MAP_CELLS = 4096   # cells a side of a TopDownMap: 16 MB


class TopDownMap(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Adds ``map``: a top-down occupancy map of what the camera has shown this episode, in the
    episode's start frame, built as a mapping policy builds one from a depth camera and odometry
    (the active env's ``depth``, ``gps`` and ``compass``; the head's pitch is the agent's own). Each
    depth pixel is a 3-D point; a point less than ``floor_band`` metres above the start's floor
    marks its cell free, one from there up to ``max_height`` marks it occupied (occupied stays), and
    higher ones (the ceiling) are left out.

    ``map[row, col]`` (uint8: 0 unknown, 1 free, 2 occupied) covers ``size_m`` x ``size_m`` metres
    in cells of ``cell_m``, the start at the centre, drawn as a plan: columns run along the start's
    forward axis, rows from its left (row 0) to its right, so the start faces right in the image."""

    UNKNOWN, FREE, OCCUPIED = 0, 1, 2

    def __init__(self, env: gym.Env, size_m: float = 12.0, cell_m: float = 0.1, floor_band: float = 0.1,
                 max_height: float = 2.0):
        gym.utils.RecordConstructorArgs.__init__(self, size_m=size_m, cell_m=cell_m, floor_band=floor_band,
                                                 max_height=max_height)
        gym.ObservationWrapper.__init__(self, env)
        missing = [k for k in ("depth", "gps", "compass") if k not in env.observation_space.spaces]
        if missing:
            raise ConfigError(f"TopDownMap reads depth and odometry: add {missing} to the active env's obs_keys")
        size_m = options.number("size_m", size_m, 0.1, 1000.0)
        self.cell_m = options.number("cell_m", cell_m, 0.01, 10.0)
        self.floor_band = options.number("floor_band", floor_band, 0.001, 10.0)
        self.max_height = options.number("max_height", max_height, self.floor_band, 100.0)
        self.n_cells = int(round(size_m / self.cell_m))
        if not 2 <= self.n_cells <= MAX_MAP_CELLS:
            raise ConfigError(f"TopDownMap's size_m / cell_m must give 2 to {MAX_MAP_CELLS} cells a side, got "
                              f"{size_m:g} / {self.cell_m:g} = {self.n_cells}")
        self.observation_space = spaces.Dict({**env.observation_space.spaces, "map": spaces.Box(
            0, self.OCCUPIED, (self.n_cells, self.n_cells), np.uint8)})
        self.map = np.zeros((self.n_cells, self.n_cells), np.uint8)

    def reset(self, **kwargs):
        self.map = np.zeros((self.n_cells, self.n_cells), np.uint8)
        return super().reset(**kwargs)

    def points(self, observation) -> np.ndarray:
        """The view's depth pixels as points in the start frame (forward, left, up from the floor)."""
        base = self.env.unwrapped
        depth = np.asarray(observation["depth"])
        forward, left = (float(v) for v in observation["gps"])
        camera = Camera((forward, left, base.camera_height), float(observation["compass"][0]), base.pitch,
                        base.hfov_deg, depth.shape[1], depth.shape[0])
        offsets = camera.depth_offsets(depth, depth > 0)
        return np.column_stack([position + offset for position, offset in zip(camera.position, offsets)]
                               ).astype(np.float32)

    def cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rows, cols, inside) of points' cells."""
        cols = np.floor(points[:, 0] / self.cell_m).astype(np.int64) + self.n_cells // 2
        rows = self.n_cells // 2 - 1 - np.floor(points[:, 1] / self.cell_m).astype(np.int64)
        inside = (rows >= 0) & (rows < self.n_cells) & (cols >= 0) & (cols < self.n_cells)
        return rows, cols, inside

    def observation(self, observation):
        points = self.points(observation)
        rows, cols, inside = self.cells(points)
        height = points[:, 2]
        free = inside & (height < self.floor_band)
        occupied = inside & (height >= self.floor_band) & (height <= self.max_height)
        seen_free = np.zeros_like(self.map, bool)
        seen_free[rows[free], cols[free]] = True
        self.map[seen_free & (self.map == self.UNKNOWN)] = self.FREE
        self.map[rows[occupied], cols[occupied]] = self.OCCUPIED
        return {**observation, "map": self.map.copy()}
