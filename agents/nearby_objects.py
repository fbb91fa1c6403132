"""``logreg-nearby``: a logistic regression on what has been seen and how near it was.

A turn in place from a room's middle also sees through its doors: about two labels per episode
come from other rooms (docs/results.md), and an objects-only belief cannot tell a bed two metres
away from one seen far off through a doorway. This agent reads ``seen_distance`` (the active
env's per-label nearest distance so far, what a detector with a depth camera reports) besides the
multi-hot ``objects``, as one more feature per label: its nearness ``max(0, 1 - d / range_m)``, 1 at
the camera, 0 from ``range_m`` metres on (3 m, chosen on the val rooms: 3 / 4 / 6 m gave rotate's
accuracy after t = 0..11 turns, averaged, 59.6 / 59.3 / 58.1%, the objects-only belief 53.9%; C
= 0.1 as the objects-only belief's, against 59.0% for C = 0.03). It is trained on partial views
(``roomenv policy ... --belief logreg-nearby``): whole rooms have no distances.
"""

from __future__ import annotations

import numpy as np

from agents.baselines import LogRegAgent
from roomenv import options
from roomenv.errors import ConfigError


class NearbyObjectsAgent(LogRegAgent):
    name = "logreg-nearby"
    needs = ("objects", "seen_distance")

    def __init__(self, *args, C: float = 0.1, range_m: float = 3.0, **kwargs):
        super().__init__(*args, C=C, **kwargs)
        self.range_m = options.number("range_m", range_m, 0.1, 100.0)

    def seen_array(self, obs: dict, key: str, what: str, one: str) -> np.ndarray:
        """``obs[key]`` (``what`` it holds: ``one`` number per object label) as floats; a missing key or a
        wrong shape is refused by name."""
        if key not in obs:
            raise ConfigError(f"agent {self.name!r} reads {key!r} ({what}), but the observation has only "
                              f"{sorted(obs)}: use RoomClassifyActive-v0 with {key!r} in its obs_keys")
        value = np.asarray(obs[key], dtype=np.float32)
        if value.shape != (len(self.object_vocabulary),):
            raise ConfigError(f"agent {self.name!r}: {key!r} has shape {value.shape}, expected "
                              f"({len(self.object_vocabulary)},), one {one} per object label")
        return value

    def features(self, obs: dict) -> np.ndarray:
        """The multi-hot objects, then each label's nearness in [0, 1]."""
        distance = self.seen_array(obs, "seen_distance", "how near each label has been seen", "distance")
        hot = self.multi_hot(obs)
        nearness = np.clip(1.0 - distance / self.range_m, 0.0, 1.0) * (hot > 0)
        return np.concatenate([hot, nearness]).astype(np.float32)
