"""What a learned policy reads and how it acts on the active env: the answer action
(:class:`AnswerFromBelief`), the features (:class:`PolicyFeatures`, :func:`policy_features`: belief,
confidence, seen count, steps, novelty, motion, depth strips) and the mirror frame."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from PIL import Image
from gymnasium import spaces

from roomenv.envs.active import FORWARD, TURN_LEFT, TURN_RIGHT
from roomenv.errors import ConfigError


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
        out["rgb"] = np.asarray(Image.fromarray(observation["rgb"]).resize((size, size), Image.BILINEAR))
    return out
