"""Run agents over a split's episodes and score them (image-wise and room-wise accuracy)."""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

import roomenv  # noqa: F401  (registers the envs)
from agents import agent_class, agent_options, make_agent
from agents.informativeness import Informativeness
from roomenv import labels
from eval.metrics import room_prediction, summarise
from eval.rooms_without_objects import split_rooms_without_objects
from eval.execution import ENV_ID, SerialExecutor
from eval.views import ViewExamples
from roomenv.cache import cache_dir
from roomenv.envs.base import ALL_KEYS, DEFAULT_KEYS, IMAGE_KEYS, VIEW_KEYS
from roomenv.errors import ConfigError, RoomenvError
from roomenv.rooms import DataSourceError, LabelsOutsideSpaceError

DEFAULT_HOLDOUT = ("chair", "sink", "toilet", "bed", "washing machine")
#: sources of object lists only (no mesh: nothing to render)
LANGUAGE_SOURCES = ("rooms-jsonl", "dsg")


class BenchmarkError(RoomenvError, ValueError):
    """A benchmark configuration that leaves nothing to train on or evaluate."""


@dataclass
class BenchConfig:
    """One benchmark run; each field is the ``roomenv bench`` flag of the same name (``--train-views``
    for ``train_views``), and a value out of range is refused when the config is made, by its flag.
    ``env_options`` (Python only) are more options of the rendered envs, e.g. ``{"antialias": True}``
    (README's options table; an unknown one is refused by the env)."""

    source: str = "builtin"           # the evaluation rooms' source (and the training rooms', by default)
    train: str | None = None          # rooms-jsonl: training file; mp3d: dataset directory; dsg: graph files
    eval: str | None = None           # rooms-jsonl: evaluation file; mp3d: dataset directory; dsg: graph files
    train_source: str | None = None   # train on another source than the evaluation one (default: source)
    object_names: str = "labels"      # rooms-jsonl evaluation file: "free" = free-text names, mapped
    train_object_names: str = "labels"   # the same for the training file
    train_split: str = "train"
    eval_split: str = "test"
    label_space: str = "nyuClass"
    train_label_space: str | None = None   # the paper's mpcat40 -> nyuClass transfer: train here
    agents: tuple[str, ...] = ("majority", "logreg", "statistical")
    views: int | None = None          # views per evaluation room (None: 25 with image agents, else 4)
    eval_stride: int | None = None    # every n-th sampled pose is an evaluation view (None: 4 / 1)
    train_views: int = 16             # views per training room for agents that train on images
    resolution: int = 224
    seed: int = 0
    holdout_objects: tuple[str, ...] = ()
    holdout_k: int = 3
    extra_train: str | None = None     # a room->object JSONL file of more training rooms
    extra_train_label_space: str | None = None   # its object label space (default: the training one)
    few_objects: int = 0               # > 0: evaluate each room on a random 1..N of its object labels
    agent_options: dict = field(default_factory=dict)
    progress: bool = True
    workers: int = 0                   # > 0: rendering and scoring as Ray tasks on this many workers
    ray_address: str | None = None     # join this Ray cluster (default: start Ray on this machine)
    env_options: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in ("views", "eval_stride", "train_views"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, int) and 1 <= value <= 100):
                raise ConfigError(f"--{name.replace('_', '-')} must be within 1..100, got {value}")
        if not isinstance(self.workers, int) or not 0 <= self.workers <= 10_000:
            raise ConfigError(f"--workers must be 0 (no Ray) or a positive number of workers, got {self.workers}")
        if self.ray_address and not self.workers:
            raise ConfigError("--ray-address needs --workers N (how many tasks to run at a time)")
        if not isinstance(self.resolution, int) or not 8 <= self.resolution <= 4096:
            raise ConfigError(f"--resolution must be within 8..4096 pixels, got {self.resolution}")
        if not isinstance(self.few_objects, int) or self.few_objects < 0:
            raise ConfigError(f"--few-objects must be 0 (off) or positive, got {self.few_objects}")
        if not isinstance(self.env_options, dict) or not all(isinstance(k, str) for k in self.env_options):
            raise ConfigError(f"env_options must be a dict of env option names to values, got {self.env_options!r}")


