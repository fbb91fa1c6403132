"""The paper's statistical baseline: p(r | O) proportional to the product of p(r | o) over the
room's objects (all of them, or the k most informative), with Laplace-smoothed co-occurrence."""

from __future__ import annotations

import numpy as np

from agents.base import Agent, log_softmax
from agents.informativeness import cooccurrence
from roomenv.errors import ConfigError


class StatisticalAgent(Agent):
    name = "statistical"
    trainable = True

    def __init__(self, *args, k: int | None = None, alpha: float = 1.0, **kwargs):
        super().__init__(*args, **kwargs)
        if k is not None and (isinstance(k, bool) or not isinstance(k, int) or k < 1):
            raise ConfigError(f"statistical: k must be a positive integer or None (all objects), got {k!r}")
        if not (isinstance(alpha, (int, float)) and alpha > 0):
            raise ConfigError(f"statistical: alpha (Laplace smoothing) must be positive, got {alpha!r}")
        self.k, self.alpha = k, alpha

    def fit(self, examples):
        pairs = [(self.object_names(obs), label) for obs, label in examples]
        self.p = cooccurrence(pairs, self.object_vocabulary, len(self.room_labels), self.alpha)
        self.informativeness = self.informativeness_from(examples)
        self._index = {label: i for i, label in enumerate(self.object_vocabulary)}
        return self

    def scores(self, obs):
        names = self.fitted("informativeness").select(self.object_names(obs), self.k)
        if not names:
            return np.full(len(self.room_labels), -np.log(len(self.room_labels)))
        return log_softmax(np.log(self.p[[self._index[n] for n in names]]).sum(axis=0))
