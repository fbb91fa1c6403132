"""Zero-shot room labelling by sentence-embedding similarity, and an ensemble with the LM scorer.

``zero-shot-embedding``: cosine similarity between "This room contains o1, o2, and o3." and
"This room is a(n) r." for every label r (default embedder all-MiniLM-L6-v2), scaled by
``temperature`` into log-probabilities. ``zero-shot-ensemble`` adds these log-probabilities to the
causal-LM sentence scores of ``zero-shot-lm``. Neither is ever trained on rooms; like the paper's GT
variant, the objects are the k lowest-entropy ones by co-occurrence on training rooms.
"""

from __future__ import annotations

import numpy as np

from agents import language
from agents.base import Agent, log_softmax
from agents.embedding_mlp import EmbeddingCache
from agents.zero_shot_lm import ZeroShotLMAgent

QUERY = "This room contains {objects}."
LABEL = "This room is {label}."


class ZeroShotEmbeddingAgent(Agent):
    name = "zero-shot-embedding"
    trainable = True   # only to choose informative objects (no training on room labels)
    transient = ("_cache",)

    def __init__(self, *args, model: str | None = None, k: int = 3, temperature: float = 0.05, **kwargs):
        super().__init__(*args, **kwargs)
        self.model_name, self.k, self.temperature = model, k, temperature
        self._cache = None

    def _embed(self, sentences):
        if self._cache is None:
            self._cache = EmbeddingCache(self.model_name)
        return self._cache.embed(sentences)

    def fit(self, examples):
        self.informativeness = self.informativeness_from(examples)
        return self

    def scores(self, obs):
        if not hasattr(self, "informativeness"):
            raise RuntimeError(f"{self.name} needs fit(training examples) to choose informative objects")
        if not hasattr(self, "_labels"):
            self._labels = self._embed([LABEL.format(label=language.article(r)) for r in self.room_labels])
        objects = self.informativeness.select(self.object_names(obs), self.k)
        query = self._embed([QUERY.format(objects=language.join(objects) if objects else "nothing")])[0]
        return log_softmax(self._labels @ query / self.temperature)


class ZeroShotEnsembleAgent(Agent):
    """Sum of the LM sentence scores and the embedding-similarity scores (both log-probabilities)."""

    name = "zero-shot-ensemble"
    trainable = True

    def __init__(self, *args, model: str | None = None, embedder: str | None = None, k: int = 3,
                 weight: float = 1.0, **kwargs):
        super().__init__(*args, **kwargs)
        self.lm_agent = ZeroShotLMAgent(*args, model=model, k=k, **kwargs)
        self.embedding_agent = ZeroShotEmbeddingAgent(*args, model=embedder, k=k, **kwargs)
        self.weight = weight

    def fit(self, examples):
        self.lm_agent.fit(examples)
        self.embedding_agent.fit(examples)
        return self

    def scores(self, obs):
        return log_softmax(self.lm_agent.scores(obs) + self.weight * self.embedding_agent.scores(obs))
