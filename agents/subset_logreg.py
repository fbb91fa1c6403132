"""Logistic regression that also knows small rooms: a second model for rooms with few objects.

A multi-hot logistic regression trained on whole rooms is poor on rooms with one to three objects
(Matterport3D's test rooms include such rooms; the shared train/val lists hold only rooms with at
least four): on val rooms cut to 1-3 random objects it scores near the majority label. This agent
trains the usual model on whole rooms and a second one on the training rooms' object subsets of
1..``max_small`` objects (every subset, or ``subsets_per_size`` of them drawn with the agent's seed,
each room weighted equally), the multi-hot analogue of the paper's bootstrapping. A room with at
most ``max_small`` objects is scored by the second model, any other by the first.
"""

from __future__ import annotations

import itertools

import numpy as np

from agents.baselines import LogRegAgent, class_log_probs
from roomenv.errors import ConfigError


class SubsetLogRegAgent(LogRegAgent):
    name = "subset-logreg"

    def __init__(self, *args, small_C: float = 10.0, max_small: int = 3, subsets_per_size: int = 60, **kwargs):
        super().__init__(*args, **kwargs)
        if max_small < 1:
            raise ConfigError(f"max_small must be at least 1, got {max_small}")
        if subsets_per_size < 1:
            raise ConfigError(f"subsets_per_size must be at least 1, got {subsets_per_size}")
        self.small_C, self.max_small, self.subsets_per_size = small_C, max_small, subsets_per_size

    def fit(self, examples):
        from sklearn.linear_model import LogisticRegression

        x, y = self.arrays(examples)
        self.fit_arrays(x, y)   # the whole-room model
        xs, ys, weights = self.small_rooms(x, y)
        self.small_model = LogisticRegression(C=self.small_C, max_iter=3000, random_state=self.seed)
        self.small_model.fit(xs, ys, sample_weight=weights)
        return self

    def small_rooms(self, x: np.ndarray, y: np.ndarray):
        """Multi-hot rows of each room's 1..max_small-object subsets, labels and weights (each
        room's weights sum to 1; a room already that small counts as itself)."""
        rng = np.random.default_rng(self.seed)
        rows, labels, weights = [], [], []
        for hot, label in zip(x, y):
            present = np.flatnonzero(hot)
            subsets = []
            for size in range(1, min(self.max_small, len(present)) + 1):
                combos = list(itertools.combinations(present, size))
                if len(combos) > self.subsets_per_size:
                    combos = [combos[i] for i in rng.choice(len(combos), self.subsets_per_size, replace=False)]
                subsets.append(combos)
            for combos in subsets:
                for combo in combos:
                    row = np.zeros_like(hot)
                    row[list(combo)] = 1
                    rows.append(row)
                    labels.append(label)
                    weights.append(1.0 / (len(combos) * len(subsets)))
        return np.stack(rows), np.array(labels), np.array(weights)

    def scores(self, obs):
        hot = self.multi_hot(obs)
        model = self.fitted("small_model") if 0 < hot.sum() <= self.max_small else self.fitted("model")
        return class_log_probs(model, hot, len(self.room_labels))
