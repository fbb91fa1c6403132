"""Wrappers: make the room environments usable by Stable-Baselines3 and by text-based agents."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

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


class RoomBelief(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Adds ``belief``: a frozen classifier's log-probabilities over the room labels for what has been
    seen so far. ``agent`` is any object with ``scores(observation)`` (an agent of ``agents/``, fitted);
    it reads the observation with ``objects`` set to ``obs[objects_key]`` (default ``seen_objects``,
    so the belief changes only when the camera shows something new). Log-probabilities are clipped
    to [-clip, 0] so the space is bounded (SB3 accepts it)."""

    def __init__(self, env: gym.Env, agent, objects_key: str = "seen_objects", clip: float = 30.0):
        gym.utils.RecordConstructorArgs.__init__(self, agent=agent, objects_key=objects_key, clip=clip)
        gym.ObservationWrapper.__init__(self, env)
        if objects_key not in env.observation_space.spaces:
            raise ConfigError(f"RoomBelief reads {objects_key!r}, which the env does not observe "
                              f"(it has {sorted(env.observation_space.spaces)})")
        if not callable(getattr(agent, "scores", None)):
            raise ConfigError(f"RoomBelief needs an agent with scores(observation), got {type(agent).__name__}")
        self.agent, self.objects_key, self.clip = agent, objects_key, float(clip)
        n_labels = len(env.unwrapped.room_labels)
        self.observation_space = spaces.Dict({**env.observation_space.spaces,
                                              "belief": spaces.Box(-self.clip, 0.0, (n_labels,), np.float32)})
        self._cache: dict[bytes, np.ndarray] = {}

    def observation(self, observation):
        seen = np.asarray(observation[self.objects_key])
        key = seen.tobytes()
        if key not in self._cache:
            scores = self.agent.scores({**observation, "objects": seen})
            self._cache[key] = np.clip(np.asarray(scores, dtype=np.float32), -self.clip, 0.0)
        return {**observation, "belief": self._cache[key].copy()}
