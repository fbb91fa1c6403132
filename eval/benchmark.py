"""Run agents over a split's episodes and score them (image-wise and room-wise accuracy)."""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

import roomenv  # noqa: F401  (registers the envs)
from agents import make_agent
from agents.informativeness import Informativeness
from roomenv import labels
from eval.metrics import summarise
from roomenv.errors import RoomenvError

IMAGE_KEYS = {"rgb", "depth", "semantic"}
DEFAULT_HOLDOUT = ("chair", "sink", "toilet", "bed", "washing machine")


class BenchmarkError(RoomenvError, ValueError):
    """A benchmark configuration that leaves nothing to train on or evaluate."""


@dataclass
class BenchConfig:
    source: str = "builtin"
    train: str | None = None          # rooms-jsonl: training file; mp3d: dataset directory
    eval: str | None = None           # rooms-jsonl: evaluation file; mp3d: dataset directory
    train_split: str = "train"
    eval_split: str = "test"
    label_space: str = "nyuClass"
    train_label_space: str | None = None   # the paper's mpcat40 -> nyuClass transfer: train here
    agents: tuple[str, ...] = ("majority", "logreg", "statistical")
    views: int = 4
    resolution: int = 224
    seed: int = 0
    holdout_objects: tuple[str, ...] = ()
    holdout_k: int = 3
    extra_train: str | None = None     # a room->object JSONL file of more training rooms
    extra_train_label_space: str | None = None   # its object label space (default: the training one)
    few_objects: int = 0               # > 0: evaluate each room on a random 1..N of its object labels
    agent_options: dict = field(default_factory=dict)
    progress: bool = True


def make_env(config: BenchConfig, which: str):
    path = config.train if which == "train" else config.eval
    split = config.train_split if which == "train" else config.eval_split
    space = (config.train_label_space or config.label_space) if which == "train" else config.label_space
    kwargs = dict(source=config.source, split=split, label_space=space, progress=config.progress)
    if config.source != "builtin":
        kwargs["data_path"] = path
    if config.source != "rooms-jsonl":
        kwargs.update(resolution=config.resolution, views_per_room=config.views)
    return gym.make("RoomClassify-v0", **kwargs)


def training_examples(env) -> list[tuple[dict, int]]:
    base = env.unwrapped
    return [(base.language_observation(i), base.room_labels.index(r.label)) for i, r in enumerate(base.records)]


def collect_episodes(env, need_images: bool, progress: bool) -> list[dict]:
    """Every room of the split once: its label and the observation of each view."""
    base = env.unwrapped
    episodes = []
    for index in tqdm(range(len(base.records)), desc="episodes", disable=not progress):
        obs, info = env.reset(seed=None if index else 0, options={"episode_index": index})
        views = [obs]
        if need_images:
            terminated = False
            while not terminated:
                obs, _, terminated, _, _ = env.step(0)
                if not terminated:
                    views.append(obs)
        else:
            views *= info["n_views"]   # language agents score every view the same
        episodes.append({"label": info["label_index"], "scene_id": info["scene_id"],
                         "room_id": info["room_id"], "views": views})
    return episodes


def joint_vocabulary(eval_vocabulary, train_vocabulary) -> tuple[str, ...]:
    """The evaluation labels, then training-only labels: agents see one vocabulary for both."""
    known = set(eval_vocabulary)
    return tuple(eval_vocabulary) + tuple(n for n in train_vocabulary if n not in known)


def translate_observation(obs: dict, vocabulary, joint: tuple[str, ...],
                          rename: dict[str, str | None] | None = None) -> dict:
    """Re-index an observation's object labels from ``vocabulary`` into ``joint`` by name, after
    ``rename`` (name -> name, or None to drop) where given; names ``joint`` lacks are dropped.
    The observation itself when nothing changes."""
    if rename is None and tuple(vocabulary) == tuple(joint):
        return obs
    index = {name: i for i, name in enumerate(joint)}
    names = [rename.get(n) for n in vocabulary] if rename is not None else list(vocabulary)
    mapping = np.array([index.get(n, -1) if n is not None else -1 for n in names] + [-1])  # -1: padding
    obs = dict(obs)
    if "objects" in obs:
        hot = np.zeros(len(joint), dtype=np.asarray(obs["objects"]).dtype)
        targets = mapping[np.flatnonzero(obs["objects"])]
        hot[targets[targets >= 0]] = 1
        obs["objects"] = hot
    if "object_labels" in obs:
        obs["object_labels"] = mapping[np.asarray(obs["object_labels"])]
        if "object_mask" in obs:
            mask = np.asarray(obs["object_mask"])
            obs["object_mask"] = np.where(obs["object_labels"] >= 0, mask, 0).astype(mask.dtype)
    return obs


def extra_training_examples(config: "BenchConfig", train_space: str, vocabulary, existing) -> list:
    """Rooms of ``config.extra_train`` (a room->object JSONL file) as training examples in the
    training label space (nyuClass rooms become mpcat40 rooms through Matterport's category
    mapping). Each training room absorbs one equal extra room (same label, same object set: most
    likely the same Matterport3D region listed in both label spaces); extra rooms left with no
    object are skipped."""
    space = config.extra_train_label_space or train_space
    rename = labels.label_conversion(space, train_space)
    env = gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=config.extra_train, label_space=space,
                   progress=config.progress)
    extra_vocabulary = env.unwrapped.object_vocabulary
    examples = [(translate_observation(o, extra_vocabulary, vocabulary, rename), y) for o, y in training_examples(env)]
    env.close()
    key = lambda obs, y: (y, tuple(np.flatnonzero(obs["objects"])))  # noqa: E731
    unmatched = Counter(key(o, y) for o, y in existing)
    kept = []
    for obs, y in examples:
        if not obs["objects"].any():
            continue
        if unmatched[key(obs, y)] > 0:   # most likely the same region, listed in both files
            unmatched[key(obs, y)] -= 1
            continue
        kept.append((obs, y))
    return kept