def view_settings(config: BenchConfig, image_agents: bool) -> tuple[int, int]:
    """(views per evaluation room, pose stride): the paper's every fourth of the sampled poses (up
    to 25 views) when an agent reads images; 4 views otherwise (language agents score one)."""
    views = config.views if config.views is not None else (25 if image_agents else 4)
    stride = config.eval_stride if config.eval_stride is not None else (4 if image_agents else 1)
    return views, stride


def env_source(config: BenchConfig, which: str) -> str:
    return (config.train_source or config.source) if which == "train" else config.source


def make_env(config: BenchConfig, which: str, view_keys=()):
    """The train or eval env of a benchmark; ``view_keys``: the per-view keys its image agents read."""
    return gym.make(ENV_ID, **env_kwargs(config, which, view_keys))


def env_kwargs(config: BenchConfig, which: str, view_keys=()) -> dict:
    """The keyword arguments of the train or eval env (workers build the same env from them)."""
    path = config.train if which == "train" else config.eval
    split = config.train_split if which == "train" else config.eval_split
    space = (config.train_label_space or config.label_space) if which == "train" else config.label_space
    source = env_source(config, which)
    kwargs = dict(source=source, split=split, label_space=space, progress=config.progress,
                  object_names=config.train_object_names if which == "train" else config.object_names)
    if source != "builtin":
        kwargs["data_path"] = path
    if source not in LANGUAGE_SOURCES:   # rendered sources (mp3d scenes without meshes run language-only)
        views, stride = (config.train_views, 1) if which == "train" else view_settings(config, bool(view_keys))
        kwargs.update(resolution=config.resolution, views_per_room=views, view_stride=stride,
                      view_cache=str(cache_dir("views")), **config.env_options)
        if view_keys:
            kwargs["obs_keys"] = tuple(dict.fromkeys([*DEFAULT_KEYS, *view_keys]))
    return kwargs


def training_examples(env) -> list[tuple[dict, int]]:
    base = env.unwrapped
    return [(base.language_observation(i), base.room_labels.index(r.label)) for i, r in enumerate(base.records)]


