"""Zero-shot room labelling by sentence scoring with a causal LM (the paper's GPT-J method).

For the k most informative objects of a room the agent scores, for every room label r,
"A room containing o1, o2, and o3 is called a(n) r." by the LM's log-probability of the label
continuation, and answers the best r: scoring, not generation, keeps answers in the label set.
One forward pass reads the prefix and all label continuations (their shared tokens once).
``calibrate`` subtracts each label's score after a content-free prefix ("A room is called"),
removing the LM's prior preference for some labels.

The LM is never trained on rooms. Objects are chosen by entropy of p(room | object), from
ground-truth co-occurrence on training rooms (``informativeness="gt"``, the paper's GT variant)
or from the LM itself (``"proxy"``: "A room containing o is called a(n) r.").
"""

from __future__ import annotations

import numpy as np

from agents import language
from agents.base import Agent, NotFittedError, log_softmax
from agents.informativeness import Informativeness
from agents.lm_scoring import continuation_logprobs
from agents.models import resolve_dtype, load_causal_lm
from roomenv.errors import ConfigError

PREFIX = "A room containing {objects} is called"
EMPTY_PREFIX = "A room is called"


class ZeroShotLMAgent(Agent):
    name = "zero-shot-lm"
    transient = ("_lm",)
    trainable = True   # only to choose informative objects from co-occurrence (no LM training)

    def __init__(self, *args, model: str | None = None, k: int = 3, informativeness: str = "gt",
                 calibrate: bool = False, dtype: str = "auto", **kwargs):
        super().__init__(*args, **kwargs)
        if informativeness not in ("gt", "proxy"):
            raise ConfigError(f"informativeness must be 'gt' or 'proxy', got {informativeness!r}")
        resolve_dtype(dtype)   # a bad value fails here, not at the first room
        self.model_name, self.k, self.informativeness_source, self.calibrate = model, k, informativeness, calibrate
        self.dtype = dtype
        self._lm = None
        self.informativeness = None
        self._prior = None
        self._cache: dict[tuple[str, ...], np.ndarray] = {}

    # -------------------------------------------------------------- model
    def lm(self):
        if self._lm is None:
            self._lm = load_causal_lm(self.model_name, self.dtype)
            tokenizer, _ = self._lm
            self._continuations = [tokenizer(" " + language.article(label), add_special_tokens=False)["input_ids"]
                                   for label in self.room_labels]
        return self._lm

    def label_scores(self, prefix: str) -> np.ndarray:
        """log P(" a(n) <label>" | prefix) for every label, in one forward pass."""
        tokenizer, model = self.lm()
        ids = tokenizer(prefix, return_tensors="pt")["input_ids"]
        return continuation_logprobs(model, ids, self._continuations)

    def prompt(self, objects: list[str]) -> str:
        return PREFIX.format(objects=language.join([language.plural(o) for o in objects]))

    # -------------------------------------------------------------- informativeness
    def fit(self, examples):
        if self.informativeness_source == "gt":
            self.informativeness = self.informativeness_from(examples)
        return self

    def _ensure_informativeness(self, names: list[str]):
        if self.informativeness_source == "proxy":
            if self.informativeness is None:
                self.informativeness = Informativeness(self.object_vocabulary, np.zeros(len(self.object_vocabulary)), "proxy")
                self._proxy_entropy = {}
            for name in names:   # LM proxy scores, computed lazily per object label
                if name not in self._proxy_entropy:
                    p = np.exp(log_softmax(self.label_scores(self.prompt([name]))))
                    self._proxy_entropy[name] = float(-(p * np.log(p + 1e-12)).sum())
                    self.informativeness.entropy[self.informativeness._index[name]] = self._proxy_entropy[name]
        elif self.informativeness is None:
            raise NotFittedError("zero-shot-lm with ground-truth informativeness needs fit(training examples)")

    def chosen_objects(self, obs) -> list[str]:
        names = self.object_names(obs)
        self._ensure_informativeness(names)
        return self.informativeness.select(names, self.k)

    # -------------------------------------------------------------- scores
    def scores(self, obs):
        objects = tuple(self.chosen_objects(obs))
        if objects not in self._cache:
            if not objects:
                raw = self.label_scores(EMPTY_PREFIX)
            else:
                raw = self.label_scores(self.prompt(list(objects)))
            if self.calibrate:
                if self._prior is None:
                    self._prior = self.label_scores(EMPTY_PREFIX)
                raw = raw - self._prior
            self._cache[objects] = log_softmax(raw)
        return self._cache[objects]
