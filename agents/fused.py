"""Images and object labels together (the role of the paper's fine-tuned BLIP VQA with object
labels, its best vision result), as a product of two experts: the logistic regression on the
room's multi-hot object labels (trained on the training rooms) and the CNN linear probe on each
view (trained on the training views). A view scores

    log p(r | objects) + image_weight * (log p(r | view) - log p(r)),

the Bayes combination of two conditionally independent experts, normalised; room-wise the view
scores are summed as for every agent. The image expert is regularised harder than cnn's own probe (C = 0.01)
and weighted 0.3: chosen on the built-in val split with the default per-room lighting (fused
room-wise at C = 0.01 / 0.1 / 0.5: 71.4 / 68.8 / 67.5% with weight 0.3, 68.8 / 67.5 / 62.3% with
weight 1; the objects alone 72.7%), never on test."""

from __future__ import annotations

import numpy as np

from agents.base import log_softmax
from agents.baselines import batch_log_probs
from agents.cnn import CNNAgent
from roomenv import options
from roomenv.errors import ConfigError


class FusedAgent(CNNAgent):
    name = "fused"
    needs = ("rgb", "objects")

    def __init__(self, *args, image_weight: float = 0.3, object_C: float = 1.0, C: float = 0.01, **kwargs):
        super().__init__(*args, C=C, **kwargs)
        if self.paper:
            raise ConfigError("fused has no paper schedule (the paper fine-tunes BLIP; use blip-vqa for that)")
        self.image_weight = options.number("image_weight", image_weight, 0.0)
        self.object_C = options.number("object_C", object_C, 1e-6)
        self.objects_model = None

    def fit(self, examples):
        from sklearn.linear_model import LogisticRegression

        rooms, last = [], [None]

        def keep_room(obs, label):   # a room's views come together: one object example per room
            hot = self.multi_hot(obs)
            if (label, hot.tobytes()) != last[0]:
                rooms.append((hot, label))
                last[0] = (label, hot.tobytes())

        self.fit_head(*self.training_arrays(examples, each=keep_room))   # the image expert, on every view
        x, y = np.stack([r for r, _ in rooms]), np.array([label for _, label in rooms])
        self.objects_model = LogisticRegression(C=self.object_C, max_iter=2000, random_state=self.seed).fit(x, y)
        return self

    def batch_scores(self, observations) -> np.ndarray:
        image = super().batch_scores(observations)
        objects = batch_log_probs(self.objects_model, np.stack([self.multi_hot(o) for o in observations]),
                                  len(self.room_labels))
        return np.stack([log_softmax(row) for row in objects + self.image_weight * (image - self.log_prior)])