def training_views(executor, env, config: BenchConfig, view_keys, rooms: list[tuple[int, dict, int]]) -> ViewExamples:
    """The views of the training rooms for agents that train on images (rendered once into the
    view cache here, streamed from it when an agent trains)."""
    counts = executor.render_views(env, env_kwargs(config, "train", view_keys), [index for index, _, _ in rooms])
    return ViewExamples(env, rooms, counts)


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
    try:
        env = gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=config.extra_train, label_space=space,
                       progress=config.progress)
    except LabelsOutsideSpaceError as error:
        if config.extra_train_label_space is not None:
            raise
        raise DataSourceError(f"{error}; or, if {config.extra_train} lists another label space's objects, name it "
                              "with extra_train_label_space (--extra-train-label-space)") from None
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
    label leave the training set (the mask of training rooms kept); only such rooms are evaluated."""
    names = lambda obs: [vocabulary[i] for i in np.flatnonzero(obs["objects"])]  # noqa: E731
    info = Informativeness.from_examples([(names(o), y) for o, y in train], vocabulary, n_rooms)
    held = set(labels_to_hold)
    touches = lambda obs: bool(held & set(info.select(names(obs), k)))  # noqa: E731
    return [not touches(o) for o, _ in train], [e for e in episodes if touches(e["obs"])]


def few_objects(episodes, max_objects: int, seed: int):
    """Each room keeps a seeded random 1..``max_objects`` of its distinct object labels, the same in
    all its views (object lists only; images are unchanged). Matterport3D test rooms can have one to
    three objects while the shared train/val lists hold only rooms with at least four."""
    rng = np.random.default_rng(seed)
    out = []
    for episode in episodes:
        obs = dict(episode["obs"])
        if "objects" in obs:
            present = np.flatnonzero(obs["objects"])
        else:
            present = np.unique(np.asarray(obs["object_labels"])[np.asarray(obs["object_mask"]).astype(bool)])
        size = min(len(present), int(rng.integers(1, max_objects + 1)))
        kept = rng.choice(present, size=size, replace=False) if size else present
        if "objects" in obs:
            hot = np.zeros_like(obs["objects"])
            hot[kept] = 1
            obs["objects"] = hot
        if "object_mask" in obs:
            mask = np.asarray(obs["object_mask"]).astype(bool) & np.isin(obs["object_labels"], kept)
            obs["object_mask"] = mask.astype(np.asarray(obs["object_mask"]).dtype)
        out.append({**episode, "obs": obs})
    return out


def refuse_active_only(classes: dict):
    """Agents that read what only the active env observes (``seen_distance``) cannot be benchmarked."""
    active_only = {n: sorted(set(c.needs) - set(ALL_KEYS)) for n, c in classes.items() if set(c.needs) - set(ALL_KEYS)}
    if active_only:
        raise BenchmarkError(f"agents {sorted(active_only)} read {sorted(set().union(*active_only.values()))}, which "
                             "only RoomClassifyActive-v0 observes: they are beliefs for roomenv policy (--belief NAME)")


def run_benchmark(config: BenchConfig) -> dict:
    """sources -> training rooms (and views) / evaluation episodes -> transforms -> agents -> scores."""
    classes = {name: agent_class(name) for name in config.agents}
    refuse_active_only(classes)
    view_keys = sorted({k for c in classes.values() for k in c.needs if k in VIEW_KEYS})
    flat = [s for s in dict.fromkeys([config.source, env_source(config, "train")]) if s in LANGUAGE_SOURCES]
    if view_keys and flat:
        readers = [n for n, c in classes.items() if set(c.needs) & set(VIEW_KEYS)]
        raise BenchmarkError(f"agents {readers} read views ({view_keys}), but source {flat[0]!r} has only object "
                             "lists; use --source builtin or mp3d")
    executor = make_executor(config)
    try:
        return benchmark_pipeline(config, view_keys, executor)
    finally:
        executor.close()


def benchmark_pipeline(config: BenchConfig, view_keys: list[str], executor) -> dict:
    train_env, eval_env = make_env(config, "train", view_keys), make_env(config, "eval", view_keys)
    base = eval_env.unwrapped
    train_vocabulary = train_env.unwrapped.object_vocabulary
    vocabulary = joint_vocabulary(base.object_vocabulary, train_vocabulary)
    train = [(translate_observation(o, train_vocabulary, vocabulary), y) for o, y in training_examples(train_env)]
    train_index = list(range(len(train)))
    if config.extra_train:
        extra = extra_training_examples(config, config.train_label_space or config.label_space, vocabulary, train)
        train, train_index = train + extra, train_index + [None] * len(extra)
    quiet = {} if config.progress else {"progress": False}
    agents = {name: make_agent(name, base.room_labels, vocabulary, base.label_space, seed=config.seed,
                               **{**(quiet if "progress" in agent_options(name) else {}),
                                  **config.agent_options.get(name, {})})
              for name in config.agents}
    episodes = executor.collect_episodes(eval_env, env_kwargs(config, "eval", view_keys), bool(view_keys))
    for episode in episodes:
        episode["obs"] = translate_observation(episode["obs"], base.object_vocabulary, vocabulary)
    if config.holdout_objects:
        keep, episodes = holdout_filter(train, episodes, config.holdout_objects, config.holdout_k,
                                        vocabulary, len(base.room_labels))
        train, train_index = [x for x, k in zip(train, keep) if k], [i for i, k in zip(train_index, keep) if k]
    if config.few_objects:
        episodes = few_objects(episodes, config.few_objects, config.seed)
    without_objects = []
    if not view_keys:   # object-list agents cannot classify a room with no objects
        episodes, without_objects = split_rooms_without_objects(episodes, base.room_labels)
    if not episodes:
        raise BenchmarkError("no room left to evaluate" + (
            f": no evaluation room's {config.holdout_k} most informative objects include "
            f"{list(config.holdout_objects)}" if config.holdout_objects else ""))
    if not train and any(a.trainable for a in agents.values()):
        raise BenchmarkError("no training room left for the trainable agents "
                             f"{[n for n, a in agents.items() if a.trainable]}")
    views = None
    if any(a.trainable and trains_on_views(a) for a in agents.values()):
        views = training_views(executor, train_env, config, view_keys,
                               [(i, o, y) for (o, y), i in zip(train, train_index) if i is not None])
    scoring = (executor, eval_env, env_kwargs(config, "eval", view_keys))
    results = {name: score_agent(agent, train, views, episodes, base.room_labels, scoring)
               for name, agent in agents.items()}
    names = {which: env.unwrapped.name_report.to_dict() for which, env in (("train", train_env), ("eval", eval_env))
             if env.unwrapped.name_report}
    train_env.close()
    eval_env.close()
    return {"config": _config_dict(config), "room_labels": list(base.room_labels), "agents": results,
            "rooms": [evaluated_room(e, base.room_labels, vocabulary) for e in episodes],
            "rooms_without_objects": without_objects, "n_rooms_without_objects": len(without_objects),
            **({"object_names": names} if names else {})}


def trains_on_views(agent) -> bool:
    """Image agents train on views unless they say they train on whole rooms (``trains_on``)."""
    if agent.trains_on is not None:
        return agent.trains_on == "views"
    return bool(set(agent.needs) & set(IMAGE_KEYS))


def make_executor(config: BenchConfig):
    """Serial in this process, or Ray tasks with ``config.workers`` (Ray is imported only then)."""
    if not config.workers:
        return SerialExecutor(config.progress)
    from eval.ray_executor import RayExecutor

    return RayExecutor(config.workers, config.ray_address, config.progress)


def score_agent(agent, train, views, episodes, room_labels, scoring) -> dict:
    """Fit (on rooms or on views), then score every view of every episode (``scoring``: the
    executor, the eval env and its keyword arguments); room-wise accuracy sums a room's view scores."""
    executor, env, kwargs = scoring
    start = time.perf_counter()
    if agent.trainable:
        agent.fit(views if trains_on_views(agent) else train)
    fit_seconds = time.perf_counter() - start
    reads_views = bool(set(agent.needs) & set(VIEW_KEYS))
    scores, seconds, n_images = executor.score(agent, env, kwargs, episodes, reads_views)
    rooms = [{"label": e["label"], "labels": e.get("labels", [e["label"]]), "view_scores": s}
             for e, s in zip(episodes, scores)]
    summary = summarise(rooms, room_labels)
    summary["rooms"] = [room_answer(episode, room, room_labels) for episode, room in zip(episodes, rooms)]
    summary.update(seconds_per_room=seconds / max(1, len(rooms)), fit_seconds=fit_seconds,
                   n_train_rooms=len(train))
    if reads_views:
        summary["seconds_per_image"] = seconds / max(1, n_images)
    return summary


def evaluated_room(episode: dict, room_labels, vocabulary) -> dict:
    """One evaluated room in results.json: where it is, its right answers, its object labels."""
    obs = episode["obs"]
    if "objects" in obs:
        objects = [vocabulary[i] for i in np.flatnonzero(obs["objects"])]
    else:
        objects = sorted({vocabulary[i] for i, m in zip(obs.get("object_labels", ()), obs.get("object_mask", ())) if m})
    return {"scene_id": episode["scene_id"], "room_id": episode["room_id"],
            "labels": [room_labels[i] for i in episode["labels"]], "objects": objects,
            **({"poses": episode["poses"]} if episode.get("poses") else {})}


def room_answer(episode: dict, room: dict, room_labels) -> dict:
    """One room's line in results.json: where it is, its right answers, the agent's answer."""
    answer = room_prediction(room["view_scores"])
    return {"scene_id": episode["scene_id"], "room_id": episode["room_id"],
            "labels": [room_labels[i] for i in room["labels"]], "answer": room_labels[answer],
            "correct": answer in room["labels"]}


def _config_dict(config: BenchConfig) -> dict:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in config.__dict__.items()}
