"""Evaluate active-view-selection policies on ``RoomClassifyActive-v0``: every policy on the same
rooms and start poses (each room of the split from ``starts`` seeded start poses), with per-episode
records, the accuracy the belief would have if the agent answered after t steps (the "anytime"
curve), a plot of accuracy against steps, and top-down trajectory pictures."""

from __future__ import annotations

import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

import roomenv  # noqa: F401  (registers the envs)
from agents import agent_options, check_options, make_agent
from agents.policies import POLICY_ENV, RotatePolicy
from agents.policy_run import PolicyRun
from agents.ppo import PPOPolicy, load_model
from eval.output import atomic_path
from roomenv.envs.base import IMAGE_KEYS
from roomenv.errors import ConfigError
from roomenv.wrappers import SEEN_KEYS, RoomBelief, belief_seen_keys

ENV_ID = "RoomClassifyActive-v0"


def make_active_env(split: str, belief_agent, rgb: bool = False, **kwargs):
    """The active env of a split, wrapped in :class:`RoomBelief`; ``depth`` for the policies that
    judge free space by it (rendered in the same pass), ``rgb`` only when a policy reads it."""
    rgb = rgb or "rgb" in getattr(belief_agent, "needs", ())
    keys = ("visible_objects", "seen_objects", "steps", "depth") + (("rgb",) if rgb else ()) + \
        belief_seen_keys(belief_agent)
    env = gym.make(ENV_ID, split=split, obs_keys=keys, **{**POLICY_ENV, **kwargs})
    return RoomBelief(env, belief_agent)


#: what the belief's classifier is trained on: "views" (what one turn in place shows from a few start
#: poses in each training room, step by step: the partial views a policy sees) or "rooms" (whole rooms)
BELIEF_DATA = ("views", "rooms")
#: the belief ``roomenv policy train`` and ``policy eval`` train unless --belief names another: the
#: in-room objects x depth (``fused`` over ``logreg-in-room``'s labels, C = 0.1, depth weight 1), the
#: best belief that trains within the 30-minute budget (docs/results.md, "Active view selection")
DEFAULT_BELIEF = ("fused", {"objects": "logreg-in-room", "object_C": 0.1, "depth_weight": 1})
#: options an agent gets as a belief on partial views unless given: logreg's C = 0.1 chosen on the val
#: rooms (rotate's accuracy after t = 0..12 turns averaged: C = 0.03 / 0.1 / 0.3 / 1 gave 49.8 / 50.1 /
#: 49.2 / 47.0%)
BELIEF_OPTIONS = {"logreg": {"C": 0.1}}
#: start poses per training room for the "views" data, and the first reset seed (evaluation uses 0, 1, ...)
VIEW_STARTS, VIEW_SEED = 3, 100
#: start poses per room of the belief's extra houses (``houses``): 400 generated houses hold 18 times
#: the train split's rooms, so 2 starts there keep the fit near 100,000 views (20-25 min on 2 cores)
HOUSE_VIEW_STARTS = 2


def fit_belief_agent(name: str | None = None, split: str = "train", data: str = "views", progress: bool = True,
                     view_env: dict | None = None, houses: str | Path | None = None, **options):
    """The frozen classifier of the belief: an agent of ``agents/`` that reads ``objects``, trained on
    ``split``'s partial views (``data="views"``, see :func:`partial_view_examples`, rendered with the
    active env's ``view_env`` settings) or on its whole rooms' objects (``data="rooms"``), and on those
    of every room in ``houses`` too where given (a directory of houses in Matterport3D's layout, such
    as ``roomenv houses generate`` writes). Without a name, :data:`DEFAULT_BELIEF` with its options."""
    if name is None:
        name, options = DEFAULT_BELIEF[0], {**DEFAULT_BELIEF[1], **options}
    new_agent, examples = _belief_setup(name, split, data, progress, view_env, options, houses)
    agent = new_agent()
    if agent.trainable:
        agent.fit(examples if isinstance(examples, PartialViews) else [example for _, example in examples])
    return agent


def house_source(houses: str | Path) -> dict:
    """The env keywords that read the houses in directory ``houses`` (all of them: split "all")."""
    return {"source": "mp3d", "data_path": str(Path(houses).resolve())}


