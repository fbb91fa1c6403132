"""Views and object labels together (the role of the paper's fine-tuned BLIP VQA with object
labels, its best vision result), as a product of experts: a logistic regression on the room's
multi-hot object labels (trained on the training rooms) and, per view, the ``depth-geometry``
probe (room size and shape from the depth image) and optionally the ``cnn`` probe on the RGB image
(both trained on the training views). A view scores

    log p(r | objects) + depth_weight * (log p(r | depth) - log p(r))
                       + image_weight * (log p(r | rgb) - log p(r)),

the Bayes combination of conditionally independent experts, normalised; room-wise the view scores
are summed as for every agent. The weights and the experts' C were chosen by 4-fold
cross-validation over the built-in train houses and on the val split with the default per-room
lighting, never on test (docs/results.md): depth weight 2 (depth C 0.1) lifts the objects alone
from 77.1% to 78.1% (cross-validation) and 72.7% to 77.9% (val); an RGB weight of 0.1 or 0.3 added
nothing on cross-validation and cost 1-3 points on val, so ``image_weight`` is 0 by default and the
RGB network is not run unless it is raised.

``objects`` picks the object expert: ``logreg`` (the multi-hot of every label seen, the default),
``logreg-nearby`` (also how near each was seen) or ``logreg-in-room`` (only the labels seen in the
agent's own room, with their nearness): the last two read the active env's ``seen_distance`` /
``seen_in_room``, for a belief of ``RoomClassifyActive-v0`` (``--belief fused --belief-options
'{"objects": "logreg-in-room"}'``)."""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np

from agents.base import Agent, NotFittedError, log_softmax
from agents.baselines import LogRegAgent, batch_log_probs
from agents.cnn import CNNAgent
from agents.depth_geometry import DepthGeometryAgent
from agents.in_room_objects import InRoomObjectsAgent
from agents.nearby_objects import NearbyObjectsAgent
from agents.view_classifier import view_arrays
from roomenv import options
from roomenv.errors import ConfigError


#: the object experts ``objects`` may name: what the logistic regression on the objects reads
OBJECT_EXPERTS = {"logreg": LogRegAgent, "logreg-nearby": NearbyObjectsAgent, "logreg-in-room": InRoomObjectsAgent}


