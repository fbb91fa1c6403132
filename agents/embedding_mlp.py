"""The paper's embedding-based method: "This room contains o1, o2, and o3." -> sentence embedding
-> shallow MLP -> room logits.

Training data is bootstrapped exactly as the paper does: for (k, n) in {(1, 2), (2, 3), (3, 4)},
every k-permutation of the room's n most informative objects gives one query, so the model learns
to ignore order and number. Embeddings are cached on disk by sentence, so retraining is fast.
Defaults follow the paper (Adam, weight decay 1e-3, batch 512, StepLR(10, 0.5)) except for 60
epochs at lr 1e-3 instead of 200 at 1e-4: the same schedule shape, about 3x less training time.
"""

from __future__ import annotations

import hashlib
import itertools

import numpy as np
from tqdm.auto import tqdm

from agents import language
from agents.base import Agent, NotFittedError
from agents.models import load_sentence_embedder
from roomenv.cache import cache_dir, write_file_atomically

BOOTSTRAP = ((1, 2), (2, 3), (3, 4))
TEMPLATE = "This room contains {objects}."


def bootstrap_queries(objects: list[str]) -> list[tuple[str, ...]]:
    """All k-permutations of the n most informative objects (objects already sorted by entropy)."""
    queries = []
    for k, n in BOOTSTRAP:
        top = objects[:n]
        if len(top) >= k:
            queries.extend(itertools.permutations(top, k))
    return queries or [tuple(objects)]


class EmbeddingCache:
    """Sentence -> embedding, kept in memory and in an .npz per embedder in the cache."""

    def __init__(self, model: str | None):
        self.model_name = model
        tag = hashlib.sha1(str(model or "minilm").encode()).hexdigest()[:10]
        self.path = cache_dir("embeddings") / f"{tag}.npz"
        self.table: dict[str, np.ndarray] = {}
        if self.path.is_file():
            data = np.load(self.path, allow_pickle=False)
            self.table = dict(zip(data["sentences"].tolist(), data["vectors"]))
        self._embedder = None
        self._dirty = False

    def embed(self, sentences: list[str]) -> np.ndarray:
        missing = sorted({s for s in sentences if s not in self.table})
        if missing:
            if self._embedder is None:
                self._embedder = load_sentence_embedder(self.model_name)
            vectors = self._embedder.encode(missing, batch_size=256, convert_to_numpy=True,
                                            normalize_embeddings=True, show_progress_bar=len(missing) > 2000)
            self.table.update(zip(missing, vectors.astype(np.float32)))
            self._dirty = True
        return np.stack([self.table[s] for s in sentences])

    def save(self):
        if self._dirty:
            sentences = list(self.table)
            write_file_atomically(self.path, lambda out: np.savez(
                out, sentences=np.array(sentences), vectors=np.stack([self.table[s] for s in sentences])))
            self._dirty = False


class EmbeddingMLPAgent(Agent):
    name = "embedding-mlp"
    trainable = True
    transient = ("_cache",)

    def __init__(self, *args, model: str | None = None, k: int = 3, hidden: int = 256, epochs: int = 60,
                 lr: float = 1e-3, weight_decay: float = 1e-3, batch_size: int = 512, progress: bool = True,
                 **kwargs):
        super().__init__(*args, **kwargs)
        self.progress = bool(progress)
        self.model_name, self.k, self.hidden, self.epochs = model, k, hidden, epochs
        self.lr, self.weight_decay, self.batch_size = lr, weight_decay, batch_size
        self.net = None

    def sentence(self, objects) -> str:
        return TEMPLATE.format(objects=language.join(list(objects)) if objects else "nothing")

    def _embeddings(self, sentences):
        if getattr(self, "_cache", None) is None:
            self._cache = EmbeddingCache(self.model_name)
        return self._cache.embed(sentences)

    def fit(self, examples):
        import torch

        self.informativeness = self.informativeness_from(examples)
        sentences, targets = [], []
        for obs, label in examples:
            names = self.object_names(obs)
            ranked = self.informativeness.select(names, None)
            for query in bootstrap_queries(ranked):
                sentences.append(self.sentence(query))
                targets.append(label)
        x = torch.tensor(self._embeddings(sentences))
        self._cache.save()
        y = torch.tensor(targets)
        torch.manual_seed(self.seed)
        self.net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], self.hidden), torch.nn.ReLU(),
                                       torch.nn.Dropout(0.1), torch.nn.Linear(self.hidden, len(self.room_labels)))
        optimiser = torch.optim.Adam(self.net.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        schedule = torch.optim.lr_scheduler.StepLR(optimiser, step_size=10, gamma=0.5)
        generator = torch.Generator().manual_seed(self.seed)
        self.net.train()
        for _ in tqdm(range(self.epochs), desc=f"{self.name} training", disable=not getattr(self, "progress", True),
                      leave=False):
            order = torch.randperm(len(x), generator=generator)
            for start in range(0, len(x), self.batch_size):
                batch = order[start:start + self.batch_size]
                loss = torch.nn.functional.cross_entropy(self.net(x[batch]), y[batch])
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
            schedule.step()
        self.net.eval()
        self.n_training_queries = len(sentences)
        return self

    def scores(self, obs):
        import torch

        if self.net is None:
            raise NotFittedError("embedding-mlp needs fit(training examples) first")
        query = self.informativeness.select(self.object_names(obs), self.k)
        vector = torch.tensor(self._embeddings([self.sentence(query)]))
        with torch.no_grad():
            return torch.log_softmax(self.net(vector)[0], dim=0).numpy().astype(np.float64)