def _belief_setup(name: str, split: str, data: str, progress: bool, view_env: dict | None, options: dict,
                  houses: str | Path | None = None):
    """(a maker of fresh belief agents, the training examples as (scene id, example) pairs): of
    ``split``'s rooms, and of every room in ``houses`` where given."""
    if data not in BELIEF_DATA:
        raise ConfigError(f"belief data must be one of {', '.join(BELIEF_DATA)}, got {data!r}")
    check_options(name, options)   # an unknown agent or option fails here, before the houses are generated
    if data == "views":
        options = {**BELIEF_OPTIONS.get(name, {}), **options}
    rooms = gym.make("RoomClassify-v0", split=split, obs_keys=("objects",), progress=progress)
    base = rooms.unwrapped
    label_spaces = (base.room_labels, base.object_vocabulary, base.label_space)
    if houses is not None:
        _check_house_labels(houses, split, label_spaces)

    quiet = {} if progress or "progress" not in agent_options(name) else {"progress": False}

    def new_agent():
        return make_agent(name, *label_spaces, **{**quiet, **options})

    try:
        agent = new_agent()
        view_keys = belief_view_keys(agent, name)
        seen_keys = belief_seen_keys(agent)
        if (view_keys or seen_keys) and data != "views":
            raise ConfigError(f"the belief {name!r} reads {list(view_keys or seen_keys)}: it trains on partial views "
                              "(belief data 'views'), not on whole rooms' objects")
        if not agent.trainable:
            examples = []
        elif data == "rooms":
            examples = _whole_rooms(rooms)
            if houses is not None:
                extra = gym.make("RoomClassify-v0", split="all", obs_keys=("objects",), progress=False,
                                 **house_source(houses))
                examples += _whole_rooms(extra)
                extra.close()
        elif view_keys:   # views are rendered again on each pass, never all held in memory
            examples = PartialViews(split, (*view_keys, *seen_keys), progress=progress, houses=houses,
                                    **(view_env or {}))
        else:
            examples = partial_view_examples(split, progress=progress, with_scenes=True, keys=seen_keys,
                                             houses=houses, **(view_env or {}))
    finally:
        rooms.close()
    return new_agent, examples


def _sources(split: str, houses, env_kwargs: dict, starts: int = VIEW_STARTS) -> list[tuple[str, dict, int]]:
    """(split, env keywords, start poses per room) of each set of rooms a belief trains on: ``split``
    (``starts``), then ``houses`` (:data:`HOUSE_VIEW_STARTS`, or ``starts`` if fewer)."""
    return [(split, env_kwargs, starts)] + ([("all", {**env_kwargs, **house_source(houses)},
                                              min(starts, HOUSE_VIEW_STARTS))] if houses is not None else [])


def _check_house_labels(houses, split: str, label_spaces: tuple):
    """The houses' room labels and object vocabulary must be ``split``'s (one belief reads both)."""
    env = gym.make("RoomClassify-v0", split="all", obs_keys=("objects",), progress=False, **house_source(houses))
    base = env.unwrapped
    env.close()
    if (base.room_labels, base.object_vocabulary, base.label_space) != label_spaces:
        raise ConfigError(f"the belief's houses {houses} have other room labels or objects than split {split!r} "
                          f"({len(base.room_labels)} room labels, {len(base.object_vocabulary)} objects, label "
                          f"space {base.label_space!r}): they cannot train one belief")


def _whole_rooms(rooms) -> list:
    """(scene id, (the room's objects, its label index)) for every room of a ``RoomClassify-v0`` env."""
    base = rooms.unwrapped
    return [(r.scene_id, (base.language_observation(i), base.room_labels.index(r.label)))
            for i, r in enumerate(base.records)]


def belief_view_keys(agent, name: str) -> tuple[str, ...]:
    """The per-view keys a belief's agent reads besides what has been seen (``objects``, optionally
    :data:`SEEN_KEYS`); an agent that reads anything else (object positions, whole-room lists)
    cannot be a belief."""
    other = sorted(set(agent.needs) - {"objects", *SEEN_KEYS, *IMAGE_KEYS})
    if "objects" not in agent.needs or other:
        raise ConfigError(f"the belief's agent reads what has been seen ('objects', optionally "
                          f"{', '.join(SEEN_KEYS)}, and the views: {', '.join(IMAGE_KEYS)}); {name!r} reads "
                          f"{list(agent.needs)}")
    return tuple(k for k in IMAGE_KEYS if k in agent.needs)


