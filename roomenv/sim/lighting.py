"""Per-room lighting: every room of a scene has its own exposure and white balance, so colours
alone do not give a room away (a bathroom's white tiles and fixtures look warm, cool, bright or
dim from one room to the next), as in real homes with different lights.

The gain of a room is a brightness factor in [1 - s, 1 + s] times a per-channel factor in
[1 - s/2, 1 + s/2], drawn from the scene id and room id (the same room always has the same light,
in every process), and multiplies the rendered RGB. ``s = 0`` leaves the images as rendered.
"""

from __future__ import annotations

import zlib

import numpy as np


def room_light_gain(scene_id: str, room_id: int, strength: float) -> np.ndarray:
    """(3,) RGB gain of a room's light."""
    if strength == 0:
        return np.ones(3)
    rng = np.random.default_rng([zlib.crc32(f"{scene_id}/{room_id}".encode()), 17])
    return rng.uniform(1 - strength, 1 + strength) * rng.uniform(1 - strength / 2, 1 + strength / 2, 3)


def apply_light(rgb: np.ndarray, gain: np.ndarray) -> np.ndarray:
    if np.all(gain == 1):
        return rgb
    return np.clip(rgb.astype(np.float32) * gain.astype(np.float32), 0, 255).astype(np.uint8)
