"""The agent interface: scores over the env's room labels for an observation.

An agent reads only the observation (object labels, positions, images) and the env's label lists,
never ``info``. ``scores`` returns log-probabilities (or logits) over ``room_labels``; eval sums
them over a room's views for room-wise accuracy, as the paper does. Trained agents implement
``fit(examples)`` with ``examples`` a list of ``(observation, label_index)`` pairs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents.agent_file import AgentFileError, class_named, read_agent_file, write_agent_file
from agents.informativeness import Informativeness
from roomenv.errors import ConfigError, MissingFileError, RoomenvError


class NotFittedError(RoomenvError, RuntimeError):
    """A trained agent asked for scores before ``fit``."""


class Agent:
    name = "agent"
    #: observation keys the agent reads
    needs: tuple[str, ...] = ("objects",)
    trainable = False
    #: what ``fit`` takes: "rooms" (one example per room) or "views" (one per rendered view);
    #: None: views when the agent reads images, else rooms
    trains_on: str | None = None
    #: attributes rebuilt on demand and never pickled (loaded models, caches)
    transient: tuple[str, ...] = ()

    def __init__(self, room_labels, object_vocabulary, label_space: str = "nyuClass", seed: int = 0):
        self.room_labels = tuple(room_labels)
        self.object_vocabulary = tuple(object_vocabulary)
        self.label_space = label_space
        self.seed = seed

    @classmethod
    def for_env(cls, env, **kwargs):
        base = env.unwrapped
        return cls(base.room_labels, base.object_vocabulary, base.label_space, **kwargs)

    def reset(self):
        """Called at the start of every episode (stateless agents ignore it)."""

    def scores(self, obs: dict) -> np.ndarray:
        raise NotImplementedError

    def act(self, obs: dict) -> int:
        return int(np.argmax(self.scores(obs)))

    def fit(self, examples: list[tuple[dict, int]]):
        """Train on (observation, room label index) pairs; untrained agents ignore it."""
        return self

    def fitted(self, attribute: str):
        """What ``fit`` made (``self.<attribute>``), or a :class:`NotFittedError` naming the agent."""
        value = getattr(self, attribute, None)
        if value is None:
            raise NotFittedError(f"{self.name} needs fit(training examples) first")
        return value

    # -------------------------------------------------------------- helpers
    def object_names(self, obs: dict) -> list[str]:
        """Distinct object labels of an observation, sorted."""
        if "objects" in obs:
            return [self.object_vocabulary[i] for i in np.flatnonzero(obs["objects"])]
        if "object_mask" not in obs:
            raise ConfigError(f"agent {self.name!r} reads the objects, but the observation has only {sorted(obs)}: "
                              f"observe 'objects' or 'object_labels' and 'object_mask' (the env's obs_keys)")
        mask = np.asarray(obs["object_mask"]).astype(bool)
        return sorted({self.object_vocabulary[i] for i in np.asarray(obs["object_labels"])[mask]})

    def images(self, observations, key: str) -> list:
        """Each observation's ``key`` image ("rgb", "depth", "semantic"); an observation without it
        is refused by name, not with a KeyError from inside the agent."""
        observations = list(observations)
        for obs in observations:
            if key not in obs:
                raise ConfigError(f"agent {self.name!r} reads {key!r} images, but the observation has only "
                                  f"{sorted(obs)}: render {key!r} too (the env's obs_keys)")
        return [obs[key] for obs in observations]

    def multi_hot(self, obs: dict) -> np.ndarray:
        if "objects" in obs:
            return np.asarray(obs["objects"], dtype=np.float32)
        hot = np.zeros(len(self.object_vocabulary), dtype=np.float32)
        hot[[self.object_vocabulary.index(n) for n in self.object_names(obs)]] = 1
        return hot

    def save(self, path: str | Path):
        """Write the agent's state as an agent file (arrays plus JSON naming its class; see
        agents/agent_file.py): ``load`` reads it back without executing anything from it."""
        write_agent_file(Path(path), f"{type(self).__module__}:{type(self).__qualname__}", self.__getstate__())

    @classmethod
    def load(cls, path: str | Path):
        """The agent ``save`` wrote to ``path``, as its own class; ``SomeAgent.load`` refuses a file
        that holds another kind of agent, ``Agent.load`` takes any. Nothing in the file is executed:
        a pickle is refused (``roomenv agent convert`` rewrites one you trust)."""
        path = Path(path)
        if not path.is_file():
            raise MissingFileError(f"agent file not found: {path}")
        agent_class, state = read_agent_file(path)
        saved_class = class_named(agent_class)
        if saved_class is None or not issubclass(saved_class, Agent):
            raise AgentFileError(f"{path} holds an agent of class {agent_class!r}, which this roomenv does not have")
        if not issubclass(saved_class, cls):
            raise AgentFileError(f"{path} holds an agent of class {agent_class}, not {cls.__module__}:"
                                 f"{cls.__qualname__}: load it with that class or with Agent.load")
        return agent_from_state(path, saved_class, state)

    def informativeness_from(self, examples):
        """Entropy of ground-truth p(room | object) over training examples (see informativeness.py)."""
        pairs = [(self.object_names(obs), label) for obs, label in examples]
        return Informativeness.from_examples(pairs, self.object_vocabulary, len(self.room_labels))

    def __getstate__(self):
        return {k: (None if k in self.transient else v) for k, v in self.__dict__.items()}

    def __setstate__(self, state):
        self.__dict__.update(state)


#: what every agent's saved state holds (``Agent.__init__`` sets them)
AGENT_STATE = ("room_labels", "object_vocabulary", "label_space")


def agent_from_state(path: Path, saved_class: type, state: dict) -> Agent:
    missing = [key for key in AGENT_STATE if key not in state]
    if missing:
        raise AgentFileError(f"{path}: not an agent file written by Agent.save (its state lacks {missing})")
    agent = saved_class.__new__(saved_class)
    agent.__setstate__(state)
    return agent


def log_softmax(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    x = x - x.max()
    return x - np.log(np.exp(x).sum())
