"""An ensemble of trained agents: the weighted mean of their log-probabilities over room labels.

The default members are the multi-hot logistic regression and the paper's embedding MLP: one
learns which exact labels go with a room, the other what their names mean, so together they
also handle labels the training rooms never showed.
"""

from __future__ import annotations

import numpy as np

from agents import _is_number, make_agent
from agents.base import Agent, log_softmax
from roomenv.envs.base import VIEW_KEYS
from roomenv.errors import ConfigError

DEFAULT_MEMBERS = ("logreg", "embedding-mlp")


class EnsembleAgent(Agent):
    name = "ensemble"
    trainable = True

    def __init__(self, room_labels, object_vocabulary, label_space: str = "nyuClass", seed: int = 0,
                 members=DEFAULT_MEMBERS, weights=None, member_options: dict | None = None):
        super().__init__(room_labels, object_vocabulary, label_space, seed)
        members = tuple(members)
        if weights is not None and not (isinstance(weights, (list, tuple))
                                        and all(_is_number(w) for w in weights)):
            raise ConfigError(f"ensemble weights must be a list of numbers, one per member, got {weights!r}")
        if weights is not None and not np.isfinite(weights).all():   # NaN passes "> 0" and spoils every score
            raise ConfigError(f"ensemble weights must be finite, got {weights!r}")
        if member_options is not None and not (isinstance(member_options, dict)
                                               and all(isinstance(o, dict) for o in member_options.values())):
            raise ConfigError("ensemble member_options must map member names to their options, e.g. "
                              f'{{"logreg": {{"C": 0.3}}}}, got {member_options!r}')
        weights = tuple(float(w) for w in (weights or [1.0] * len(members)))
        if not members or len(weights) != len(members) or "ensemble" in members or min(weights) <= 0:
            raise ConfigError(f"ensemble needs member agents (not itself) and one positive weight each, got "
                             f"members={list(members)} weights={list(weights)}")
        options = member_options or {}
        self.members = [make_agent(m, room_labels, object_vocabulary, label_space, seed=seed, **options.get(m, {}))
                        for m in members]
        per_view = [m.name for m in self.members if set(m.needs) & set(VIEW_KEYS)]
        if per_view:   # bench would hand them one example per room, not their views
            raise ConfigError(f"ensemble combines agents that read a room's objects; {per_view} read rendered views "
                              "(run them as their own agents; fused combines images and objects)")
        self.weights = np.array(weights) / sum(weights)
        self.needs = tuple(sorted({key for m in self.members for key in m.needs}))

    def fit(self, examples):
        for member in self.members:
            if member.trainable:
                member.fit(examples)
        return self

    def reset(self):
        for member in self.members:
            member.reset()

    def scores(self, obs):
        return log_softmax(sum(w * m.scores(obs) for w, m in zip(self.weights, self.members)))