def partial_view_examples(split: str, starts: int = VIEW_STARTS, seed: int = VIEW_SEED, progress: bool = True,
                          with_scenes: bool = False, keys=(), houses: str | Path | None = None, **env_kwargs) -> list:
    """Training examples of what a policy sees: in every room of ``split``, from ``starts`` start
    poses (reset seeds ``seed``, ``seed + 1``, ...), a turn in place through 360 degrees; each
    step's ``seen_objects`` (the union so far, the first view included) is one example
    ``({"objects": seen}, label)`` (``(scene_id, example)`` with ``with_scenes``; :class:`PartialViews`
    adds each step's view; ``keys``, e.g. ``("seen_distance",)``, adds those keys of the step's
    observation). A classifier trained on whole rooms is over-confident and wrong on the one or two
    objects of a first view; this is the distribution the belief is asked about. ``houses``: the
    rooms of the houses in that directory too (from :data:`HOUSE_VIEW_STARTS` start poses)."""
    examples = [example for source, kwargs, n in _sources(split, houses, env_kwargs, starts)
                for example in _turns_in_place(source, n, seed, progress, tuple(keys), kwargs)]
    return examples if with_scenes else [example for _, example in examples]


class PartialViews:
    """:func:`partial_view_examples` with each step's ``view_keys`` (e.g. ``depth``) in its example,
    re-iterable and rendered again on each pass, never held in memory (3 starts x 13 steps x 201
    train rooms = 7,839 views: 0.5 GB of 128 x 128 depth alone)."""

    def __init__(self, split: str, view_keys, starts: int = VIEW_STARTS, seed: int = VIEW_SEED,
                 progress: bool = True, houses: str | Path | None = None, **env_kwargs):
        self.view_keys, self.seed, self.progress = tuple(view_keys), seed, progress
        self.sources = _sources(split, houses, env_kwargs, starts)
        self.n_examples = 0
        for source, kwargs, n in self.sources:
            env = _turning_env(source, (), kwargs)
            self.n_examples += len(episode_plan(env, n, seed)) * (_full_turn(env) + 1)
            env.close()

    def __len__(self) -> int:
        return self.n_examples

    def __iter__(self):
        for source, kwargs, n in self.sources:
            for _, example in _turns_in_place(source, n, self.seed, self.progress, self.view_keys, kwargs):
                yield example


#: steps the env that records the belief's turns allows: a full turn at the smallest turn the env
#: takes (1 degree), whatever ``max_steps`` the policies' env has
TURNING_MAX_STEPS = 361


def _turning_env(split: str, view_keys, env_kwargs: dict):
    return gym.make(ENV_ID, split=split, obs_keys=("seen_objects", *view_keys),
                    **{**POLICY_ENV, "progress": False, **env_kwargs, "max_steps": TURNING_MAX_STEPS})


def _full_turn(env) -> int:
    return RotatePolicy(env).budget


def _turns_in_place(split: str, starts: int, seed: int, progress: bool, view_keys, env_kwargs: dict):
    """(scene id, ({"objects": seen, **view}, label)) for each step of a turn in place from each start."""
    env = _turning_env(split, view_keys, env_kwargs)
    turns = _full_turn(env)

    def example(obs, label):
        return {"objects": obs["seen_objects"].copy(), **{k: obs[k] for k in view_keys}}, label

    try:
        for index, reset_seed in tqdm(episode_plan(env, starts, seed), desc=f"belief views ({split})",
                                      disable=not progress):
            obs, info = env.reset(seed=reset_seed, options={"episode_index": index})
            label, scene = info["label_indices"][0], env.unwrapped.record.scene_id
            yield scene, example(obs, label)
            for _ in range(turns):
                obs, *_ = env.step(1)   # turn left
                yield scene, example(obs, label)
    finally:
        env.close()


def episode_plan(env, starts: int, seed: int, rooms: int | None = None) -> list[tuple[int, int]]:
    """(episode index, reset seed) of every evaluation episode: each room (the first ``rooms`` of the
    split's order, if given), ``starts`` start poses."""
    n_rooms = len(env.unwrapped.records) if rooms is None else min(rooms, len(env.unwrapped.records))
    return [(index, seed + k) for k in range(starts) for index in range(n_rooms)]


