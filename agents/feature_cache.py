"""Per-image features remembered by the image's bytes: an image agent scores the same view again
and again (a belief rescores an episode's views at every step; a fused agent's experts read the
same view), and the features are what costs."""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np


class FeatureCache:
    """A dict from :meth:`key` (the settings that computed a feature, the image's shape, dtype and
    sha1) to its feature array, holding at most ``limit`` entries: past that the oldest goes."""

    def __init__(self, limit: int):
        self.limit = int(limit)
        self._rows: OrderedDict[tuple, np.ndarray] = OrderedDict()

    @staticmethod
    def key(image, *settings) -> tuple:
        image = np.ascontiguousarray(image)
        return (*settings, image.shape, image.dtype.str, hashlib.sha1(image.tobytes()).digest())

    def __contains__(self, key: tuple) -> bool:
        return key in self._rows

    def __getitem__(self, key: tuple) -> np.ndarray:
        return self._rows[key]

    def __setitem__(self, key: tuple, row: np.ndarray) -> None:
        self._rows[key] = row
        if len(self._rows) > self.limit:
            self._rows.popitem(last=False)

    def __len__(self) -> int:
        return len(self._rows)

    def clear(self) -> None:
        self._rows.clear()
