"""Zero-shot room labelling by sentence-embedding similarity, and an ensemble with the LM scorer.

``zero-shot-embedding``: cosine similarity between a sentence listing the room's objects
("This room contains o1, o2, and o3.") and a sentence naming each label r ("This room is a(n) r.")
(default embedder all-MiniLM-L6-v2), scaled by ``temperature`` into log-probabilities. By default
it ensembles prompts, as CLIP does: the room vector is the mean embedding of 6 wordings of the
object list for each of the k = 1..6 most informative objects, the label vector the mean of 5
wordings. On Matterport3D rooms (nyuClass) this lifts accuracy from 50.0% to 53.4% (train rooms) /
45.3% to 55.4% (val) over the single wording with k = 3; the wordings were chosen on train rooms.
``zero-shot-ensemble`` adds these log-probabilities to the causal-LM sentence scores of
``zero-shot-lm`` (no gain on Matterport3D rooms, see docs/results.md). Neither is ever trained on rooms; like the paper's GT
variant, the objects are the k lowest-entropy ones by co-occurrence on training rooms.
"""

from __future__ import annotations

import numpy as np

from agents import language, _is_whole
from agents.base import Agent, NotFittedError, log_softmax
from agents.embedding_mlp import EmbeddingCache
from agents.zero_shot_lm import ZeroShotLMAgent
from roomenv import options
from roomenv.errors import ConfigError

#: wordings of a room's object list ({objects}: "o1, o2, and o3")
QUERIES = ("This room contains {objects}.", "There is {objects} in this room.", "Objects in the room: {objects}.",
           "This room has {objects}.", "{objects}", "A room with {objects}.")
#: wordings of a room label ({label}: "a kitchen", {name}: "kitchen")
LABELS = ("This room is {label}.", "Room type: {name}.", "The room is {label}.", "{name}", "A {name}.")
KS = (1, 2, 3, 4, 5, 6)


def _listed(option: str, value) -> tuple:
    """An option that is a list (a lone string or number is refused rather than split or failed on)."""
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"zero-shot-embedding {option} must be a list, got {value!r}")
    return tuple(value)


def _check_wordings(option: str, templates, fields: tuple[str, ...]):
    """Each wording must name one of ``fields`` and no other field: one that names none is the same
    sentence for every room (or label), one with another field fails only when a room is scored."""
    for template in templates:
        try:
            template.format(**{field: "" for field in fields})
        except (KeyError, IndexError, ValueError) as error:
            raise ConfigError(f"zero-shot-embedding {option} wording {template!r} does not format with "
                              f"{{{'}, {'.join(fields)}}} ({type(error).__name__}: {error})") from None
        if not any("{" + field + "}" in template for field in fields):
            raise ConfigError(f"zero-shot-embedding {option} wording {template!r} names none of "
                              f"{', '.join('{' + f + '}' for f in fields)}")


def _unit(vectors: np.ndarray) -> np.ndarray:
    return vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)


class ZeroShotEmbeddingAgent(Agent):
    name = "zero-shot-embedding"
    trainable = True   # only to choose informative objects (no training on room labels)
    transient = ("_cache", "_labels")

    def __init__(self, *args, model: str | None = None, ks=KS, queries=QUERIES, labels=LABELS,
                 temperature: float = 0.05, **kwargs):
        super().__init__(*args, **kwargs)
        self.model_name = model
        self.temperature = options.number("zero-shot-embedding temperature", temperature)
        self.ks, self.queries, self.label_templates = (_listed(option, value) for option, value in
                                                       (("ks", ks), ("queries", queries), ("labels", labels)))
        if not (self.ks and self.queries and self.label_templates):
            raise ConfigError("zero-shot-embedding needs at least one k, one query and one label wording")
        if not all(_is_whole(k) and k >= 1 for k in self.ks):
            raise ConfigError(f"zero-shot-embedding ks must be object counts of at least 1, got {list(self.ks)}")
        if not self.temperature > 0:
            raise ConfigError(f"zero-shot-embedding temperature must be positive, got {temperature!r}")
        if not all(isinstance(t, str) for t in (*self.queries, *self.label_templates)):
            raise ConfigError(f"zero-shot-embedding queries and labels must be lists of strings, got "
                              f"{list(self.queries)} and {list(self.label_templates)}")
        _check_wordings("queries", self.queries, ("objects",))
        _check_wordings("labels", self.label_templates, ("label", "name"))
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
            raise NotFittedError(f"{self.name} needs fit(training examples) to choose informative objects")
        if getattr(self, "_labels", None) is None:
            self._labels = _unit(np.stack([
                self._embed([t.format(label=language.article(r), name=r) for t in self.label_templates]).mean(0)
                for r in self.room_labels]))
        names, sentences = self.object_names(obs), []
        for k in self.ks:
            objects = language.join(self.informativeness.select(names, k)) or "nothing"
            sentences += [t.format(objects=objects) for t in self.queries]
        query = _unit(self._embed(sentences).mean(0))
        return log_softmax(self._labels @ query / self.temperature)


class ZeroShotEnsembleAgent(Agent):
    """Sum of the LM sentence scores and the embedding-similarity scores (both log-probabilities)."""

    name = "zero-shot-ensemble"
    trainable = True

    def __init__(self, *args, model: str | None = None, embedder: str | None = None, k: int = 3,
                 weight: float = 1.0, **kwargs):
        super().__init__(*args, **kwargs)
        self.lm_agent = ZeroShotLMAgent(*args, model=model, k=k, **kwargs)
        self.embedding_agent = ZeroShotEmbeddingAgent(*args, model=embedder, **kwargs)
        self.weight = weight

    def fit(self, examples):
        self.lm_agent.fit(examples)
        self.embedding_agent.fit(examples)
        return self

    def scores(self, obs):
        return log_softmax(self.lm_agent.scores(obs) + self.weight * self.embedding_agent.scores(obs))