def run_episode(env, policy, index: int, seed: int) -> dict:
    """One episode; ``belief_correct[t]``: whether the belief's argmax after t steps is right."""
    obs, info = env.reset(seed=seed, options={"episode_index": index})
    policy.reset()
    labels = set(info["label_indices"])
    belief_correct = [int(np.argmax(obs["belief"])) in labels]
    total, done, answer = 0.0, False, None
    while not done:
        action = int(policy.act(obs))
        obs, reward, terminated, truncated, step_info = env.step(action)
        total += reward
        done = terminated or truncated
        if terminated:
            answer = step_info["answer"]
        else:
            belief_correct.append(int(np.argmax(obs["belief"])) in labels)
    base = env.unwrapped
    return {"scene_id": info["scene_id"], "room_id": info["room_id"], "seed": seed, "labels": info["labels"],
            "answer": None if answer is None else base.room_labels[answer],
            "correct": bool(answer is not None and answer in labels), "steps": int(step_info["steps"]),
            "return": round(float(total), 6), "belief_correct": belief_correct,
            "trajectory": [[round(p.x, 4), round(p.y, 4), round(p.yaw, 4)] for p in base.trajectory]}


def evaluate_policy(env, policy, plan, progress: bool = True, desc: str | None = None) -> dict:
    episodes = [run_episode(env, policy, index, seed)
                for index, seed in tqdm(plan, desc=desc or policy.name, disable=not progress)]
    return {**episode_summary(episodes), "anytime_accuracy": anytime_accuracy(episodes), "episodes": episodes}


def episode_summary(episodes: list[dict]) -> dict:
    """Accuracy, mean steps, mean return and the number of ``episodes`` (results.json's rows)."""
    return {"accuracy": float(np.mean([e["correct"] for e in episodes])),
            "mean_steps": float(np.mean([e["steps"] for e in episodes])),
            "mean_return": float(np.mean([e["return"] for e in episodes])), "n_episodes": len(episodes)}


def anytime_accuracy(episodes: list[dict]) -> list[float]:
    """Accuracy of the belief's argmax after t = 0, 1, ... steps (an episode that ended keeps its
    last belief), up to the longest episode."""
    length = max(len(e["belief_correct"]) for e in episodes)
    return [float(np.mean([e["belief_correct"][min(t, len(e["belief_correct"]) - 1)] for e in episodes]))
            for t in range(length)]


def short_name(policy: str) -> str:
    """A policy's name for plots: a model path as its folder/file ("run1/model")."""
    if policy.endswith(".zip"):
        path = Path(policy)
        return f"{path.parent.name}/{path.stem}" if path.parent.name else path.stem
    return policy


