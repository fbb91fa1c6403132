"""Stable-Baselines3's view of the room envs: flat Dicts of bounded Boxes and images."""

from __future__ import annotations


import gymnasium as gym
import numpy as np
from gymnasium import spaces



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
