"""The paper's CNN baseline (its ResNet-50), here EfficientNet-Lite0: ``cnn`` from ImageNet
weights (offline package), ``cnn-scratch`` from random weights.

Default (fits the 2-core CPU budget): the network is frozen, each view's pooled 1280-d feature is
computed once (cached) and a standardised logistic regression is trained on the training views:
a linear probe. ``paper=True`` fine-tunes every weight as the paper does (SGD lr 1e-3, momentum
0.9, batch 128, 10 epochs, a new 23-way head; views shuffled through a buffer of
``shuffle_buffer`` views, bfloat16 autocast where the backbone uses it): 10-16 training images/s on
2 cores, 40-50 minutes per agent for the built-in train split's 3,216 views (test: cnn 30.7%,
cnn-scratch 17.3% room-wise; docs/results.md).
"""

from __future__ import annotations

import numpy as np
from tqdm.auto import tqdm

from agents.image_features import ImageBackbone, preprocess
from agents.view_classifier import ViewClassifierAgent
from roomenv import options


class CNNAgent(ViewClassifierAgent):
    name = "cnn"
    needs = ("rgb",)

    def __init__(self, *args, weights: str = "imagenet", dtype: str = "auto", C: float = 0.5,
                 paper: bool = False, epochs: int = 10, lr: float = 1e-3, batch_size: int = 128,
                 shuffle_buffer: int = 1024, **kwargs):
        super().__init__(*args, C=C, **kwargs)
        self.backbone = ImageBackbone(weights, dtype, self.seed)
        self.paper = options.boolean("paper", paper)
        self.epochs = options.integer("epochs", epochs, 0)
        self.lr, self.batch_size = options.number("lr", lr, 0.0), options.integer("batch_size", batch_size, 1)
        self.shuffle_buffer = options.integer("shuffle_buffer", shuffle_buffer, 1)
        self.network = None

    def inputs(self, observations) -> np.ndarray:
        return self.backbone.features(self.images(observations, "rgb"))

    def fit(self, examples):
        return self._fine_tune(examples) if self.paper else super().fit(examples)

    def _fine_tune(self, examples):
        import torch

        torch.manual_seed(self.seed)
        rng = np.random.default_rng(self.seed)
        network = self.backbone.network
        network._fc = torch.nn.Linear(network._fc.in_features, len(self.room_labels))
        optimiser = torch.optim.SGD(network.parameters(), lr=self.lr, momentum=0.9)
        network.train()
        n_batches = -(-len(examples) // self.batch_size)
        with tqdm(total=self.epochs * n_batches, desc=f"{self.name} fine-tuning", disable=not self.progress) as bar:
            for _ in range(self.epochs):
                views = ((obs["rgb"], label) for obs, label in examples)
                for batch in _batches(shuffled(views, self.shuffle_buffer, rng), self.batch_size):
                    images, labels = zip(*batch)
                    with self._autocast():
                        logits = network(preprocess(images))
                    loss = torch.nn.functional.cross_entropy(logits.float(), torch.tensor(labels))
                    optimiser.zero_grad()
                    loss.backward()
                    optimiser.step()
                    bar.update(1)
                    bar.set_postfix(loss=f"{loss.item():.3f}")
        self.network = network.eval()
        return self

    def _autocast(self):
        import contextlib

        import torch

        return (torch.autocast("cpu", dtype=torch.bfloat16) if self.backbone.dtype == "bfloat16"
                else contextlib.nullcontext())

    def batch_scores(self, observations) -> np.ndarray:
        if self.network is None:
            return super().batch_scores(observations)
        import torch

        with torch.inference_mode(), self._autocast():
            logits = self.network(preprocess(self.images(observations, "rgb")))
        return torch.log_softmax(logits.float(), dim=-1).numpy().astype(np.float64)


def shuffled(stream, size: int, rng: np.random.Generator):
    """The items of ``stream`` in a random order, holding at most ``size`` of them (a shuffle buffer:
    training views stream room by room from the view cache, and a batch of one room's views would
    be one label)."""
    buffer = []
    for item in stream:
        if len(buffer) < size:
            buffer.append(item)
            continue
        n = int(rng.integers(size))
        yield buffer[n]
        buffer[n] = item
    rng.shuffle(buffer)
    yield from buffer


def _batches(stream, size: int):
    batch = []
    for item in stream:
        batch.append(item)
        if len(batch) == size:
            yield batch
            batch = []
    if batch:
        yield batch
