"""What a depth view says about the room's size and shape: per view, a 42-number descriptor of the
depth image, then a standardised logistic regression (``depth-geometry``, an image-only agent).

Room sizes differ by room type (a hallway is long and narrow, a closet or bathroom small, a
living room or garage large), and an RGB-D camera measures them; colours and textures do not. The
descriptor reads the depth image on a fixed 56 x 56 grid of pixels (the same numbers at any
resolution), turns each pixel into a point in the camera frame (pinhole, ``hfov_deg``, pitch 0 as
in ``RoomClassify-v0``) and keeps:

* a 12-bin histogram of log depth over the whole view (0.1 to 12 m);
* for the points within ``band`` metres of the camera's height (walls and tall furniture, not floor
  or ceiling): a 12-bin histogram of their log horizontal distance, its 5/25/50/75/95/100th
  percentiles, and the 2nd and 98th percentiles of their sideways offset and the width between them;
* the median depth of 8 vertical strips of the image's middle rows (the room's profile);
* the fraction of pixels that hit something.

Its C (0.03) was checked by 4-fold cross-validation over the built-in train houses and on the val
split, never on test: room-wise 45-47% (cross-validation) and 49.4% (val) for any C from 0.01 to
0.3 (docs/results.md).
"""

from __future__ import annotations

import numpy as np

from agents.feature_cache import FeatureCache
from agents.view_classifier import ViewClassifierAgent
from roomenv import options
from roomenv.errors import ConfigError

GRID = 56
N_FEATURES = 42
_CACHE = FeatureCache(limit=4096)   # descriptors (x 42 float32: under 1 MB)
_LOG_BINS = dict(bins=12, range=(np.log(0.1), np.log(12.0)))


def depth_geometry(depth: np.ndarray, hfov_deg: float = 90.0, band: float = 0.4) -> np.ndarray:
    """The descriptor above for one (H, W) depth image in metres (0: nothing hit)."""
    z = np.asarray(depth, dtype=np.float32)
    if z.ndim != 2 or min(z.shape) < 1:
        raise ConfigError(f"depth-geometry needs an (H, W) depth image, got shape {z.shape}")
    h, w = z.shape
    z = z[np.ix_(((np.arange(GRID) + 0.5) * h / GRID).astype(int), ((np.arange(GRID) + 0.5) * w / GRID).astype(int))]
    tan = np.tan(np.radians(hfov_deg) / 2)
    grid = (np.arange(GRID) + 0.5) / GRID                   # where the sampled pixels lie, 0..1
    right = (2 * grid - 1) * tan                            # x / z of each column's ray
    up = (1 - 2 * grid) * tan * h / w                       # y / z of each row's ray
    hit = z > 0
    in_band = hit & (np.abs(z * up[:, None]) < band)
    horizontal = (z * np.sqrt(1 + right[None, :] ** 2))[in_band]
    sideways = (z * right[None, :])[in_band]
    if not horizontal.size:
        horizontal = sideways = np.zeros(1, np.float32)
    depths = z[hit] if hit.any() else np.zeros(1, np.float32)
    middle = z[GRID // 2 - 2: GRID // 2 + 2]
    left_edge, right_edge = np.percentile(sideways, [2, 98])
    return np.concatenate([
        np.histogram(np.log(np.clip(depths, 0.1, 11.99)), **_LOG_BINS)[0] / depths.size,
        np.histogram(np.log(np.clip(horizontal, 0.1, 11.99)), **_LOG_BINS)[0] / horizontal.size,
        np.percentile(horizontal, [5, 25, 50, 75, 95, 100]),
        [np.median(strip) for strip in np.array_split(middle, 8, axis=1)],
        [left_edge, right_edge, right_edge - left_edge, hit.mean()],
    ]).astype(np.float32)


class DepthGeometryAgent(ViewClassifierAgent):
    name = "depth-geometry"
    needs = ("depth",)

    def __init__(self, *args, C: float = 0.03, hfov_deg: float = 90.0, **kwargs):
        super().__init__(*args, C=C, **kwargs)
        self.hfov_deg = options.number("hfov_deg", hfov_deg, 1.0, 179.0)

    def inputs(self, observations) -> np.ndarray:
        return np.stack([self._descriptor(depth) for depth in self.images(observations, "depth")])

    def _descriptor(self, depth) -> np.ndarray:
        """:func:`depth_geometry`, remembered by the image's bytes (a belief rescores an episode's
        views at every step; ``roomenv bench`` scores each view once)."""
        key = _CACHE.key(depth, self.hfov_deg)
        if key not in _CACHE:
            _CACHE[key] = depth_geometry(depth, self.hfov_deg)
        return _CACHE[key]
