"""The paper's GraphSage baseline over a room's scene graph, in plain torch.

Nodes: the room (features zero) and each object instance (one-hot label). Edges: every object to
the room and, where the source has positions, objects within ``radius`` metres of each other. Two
rounds of GraphSage mean aggregation (hidden 16, dropout 0.2), then the room node's embedding is
classified. Trained with Adam (lr 5e-3, weight decay 1e-4), 500 full-batch epochs, as in the paper.
"""

from __future__ import annotations

import numpy as np
from tqdm.auto import tqdm
import torch

from agents.base import Agent, NotFittedError


def _graph(agent, obs, max_objects: int, radius: float):
    v = len(agent.object_vocabulary)
    features = np.zeros((max_objects + 1, v), dtype=np.float32)   # node 0: the room
    adjacency = np.zeros((max_objects + 1, max_objects + 1), dtype=np.float32)
    if "object_labels" in obs:
        mask = np.asarray(obs["object_mask"]).astype(bool)
        labels = np.asarray(obs["object_labels"])[mask][:max_objects]
        positions = np.asarray(obs["object_positions"])[mask][:max_objects] if "object_positions" in obs else None
    else:
        labels = np.flatnonzero(obs["objects"])[:max_objects]
        positions = None
    n = len(labels)
    features[1 + np.arange(n), labels] = 1
    adjacency[0, 1:n + 1] = adjacency[1:n + 1, 0] = 1
    if positions is not None and n:
        close = np.linalg.norm(positions[:, None] - positions[None], axis=-1) < radius
        np.fill_diagonal(close, False)
        adjacency[1:n + 1, 1:n + 1] = close
    return features, adjacency


class SageNetwork(torch.nn.Module):
    """Two rounds of GraphSage mean aggregation; the room node (node 0) is classified.
    A module-level class so a fitted agent pickles (``save``/``load``)."""

    def __init__(self, n_labels: int, hidden: int, n_rooms: int, dropout: float):
        super().__init__()
        self.self1, self.neigh1 = torch.nn.Linear(n_labels, hidden), torch.nn.Linear(n_labels, hidden, bias=False)
        self.self2, self.neigh2 = torch.nn.Linear(hidden, hidden), torch.nn.Linear(hidden, hidden, bias=False)
        self.out = torch.nn.Linear(hidden, n_rooms)
        self.dropout = torch.nn.Dropout(dropout)

    @staticmethod
    def mean(adjacency, x):
        degree = adjacency.sum(-1, keepdim=True).clamp(min=1)
        return adjacency @ x / degree

    def forward(self, x, adjacency):
        x = self.dropout(torch.relu(self.self1(x) + self.neigh1(self.mean(adjacency, x))))
        x = torch.relu(self.self2(x) + self.neigh2(self.mean(adjacency, x)))
        return self.out(x[:, 0])


class GraphSageAgent(Agent):
    name = "graphsage"
    needs = ("object_labels", "object_mask")
    trainable = True

    def __init__(self, *args, hidden: int = 16, dropout: float = 0.2, lr: float = 5e-3,
                 weight_decay: float = 1e-4, epochs: int = 500, max_objects: int = 64, radius: float = 1.0,
                 progress: bool = True, **kwargs):
        super().__init__(*args, **kwargs)
        self.progress = bool(progress)
        self.hidden, self.dropout, self.lr, self.weight_decay = hidden, dropout, lr, weight_decay
        self.epochs, self.max_objects, self.radius = epochs, max_objects, radius
        self.net = None

    def _network(self):
        return SageNetwork(len(self.object_vocabulary), self.hidden, len(self.room_labels), self.dropout)

    def _batch(self, observations):
        graphs = [_graph(self, obs, self.max_objects, self.radius) for obs in observations]
        return (torch.tensor(np.stack([g[0] for g in graphs])), torch.tensor(np.stack([g[1] for g in graphs])))

    def fit(self, examples):
        torch.manual_seed(self.seed)
        x, adjacency = self._batch([obs for obs, _ in examples])
        y = torch.tensor([label for _, label in examples])
        self.net = self._network()
        optimiser = torch.optim.Adam(self.net.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        self.net.train()
        for _ in tqdm(range(self.epochs), desc=f"{self.name} training", disable=not getattr(self, "progress", True),
                      leave=False):
            loss = torch.nn.functional.cross_entropy(self.net(x, adjacency), y)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        self.net.eval()
        return self

    def scores(self, obs):
        if self.net is None:
            raise NotFittedError("graphsage needs fit(training examples) first")
        x, adjacency = self._batch([obs])
        with torch.no_grad():
            return torch.log_softmax(self.net(x, adjacency)[0], dim=0).numpy().astype(np.float64)
