"""The paper's CNN baseline (its ResNet-50), here EfficientNet-Lite0: ``cnn`` from ImageNet
weights (offline package), ``cnn-scratch`` from random weights.

Default (fits the 2-core CPU budget): the network is frozen, each view's pooled 1280-d feature is
computed once (cached) and a standardised logistic regression is trained on the training views:
a linear probe. ``paper=True`` fine-tunes every weight as the paper does (SGD lr 1e-3, momentum
0.9, batch 128, 10 epochs, a new 23-way head), which takes hours on a CPU.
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
                 paper: bool = False, epochs: int = 10, lr: float = 1e-3, batch_size: int = 128, **kwargs):
        super().__init__(*args, C=C, **kwargs)
        self.backbone = ImageBackbone(weights, dtype, self.seed)
        self.paper = options.boolean("paper", paper)
        self.epochs = options.integer("epochs", epochs, 0)
        self.lr, self.batch_size = options.number("lr", lr, 0.0), options.integer("batch_size", batch_size, 1)
        self.network = None

    def inputs(self, observations) -> np.ndarray:
        return self.backbone.features([obs["rgb"] for obs in observations])

    def fit(self, examples):
        return self._fine_tune(examples) if self.paper else super().fit(examples)

    def _fine_tune(self, examples):
        import torch

        torch.manual_seed(self.seed)
        network = self.backbone.network
        network._fc = torch.nn.Linear(network._fc.in_features, len(self.room_labels))
        optimiser = torch.optim.SGD(network.parameters(), lr=self.lr, momentum=0.9)
        network.train()
        for _ in tqdm(range(self.epochs), desc=f"{self.name} fine-tuning", disable=not self.progress):
            images, labels = [], []
            for obs, label in [*examples, (None, None)]:
                if obs is not None:
                    images.append(obs["rgb"])
                    labels.append(label)
                if images and (len(images) == self.batch_size or obs is None):
                    loss = torch.nn.functional.cross_entropy(network(preprocess(images)), torch.tensor(labels))
                    optimiser.zero_grad()
                    loss.backward()
                    optimiser.step()
                    images, labels = [], []
        self.network = network.eval()
        return self

    def batch_scores(self, observations) -> np.ndarray:
        if self.network is None:
            return super().batch_scores(observations)
        import torch

        with torch.inference_mode():
            logits = self.network(preprocess([obs["rgb"] for obs in observations]))
        return torch.log_softmax(logits.float(), dim=-1).numpy().astype(np.float64)