def holdout_filter(train, episodes, labels_to_hold, k, vocabulary, n_rooms: int):
    """The paper's generalisation split: rooms whose k most informative objects include a held-out
    label leave the training set; only such rooms are evaluated."""
    names = lambda obs: [vocabulary[i] for i in np.flatnonzero(obs["objects"])]  # noqa: E731
    info = Informativeness.from_examples([(names(o), y) for o, y in train], vocabulary, n_rooms)
    held = set(labels_to_hold)
    touches = lambda obs: bool(held & set(info.select(names(obs), k)))  # noqa: E731
    return [(o, y) for o, y in train if not touches(o)], [e for e in episodes if touches(e["views"][0])]


def few_objects(episodes, max_objects: int, seed: int):
    """Each room keeps a seeded random 1..``max_objects`` of its distinct object labels, the same in
    all its views (object lists only; images are unchanged). Matterport3D test rooms can have one to
    three objects while the shared train/val lists hold only rooms with at least four."""
    rng = np.random.default_rng(seed)
    out = []
    for episode in episodes:
        first = episode["views"][0]
        if "objects" in first:
            present = np.flatnonzero(first["objects"])
        else:
            present = np.unique(np.asarray(first["object_labels"])[np.asarray(first["object_mask"]).astype(bool)])
        size = min(len(present), int(rng.integers(1, max_objects + 1)))
        kept = rng.choice(present, size=size, replace=False) if size else present
        views = []
        for obs in episode["views"]:
            obs = dict(obs)
            if "objects" in obs:
                hot = np.zeros_like(obs["objects"])
                hot[kept] = 1
                obs["objects"] = hot
            if "object_mask" in obs:
                mask = np.asarray(obs["object_mask"]).astype(bool) & np.isin(obs["object_labels"], kept)
                obs["object_mask"] = mask.astype(np.asarray(obs["object_mask"]).dtype)
            views.append(obs)
        out.append({**episode, "views": views})
    return out


def run_benchmark(config: BenchConfig) -> dict:
    train_env, eval_env = make_env(config, "train"), make_env(config, "eval")
    base = eval_env.unwrapped
    train = training_examples(train_env)
    train_vocabulary = train_env.unwrapped.object_vocabulary
    vocabulary = joint_vocabulary(base.object_vocabulary, train_vocabulary)
    train = [(translate_observation(o, train_vocabulary, vocabulary), y) for o, y in train]
    train_env.close()
    if config.extra_train:
        train_space = config.train_label_space or config.label_space
        train += extra_training_examples(config, train_space, vocabulary, train)
    agents = {name: make_agent(name, base.room_labels, vocabulary, base.label_space,
                               seed=config.seed, **config.agent_options.get(name, {}))
              for name in config.agents}
    need_images = any(set(a.needs) & IMAGE_KEYS for a in agents.values())
    episodes = collect_episodes(eval_env, need_images, config.progress)
    eval_env.close()
    for episode in episodes:
        episode["views"] = [translate_observation(v, base.object_vocabulary, vocabulary) for v in episode["views"]]
    if config.holdout_objects:
        train, episodes = holdout_filter(train, episodes, config.holdout_objects, config.holdout_k,
                                         vocabulary, len(base.room_labels))
    if config.few_objects:
        episodes = few_objects(episodes, config.few_objects, config.seed)
    if not episodes:
        raise BenchmarkError("no room left to evaluate" + (
            f": no evaluation room's {config.holdout_k} most informative objects include "
            f"{list(config.holdout_objects)}" if config.holdout_objects else ""))
    if not train and any(a.trainable for a in agents.values()):
        raise BenchmarkError("no training room left for the trainable agents "
                             f"{[n for n, a in agents.items() if a.trainable]}")
    results = {}
    for name, agent in agents.items():
        start = time.perf_counter()
        if agent.trainable:
            agent.fit(train)
        fit_seconds = time.perf_counter() - start
        rooms, seconds = [], 0.0
        for episode in tqdm(episodes, desc=name, disable=not config.progress):
            start = time.perf_counter()
            agent.reset()
            if set(agent.needs) & IMAGE_KEYS:
                scores = np.stack([agent.scores(obs) for obs in episode["views"]])
            else:   # a language agent sees the same objects in every view of a room
                scores = np.tile(agent.scores(episode["views"][0]), (len(episode["views"]), 1))
            seconds += time.perf_counter() - start
            rooms.append({"label": episode["label"], "view_scores": scores})
        summary = summarise(rooms, base.room_labels)
        summary.update(seconds_per_room=seconds / max(1, len(rooms)), fit_seconds=fit_seconds,
                       n_train_rooms=len(train))
        results[name] = summary
    return {"config": _config_dict(config), "room_labels": list(base.room_labels), "agents": results}


def _config_dict(config: BenchConfig) -> dict:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in config.__dict__.items()}