def plot_accuracy_vs_steps(results: dict, path: Path) -> Path:
    """Each policy's anytime curve (belief accuracy after t steps) and its (mean steps, accuracy) point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 4.5))
    for i, (name, row) in enumerate(results["policies"].items()):
        color = f"C{i % 10}"
        curve = row["anytime_accuracy"]
        ax.plot(range(len(curve)), curve, color=color, alpha=0.5, linewidth=1)
        ax.scatter([row["mean_steps"]], [row["accuracy"]], color=color, s=70, edgecolor="black", zorder=3,
                   label=f"{short_name(name)}: {100 * row['accuracy']:.1f}% at {row['mean_steps']:.1f} steps")
    ax.set_xlabel("steps (lines: the belief's accuracy had the agent answered after t steps)")
    ax.set_ylabel("room accuracy")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), title="answered (mean steps)",
              title_fontsize=8)
    ax.set_title("Active view selection: accuracy against steps")
    fig.tight_layout()
    with atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=120, format="png")
    plt.close(fig)
    return path


def plot_trajectories(env, results: dict, path: Path, n_episodes: int = 4) -> Path:
    """Top-down free space of the first ``n_episodes`` rooms with every policy's path drawn on it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    policies = list(results["policies"].items())
    first = policies[0][1]["episodes"][:n_episodes]
    fig, axes = plt.subplots(1, len(first), figsize=(3.4 * len(first), 4.2), squeeze=False)
    base = env.unwrapped
    for ax, episode in zip(axes[0], first):
        index = next(i for i, r in enumerate(base.records)
                     if r.scene_id == episode["scene_id"] and r.room_id == episode["room_id"])
        env.reset(seed=episode["seed"], options={"episode_index": index})
        free = base.simulator().free_space(base.record.room_id)
        height, width = free.shape   # rows are y, columns x
        ax.imshow(free.free, origin="lower", cmap="Greys_r", alpha=0.35,
                  extent=(free.origin[0], free.origin[0] + width * free.cell,
                          free.origin[1], free.origin[1] + height * free.cell))
        for i, (name, row) in enumerate(policies):
            same = next(e for e in row["episodes"] if (e["scene_id"], e["room_id"], e["seed"]) ==
                        (episode["scene_id"], episode["room_id"], episode["seed"]))
            xy = np.array([p[:2] for p in same["trajectory"]])
            ax.plot(xy[:, 0], xy[:, 1], "-o", color=f"C{i % 10}", markersize=2.5, linewidth=1.2,
                    label=short_name(name) if ax is axes[0][0] else None)
            x, y, yaw = same["trajectory"][-1]
            ax.annotate("", xy=(x + 0.35 * np.cos(yaw), y + 0.35 * np.sin(yaw)), xytext=(x, y),
                        arrowprops=dict(arrowstyle="->", color=f"C{i % 10}"))
        x0, y0, _ = episode["trajectory"][0]
        ax.plot([x0], [y0], "k*", markersize=9)
        ax.set_title(f"{episode['scene_id']}/{episode['room_id']}: {' / '.join(episode['labels'])}", fontsize=8)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=6)
    fig.legend(loc="lower center", ncol=min(6, len(policies)), fontsize=7, title="start: black star; arrow: last heading",
               title_fontsize=7)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    with atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=120, format="png")
    plt.close(fig)
    return path


def load_models(paths) -> tuple[dict, bool]:
    """Each PPO zip read once: ({path: (model, observation space)}, whether any reads ``rgb``, so
    that the env renders the view for it)."""
    models = {str(path): load_model(path) for path in paths}
    return models, any("rgb" in space.spaces for _, space in models.values())


def select_checkpoint(run: PolicyRun | Path, belief_agent, split: str = "val", starts: int = 2, seed: int = 0,
                      progress: bool = True, **env_kwargs) -> dict:
    """Evaluate every checkpoint of a PPO run (and its final model) on ``split`` and make the best
    one ``model.zip`` (the highest mean return; fewer steps on a tie); the final model is kept as
    ``final_model.zip``. Choosing on the validation rooms keeps the test rooms for reporting. ``run``:
    a :class:`~agents.policy_run.PolicyRun` or its directory."""
    run = run if isinstance(run, PolicyRun) else PolicyRun(run)
    shutil.copyfile(run.model, run.final_model)
    candidates = run.checkpoints() + [run.final_model]
    models, wants_rgb = load_models(candidates)
    env = make_active_env(split, belief_agent, rgb=wants_rgb, progress=progress, **env_kwargs)
    plan = episode_plan(env, starts, seed)
    rows = []
    for path in candidates:
        policy = PPOPolicy(env, str(path), loaded=models[str(path)])
        row = evaluate_policy(env, policy, plan, progress, f"{split}: {path.name}")
        rows.append({"model": path.name, "accuracy": row["accuracy"], "mean_steps": row["mean_steps"],
                     "mean_return": row["mean_return"]})
    env.close()
    best = max(rows, key=lambda r: (round(r["mean_return"], 6), -r["mean_steps"]))
    shutil.copyfile(run.directory / best["model"], run.model)
    return {"split": split, "starts": starts, "seed": seed, "env": env_kwargs, "chosen": best["model"],
            "candidates": rows}


def plot_training(curve: list[dict], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.8))
    x = [c["timesteps"] for c in curve]
    ax.plot(x, [c["mean_return"] for c in curve], "-o", markersize=3, label="mean episode return")
    ax.set_xlabel("timesteps")
    ax.set_ylabel("training return (right answer 1, minus the step cost,\n+ the change of p(right label))", fontsize=8)
    twin = ax.twinx()
    twin.plot(x, [c["mean_length"] for c in curve], "--", color="C1", label="mean episode length")
    twin.set_ylabel("steps")
    ax.set_title("PPO training")
    fig.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    with atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=120, format="png")
    plt.close(fig)
    return path
