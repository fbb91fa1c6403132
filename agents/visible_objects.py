"""Per view, the objects actually visible in the image - from the ``visible_objects``
observation (labels of objects covering enough pixels of the semantic view) - fed to a language
agent trained on whole rooms (any language agent by option). The default, subset-logreg, also
learns from the training rooms' 1-3-object subsets, which is what a single view shows: on the
built-in test split it reaches 64.0% room-wise against 20.0% for plain logreg (which falls to the
majority label on small object sets). The
perception-perfect bound of a detector pipeline: what the camera shows, perfectly recognised."""

from __future__ import annotations

import numpy as np

from agents import agent_class, make_agent
from agents.base import Agent
from roomenv.errors import ConfigError


class VisibleObjectsAgent(Agent):
    name = "visible-objects"
    needs = ("visible_objects",)
    trainable = True
    trains_on = "rooms"

    def __init__(self, room_labels, object_vocabulary, label_space: str = "nyuClass", seed: int = 0,
                 agent: str = "subset-logreg", agent_options: dict | None = None):
        super().__init__(room_labels, object_vocabulary, label_space, seed)
        inner = agent_class(agent)
        if set(inner.needs) - {"objects", "object_labels", "object_mask"} or agent == "visible-objects":
            raise ConfigError(f"visible-objects needs a language agent that reads object labels, got {agent!r} "
                              f"(it reads {list(inner.needs)})")
        if agent_options is not None and not isinstance(agent_options, dict):
            raise ConfigError(f"visible-objects agent_options must be a JSON object of {agent}'s options, got "
                              f"{agent_options!r}")
        self.inner = make_agent(agent, room_labels, object_vocabulary, label_space, seed=seed, **(agent_options or {}))

    def fit(self, examples):
        self.inner.fit(examples)
        return self

    def reset(self):
        self.inner.reset()

    def scores(self, obs) -> np.ndarray:
        if "visible_objects" not in obs:
            raise ConfigError(f"agent {self.name!r} reads 'visible_objects' (the labels a rendered view shows), but "
                              f"the observation has only {sorted(obs)}: add 'visible_objects' to the env's obs_keys")
        return self.inner.scores({"objects": np.asarray(obs["visible_objects"])})
