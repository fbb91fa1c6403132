"""Zero-shot room labelling by sentence scoring with a causal LM (the paper's GPT-J method).

For the k most informative objects of a room the agent scores, for every room label r,
"A room containing o1, o2, and o3 is called a(n) r." by the LM's log-probability of the label
continuation, and answers the best r: scoring, not generation, keeps answers in the label set.
The shared prefix is run once (KV cache), then all label continuations in one batch.
``calibrate`` subtracts each label's score after a content-free prefix ("A room is called"),
removing the LM's prior preference for some labels.

The LM is never trained on rooms. Objects are chosen by entropy of p(room | object), from
ground-truth co-occurrence on training rooms (``informativeness="gt"``, the paper's GT variant)
or from the LM itself (``"proxy"``: "A room containing o is called a(n) r.").
"""

from __future__ import annotations

import numpy as np

from agents import language
from agents.base import Agent, log_softmax
from agents.informativeness import Informativeness

PREFIX = "A room containing {objects} is called"
EMPTY_PREFIX = "A room is called"


class ZeroShotLMAgent(Agent):
    name = "zero-shot-lm"
    trainable = True   # only to choose informative objects from co-occurrence (no LM training)

    def __init__(self, *args, model: str | None = None, k: int = 3, informativeness: str = "gt",
                 calibrate: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        if informativeness not in ("gt", "proxy"):
            raise ValueError(f"informativeness must be 'gt' or 'proxy', got {informativeness!r}")
        self.model_name, self.k, self.informativeness_source, self.calibrate = model, k, informativeness, calibrate
        self._lm = None
        self.informativeness = None
        self._prior = None
        self._cache: dict[tuple[str, ...], np.ndarray] = {}

    # -------------------------------------------------------------- model
    def lm(self):
        if self._lm is None:
            from agents.models import load_causal_lm

            self._lm = load_causal_lm(self.model_name)
            tokenizer, _ = self._lm
            # " a kitchen" / " an office": labels grouped by article, so the article is run once
            self._groups = {}
            for index, label in enumerate(self.room_labels):
                word = language.article(label).split(" ", 1)[0]
                tokens = tokenizer(" " + label, add_special_tokens=False)["input_ids"]
                self._groups.setdefault(word, []).append((index, tokens))
            self._article_ids = {w: tokenizer(" " + w, add_special_tokens=False)["input_ids"] for w in self._groups}
        return self._lm

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_lm"] = None
        return state

    def label_scores(self, prefix: str) -> np.ndarray:
        """log P(" a(n) <label>" | prefix) for every label: the prefix runs once (KV cache), then
        each article once, then that article's labels as one batch."""
        import copy

        import torch

        tokenizer, model = self.lm()
        ids = tokenizer(prefix, return_tensors="pt")["input_ids"]
        result = np.zeros(len(self.room_labels))
        with torch.inference_mode():
            out = model(ids, use_cache=True, logits_to_keep=1)
            prefix_logp = torch.log_softmax(out.logits[0, -1], dim=-1)
            for word, members in self._groups.items():
                art = torch.tensor([self._article_ids[word]])
                cache = copy.deepcopy(out.past_key_values)
                step = model(art, past_key_values=cache, use_cache=True, logits_to_keep=1)
                art_score = prefix_logp[art[0]].sum() if art.shape[1] == 1 else None
                if art_score is None:  # multi-token article: score it in full
                    art_score = prefix_logp[art[0, 0]]
                first_logp = torch.log_softmax(step.logits[0, -1], dim=-1)
                width = max(len(t) for _, t in members)
                batch = torch.zeros((len(members), width), dtype=torch.long)
                mask = torch.zeros((len(members), width))
                for row, (_, tokens) in enumerate(members):
                    batch[row, : len(tokens)] = torch.tensor(tokens)
                    mask[row, : len(tokens)] = 1
                total = art_score + first_logp[batch[:, 0]]
                if width > 1:
                    cache = step.past_key_values
                    cache.batch_repeat_interleave(len(members))
                    context = ids.shape[1] + art.shape[1]
                    attention = torch.cat([torch.ones((len(members), context)), mask], dim=1).long()
                    logits = model(batch[:, :-1], past_key_values=cache, attention_mask=attention[:, :-1],
                                   use_cache=True).logits
                    rest = torch.log_softmax(logits, dim=-1).gather(2, batch[:, 1:, None])[..., 0]
                    total = total + (rest * mask[:, 1:]).sum(dim=1)
                for row, (index, _) in enumerate(members):
                    result[index] = float(total[row])
        return result

    def prompt(self, objects: list[str]) -> str:
        return PREFIX.format(objects=language.join([language.plural(o) for o in objects]))

    # -------------------------------------------------------------- informativeness
    def fit(self, examples):
        if self.informativeness_source == "gt":
            pairs = [(self.object_names(obs), label) for obs, label in examples]
            self.informativeness = Informativeness.from_examples(pairs, self.object_vocabulary, len(self.room_labels))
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
            raise RuntimeError("zero-shot-lm with ground-truth informativeness needs fit(training examples)")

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