class FusedAgent(Agent):
    name = "fused"
    #: every key an instance may read (the benchmark renders them); ``self.needs``: those it does read
    needs = ("rgb", "depth", "objects")
    trainable = True
    trains_on = "views"
    #: each view's expert terms, by the view's images: a belief scores the episode's views again
    #: with every new thing seen, and only the objects term changes (``_view_terms``)
    transient = ("_view_cache",)
    VIEW_CACHE_SIZE = 4096

    def __init__(self, room_labels, object_vocabulary, label_space: str = "nyuClass", seed: int = 0, *,
                 depth_weight: float = 2.0, image_weight: float = 0.0, object_C: float = 1.0,
                 depth_C: float = 0.1, C: float = 0.01, weights: str = "imagenet", dtype: str = "auto",
                 hfov_deg: float = 90.0, objects: str = "logreg", paper: bool = False, progress: bool = True):
        super().__init__(room_labels, object_vocabulary, label_space, seed)
        if paper:
            raise ConfigError("fused has no paper schedule (the paper fine-tunes BLIP; use blip-vqa for that)")
        self.depth_weight = options.number("depth_weight", depth_weight, 0.0)
        self.image_weight = options.number("image_weight", image_weight, 0.0)
        if not (self.depth_weight or self.image_weight):
            raise ConfigError("fused needs a view expert: depth_weight or image_weight above 0 (both are 0)")
        self.object_C = options.number("object_C", object_C, 1e-6)
        if objects not in OBJECT_EXPERTS:
            raise ConfigError(f"fused: option 'objects' must be one of {', '.join(OBJECT_EXPERTS)}, got {objects!r}")
        self.objects = objects
        #: reads the features of what has been seen; its regression is ``objects_model``
        self.object_expert = OBJECT_EXPERTS[objects](room_labels, object_vocabulary, label_space, seed,
                                                      C=self.object_C)
        self.progress = options.boolean("progress", progress)
        common = dict(room_labels=room_labels, object_vocabulary=object_vocabulary, label_space=label_space,
                      seed=seed, progress=progress)
        self.experts = []   # (weight, view classifier)
        if self.depth_weight:
            self.experts.append((self.depth_weight, DepthGeometryAgent(C=depth_C, hfov_deg=hfov_deg, **common)))
        rgb_expert = CNNAgent(C=C, weights=weights, dtype=dtype, **common)   # checks its options; loads nothing yet
        if self.image_weight:
            self.experts.append((self.image_weight, rgb_expert))
        self.needs = tuple(sorted({*self.object_expert.needs, *(key for _, expert in self.experts
                                                                for key in expert.needs)}))
        self.objects_model = None

    def fit(self, examples):
        rooms, last = [], [None]

        def keep_room(obs, label):   # a room's views come together: one object example per room
            features = self.object_expert.features(obs)
            if (label, features.tobytes()) != last[0]:
                rooms.append((features, label))
                last[0] = (label, features.tobytes())

        inputs, y = view_arrays(examples, [expert.inputs for _, expert in self.experts],
                                f"{self.name} training views", self.progress, each=keep_room)
        for (_, expert), x in zip(self.experts, inputs):
            expert.fit_head(x, y)
        x, y = np.stack([r for r, _ in rooms]), np.array([label for _, label in rooms])
        self.object_expert.fit_arrays(x, y)   # the expert's own regression (C = object_C)
        self.objects_model = self.object_expert.model
        self._view_cache = None
        return self

    def batch_scores(self, observations) -> np.ndarray:
        if self.objects_model is None:
            raise NotFittedError("fused needs fit(training views) first")
        total = batch_log_probs(self.objects_model, np.stack([self.object_expert.features(o) for o in observations]),
                                len(self.room_labels))
        for number, (weight, expert) in enumerate(self.experts):
            total = total + weight * self._view_terms(number, expert, observations)
        return np.stack([log_softmax(row) for row in total])

    def _view_terms(self, number: int, expert, observations) -> np.ndarray:
        """``log p(r | view) - log p(r)`` of expert ``number`` for each observation, kept by the
        bytes of the images it reads (the last :attr:`VIEW_CACHE_SIZE` views)."""
        if not all(isinstance(o.get(k), np.ndarray) for o in observations for k in expert.needs):
            return expert.batch_scores(observations) - expert.log_prior   # the expert names what is wrong
        if getattr(self, "_view_cache", None) is None:
            self._view_cache = OrderedDict()
        cache = self._view_cache
        keys = [(number, *(image_digest(o[k]) for k in expert.needs)) for o in observations]
        new = [i for i, key in enumerate(keys) if key not in cache]
        if new:
            terms = expert.batch_scores([observations[i] for i in new]) - expert.log_prior
            cache.update((keys[i], row) for i, row in zip(new, terms))
        rows = np.stack([cache[key] for key in keys])
        for key in keys:
            cache.move_to_end(key)
        while len(cache) > self.VIEW_CACHE_SIZE:
            cache.popitem(last=False)
        return rows

    def scores(self, obs) -> np.ndarray:
        return self.batch_scores([obs])[0]

    def __setstate__(self, state):
        if "object_expert" not in state:   # saved before ``objects`` existed: the multi-hot expert
            state = {**state, "objects": "logreg", "object_expert": LogRegAgent(
                state["room_labels"], state["object_vocabulary"], state["label_space"], state["seed"])}
        super().__setstate__(state)


def image_digest(image: np.ndarray) -> bytes:
    """A digest of an image's shape, type and pixels."""
    return hashlib.sha1(f"{image.shape}{image.dtype}".encode() + np.ascontiguousarray(image).tobytes()).digest()
