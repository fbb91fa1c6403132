"""Images and object labels together (the role of the paper's fine-tuned BLIP VQA with object
labels, its best vision result): a view's EfficientNet-Lite0 features next to the room's
multi-hot object labels, one standardised logistic regression over both, trained on the
training views. Room-wise, the view scores are summed as for every agent."""

from __future__ import annotations

import numpy as np

from agents.cnn import CNNAgent
from agents.image_features import FEATURES
from roomenv import options
from roomenv.errors import ConfigError


class FusedAgent(CNNAgent):
    name = "fused"
    needs = ("rgb", "objects")

    def __init__(self, *args, object_weight: float = 1.0, C: float = 0.1, **kwargs):
        super().__init__(*args, C=C, **kwargs)
        if self.paper:
            raise ConfigError("fused has no paper schedule (the paper fine-tunes BLIP; use blip-vqa for that)")
        self.object_weight = options.number("object_weight", object_weight, 0.0)

    n_dense = FEATURES   # image features are standardised; the object labels stay 0 / weight

    def inputs(self, observations) -> np.ndarray:
        images = super().inputs(observations)
        objects = np.stack([self.multi_hot(obs) for obs in observations]) * self.object_weight
        return np.concatenate([images, objects], axis=1)
