"""A colour-histogram baseline: per view, a joint 4x4x4 RGB histogram and 16-bin per-channel
histograms (fractions of the pixels), then a standardised logistic regression. It measures how
much the rendering itself (floor, wall and furniture colours) gives the room away."""

from __future__ import annotations

import numpy as np

from agents.view_classifier import ViewClassifierAgent


def colour_histogram(rgb: np.ndarray) -> np.ndarray:
    pixels = np.asarray(rgb, dtype=np.uint8).reshape(-1, 3)
    coarse = (pixels // 64).astype(np.int64)
    joint = np.bincount(coarse[:, 0] * 16 + coarse[:, 1] * 4 + coarse[:, 2], minlength=64)
    channels = [np.bincount(pixels[:, c] // 16, minlength=16) for c in range(3)]
    return np.concatenate([joint, *channels]).astype(np.float32) / len(pixels)


class ColorHistogramAgent(ViewClassifierAgent):
    name = "color-histogram"

    def inputs(self, observations) -> np.ndarray:
        return np.stack([colour_histogram(image) for image in self.images(observations, "rgb")])
