"""The belief wrapper: a frozen classifier's log-probabilities over room labels for what the active
env has shown so far."""

from __future__ import annotations

import hashlib
from collections import OrderedDict

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from roomenv.envs.base import IMAGE_KEYS
from roomenv.errors import ConfigError


#: what the active env accumulates over an episode that a belief's agent may read besides ``objects``
SEEN_KEYS = ("seen_distance", "seen_in_room")


def belief_seen_keys(agent) -> tuple[str, ...]:
    """The keys of :data:`SEEN_KEYS` a belief's agent reads (the active env must observe them)."""
    return tuple(k for k in SEEN_KEYS if k in getattr(agent, "needs", ()))


class RoomBelief(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Adds ``belief``: a frozen classifier's log-probabilities over the room labels for what has been
    seen so far. ``agent`` is any object with ``scores(observation)`` (an agent of ``agents/``, fitted);
    it reads the observation with ``objects`` set to ``obs[objects_key]`` (default ``seen_objects``,
    so the belief changes only when the camera shows something new; an agent that also reads
    ``seen_distance``, such as ``logreg-nearby``, changes when something is seen nearer too, and one
    that reads ``seen_in_room``, such as ``logreg-in-room``, when something is first seen in the room).
    Log-probabilities are clipped to [-clip, 0] so the space is bounded (SB3 accepts it).

    An agent that reads images too (``rgb``/``depth``/``semantic`` in its ``needs``, e.g. ``fused``:
    objects x depth) is an image agent summed over the views seen: the belief is the normalised sum
    of its scores for every distinct view of the episode so far, each read with the objects seen so
    far (as ``roomenv bench`` sums a room's view scores); it changes at every new view. Each view is
    scored once for what has been seen when it is first shown, and again only when something new is seen."""

    #: beliefs kept for what was seen (a training run sees the same few object sets again and again)
    CACHE_SIZE = 4096

    def __init__(self, env: gym.Env, agent, objects_key: str = "seen_objects", clip: float = 30.0):
        gym.utils.RecordConstructorArgs.__init__(self, agent=agent, objects_key=objects_key, clip=clip)
        gym.ObservationWrapper.__init__(self, env)
        if objects_key not in env.observation_space.spaces:
            raise ConfigError(f"RoomBelief reads {objects_key!r}, which the env does not observe "
                              f"(it has {sorted(env.observation_space.spaces)})")
        if not callable(getattr(agent, "scores", None)):
            raise ConfigError(f"RoomBelief needs an agent with scores(observation), got {type(agent).__name__}")
        base = env.unwrapped
        for what, env_labels in (("object_vocabulary", base.object_vocabulary), ("room_labels", base.room_labels)):
            agent_labels = getattr(agent, what, None)
            if agent_labels is not None and tuple(agent_labels) != tuple(env_labels):
                raise ConfigError(
                    f"RoomBelief's agent {getattr(agent, 'name', type(agent).__name__)!r} has another {what} than the "
                    f"env ({len(agent_labels)} labels, label space {getattr(agent, 'label_space', '?')!r}, against "
                    f"{len(env_labels)}, {base.label_space!r}): build and fit it for this env's label space")
        self.agent, self.objects_key, self.clip = agent, objects_key, float(clip)
        needs = tuple(getattr(agent, "needs", ()))
        self.view_keys = tuple(k for k in IMAGE_KEYS if k in needs)
        #: what else the agent reads of the episode so far (e.g. ``seen_distance``): part of the cache key
        self.seen_keys = tuple(k for k in needs if k not in IMAGE_KEYS and k != "objects")
        missing = [k for k in (*self.view_keys, *self.seen_keys) if k not in env.observation_space.spaces]
        if missing:
            raise ConfigError(f"RoomBelief's agent reads {missing}, which the env does not observe: add them to "
                              "its obs_keys")
        n_labels = len(env.unwrapped.room_labels)
        self.observation_space = spaces.Dict({**env.observation_space.spaces,
                                              "belief": spaces.Box(-self.clip, 0.0, (n_labels,), np.float32)})
        self._cache: OrderedDict[tuple, np.ndarray] = OrderedDict()   # least recently used first
        self._views: dict[bytes, dict] = {}   # the episode's distinct views (image agents only)
        #: each view's scores with what had been seen when they were computed (``_seen_key``): a step
        #: that shows nothing new scores only its own view, if new, not every view again
        self._view_scores: dict[bytes, np.ndarray] = {}
        self._seen_key: tuple | None = None

    def reset(self, **kwargs):
        self._views, self._view_scores, self._seen_key = {}, {}, None
        return super().reset(**kwargs)

    def observation(self, observation):
        seen = np.asarray(observation[self.objects_key])
        agent = self.agent
        if self.view_keys:
            return {**observation, "belief": self._views_belief(agent, observation, seen)}
        key = (seen.tobytes(), *(np.asarray(observation[k]).tobytes() for k in self.seen_keys))
        if key in self._cache:
            self._cache.move_to_end(key)
        else:
            scores = agent.scores({**observation, "objects": seen})
            self._cache[key] = np.clip(np.asarray(scores, dtype=np.float32), -self.clip, 0.0)
            if len(self._cache) > self.CACHE_SIZE:
                self._cache.popitem(last=False)
        return {**observation, "belief": self._cache[key].copy()}

    def _views_belief(self, agent, observation, seen) -> np.ndarray:
        view = {k: np.asarray(observation[k]) for k in self.view_keys}
        digest = hashlib.sha1(b"".join(np.ascontiguousarray(view[k]).tobytes() for k in self.view_keys)).digest()
        self._views.setdefault(digest, view)   # a blocked step shows the same view: it counts once
        seen_so_far = {"objects": seen, **{k: observation[k] for k in self.seen_keys}}
        seen_key = (id(agent), *(np.asarray(v).tobytes() for v in seen_so_far.values()))
        if seen_key != self._seen_key:   # something new was seen: every view is read again with it
            self._view_scores, self._seen_key = {}, seen_key
        missing = [d for d in self._views if d not in self._view_scores]
        if missing:
            batch = [{**self._views[d], **seen_so_far} for d in missing]
            scores = agent.batch_scores(batch) if hasattr(agent, "batch_scores") else [agent.scores(o) for o in batch]
            self._view_scores.update(zip(missing, (np.asarray(s, dtype=np.float64) for s in scores)))
        total = np.sum([self._view_scores[d] for d in self._views], axis=0)
        total -= total.max()
        return np.clip(total - np.log(np.exp(total).sum()), -self.clip, 0.0).astype(np.float32)
