"""Simple baselines: the majority label, uniform random scores, and logistic regression on the
multi-hot object set (the strong simple baseline every trained agent is compared with)."""

from __future__ import annotations

import numpy as np

from agents.base import Agent, log_softmax


class MajorityAgent(Agent):
    name = "majority"
    needs = ()
    trainable = True

    def fit(self, examples):
        counts = np.bincount([label for _, label in examples], minlength=len(self.room_labels)) + 1e-3
        self.log_prior = np.log(counts / counts.sum())
        return self

    def scores(self, obs):
        return self.fitted("log_prior")


class RandomAgent(Agent):
    name = "random"
    needs = ()

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.rng = np.random.default_rng(self.seed)

    def scores(self, obs):
        return log_softmax(self.rng.normal(size=len(self.room_labels)))


class LogRegAgent(Agent):
    name = "logreg"
    trainable = True

    def __init__(self, *args, C: float = 1.0, **kwargs):
        super().__init__(*args, **kwargs)
        self.C = C

    def fit(self, examples):
        self.fit_arrays(*self.arrays(examples))
        return self

    def features(self, obs: dict) -> np.ndarray:
        """What the regression reads of an observation: the multi-hot objects."""
        return self.multi_hot(obs)

    def arrays(self, examples) -> tuple[np.ndarray, np.ndarray]:
        """Feature rows and label indices of training examples."""
        return np.stack([self.features(obs) for obs, _ in examples]), np.array([label for _, label in examples])

    def fit_arrays(self, x: np.ndarray, y: np.ndarray):
        from sklearn.linear_model import LogisticRegression

        self.model = LogisticRegression(C=self.C, max_iter=2000, random_state=self.seed).fit(x, y)

    def scores(self, obs):
        return class_log_probs(self.fitted("model"), self.features(obs), len(self.room_labels))


def class_log_probs(model, x: np.ndarray, n_labels: int) -> np.ndarray:
    """log P(label | x) over all ``n_labels`` from a fitted sklearn classifier (labels it never
    saw in training get probability 1e-9)."""
    full = np.full(n_labels, 1e-9)
    full[model.classes_] = model.predict_proba(x[None])[0]
    return np.log(np.maximum(full, 1e-12))


def standardized_logreg(x: np.ndarray, y: np.ndarray, C: float = 1.0, seed: int = 0):
    """A multinomial logistic regression on standardised features (dense image features)."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    return make_pipeline(StandardScaler(), LogisticRegression(C=C, max_iter=3000, random_state=seed)).fit(x, y)


def batch_log_probs(model, x: np.ndarray, n_labels: int) -> np.ndarray:
    """Rows of log P(label | x) over all ``n_labels`` (unseen labels get probability 1e-9)."""
    full = np.full((len(x), n_labels), 1e-9)
    full[:, model.classes_] = model.predict_proba(x)
    return np.log(np.maximum(full, 1e-12))
