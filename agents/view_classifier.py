"""The shape of every trained image agent: per view, a feature vector (``inputs``), and a
standardised logistic regression over the training views' features. Training views stream in
(one batch in memory at a time) and each view's scores come in one batch per room."""

from __future__ import annotations

import numpy as np
from tqdm.auto import tqdm

from agents.base import Agent, NotFittedError
from agents.baselines import batch_log_probs, standardized_logreg
from roomenv import options

BATCH = 64


class ViewClassifierAgent(Agent):
    needs = ("rgb",)
    trainable = True
    trains_on = "views"

    def __init__(self, *args, C: float = 1.0, progress: bool = True, **kwargs):
        super().__init__(*args, **kwargs)
        self.C = options.number("C", C, 1e-6)
        self.progress = options.boolean("progress", progress)
        self.head = None

    def inputs(self, observations) -> np.ndarray:
        """(views, features) for a batch of view observations."""
        raise NotImplementedError

    def training_arrays(self, examples) -> tuple[np.ndarray, np.ndarray]:
        """Inputs and labels of the training views, in one pass over the stream."""
        (x,), y = view_arrays(examples, [self.inputs], f"{self.name} training views", self.progress)
        return x, y

    def fit(self, examples):
        return self.fit_head(*self.training_arrays(examples))

    def fit_head(self, x: np.ndarray, y: np.ndarray):
        """The linear head, and the Laplace-smoothed label prior of the training views."""
        self.head = standardized_logreg(x, y, self.C, self.seed)
        counts = np.bincount(y, minlength=len(self.room_labels)) + 1.0
        self.log_prior = np.log(counts / counts.sum())
        return self

    def batch_scores(self, observations) -> np.ndarray:
        """Log-probabilities over room labels for a batch of views (a room's views in one pass)."""
        if self.head is None:
            raise NotFittedError(f"{self.name} needs fit(training views) first")
        return batch_log_probs(self.head, self.inputs(observations), len(self.room_labels))

    def scores(self, obs) -> np.ndarray:
        return self.batch_scores([obs])[0]


def view_arrays(examples, featurisers, desc: str, progress: bool = True, each=None):
    """One pass over a stream of training views: each featuriser's (views, features) array (it
    takes a batch of view observations) and the labels; ``each(obs, label)`` sees every example."""
    rows, labels, batch = [[] for _ in featurisers], [], []
    bar = tqdm(total=len(examples), desc=desc, disable=not progress, leave=False)

    def flush():
        for out, featurise in zip(rows, featurisers):
            out.append(featurise(batch))
        bar.update(len(batch))
        batch.clear()

    for obs, label in examples:
        if each is not None:
            each(obs, label)
        batch.append(obs)
        labels.append(label)
        if len(batch) == BATCH:
            flush()
    if batch:
        flush()
    bar.close()
    return [np.concatenate(out) for out in rows], np.array(labels)
