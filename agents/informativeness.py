"""Which objects say most about a room: entropy of p(room | object).

p(r|o) comes from ground-truth co-occurrence counts on training rooms with Laplace smoothing, or
is a "proxy" from a language model: a softmax over rooms of the LM score of
"A room containing o is called a(n) r.". Queries use the k lowest-entropy objects present.
"""

from __future__ import annotations

import numpy as np


def cooccurrence(examples_objects: list[tuple[list[str], int]], vocabulary, n_rooms: int,
                 alpha: float = 1.0) -> np.ndarray:
    """p(r|o) as a (vocabulary, rooms) array from (object names, room index) pairs."""
    index = {label: i for i, label in enumerate(vocabulary)}
    counts = np.zeros((len(vocabulary), n_rooms))
    for names, room in examples_objects:
        for name in set(names):
            if name in index:
                counts[index[name], room] += 1
    counts += alpha
    return counts / counts.sum(axis=1, keepdims=True)


def entropy(p_room_given_object: np.ndarray) -> np.ndarray:
    p = np.clip(p_room_given_object, 1e-12, 1.0)
    return -(p * np.log(p)).sum(axis=1)


class Informativeness:
    """Entropy per object label; ``select`` picks the k most informative objects of a room."""

    def __init__(self, vocabulary, object_entropy: np.ndarray, source: str):
        self.vocabulary = tuple(vocabulary)
        self.entropy = np.asarray(object_entropy, dtype=np.float64)
        self.source = source
        self._index = {label: i for i, label in enumerate(self.vocabulary)}

    @classmethod
    def from_examples(cls, examples_objects, vocabulary, n_rooms: int):
        return cls(vocabulary, entropy(cooccurrence(examples_objects, vocabulary, n_rooms)), "ground-truth")

    def select(self, names: list[str], k: int | None = 3) -> list[str]:
        """The k lowest-entropy objects among ``names``, ascending entropy (ties: alphabetical)."""
        known = sorted(set(n for n in names if n in self._index),
                       key=lambda n: (self.entropy[self._index[n]], n))
        return known if k is None else known[:k]
