"""A PPO model's answer-threshold curve: its accuracy and mean steps had it answered as soon as its
probability of answering reached each threshold, instead of when answering is its most probable
action. One pass plays each episode with the model's most probable move at every step and never
its answer, to the env's last step, recording that probability and whether the belief's argmax is
right: up to the step where it answers, a model with any threshold makes exactly these moves, so the
pass gives every threshold's episodes (``PPOPolicy(answer_threshold=t)`` plays them for real).

Choose the threshold on the val rooms (:func:`choose_threshold`: the most accurate at no more
than a budget of mean steps), then evaluate it on test with ``roomenv policy eval
--answer-threshold``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from tqdm import tqdm

from agents.ppo import PPOPolicy
from eval.output import atomic_path

#: the thresholds of the curve: 0.05, 0.10, ..., 0.95
THRESHOLDS = tuple(round(0.05 * k, 2) for k in range(1, 20))


def answer_probability_episodes(env, model: str, plan, loaded: tuple | None = None,
                                progress: bool = True) -> list[dict]:
    """Each episode of ``plan`` ((episode index, reset seed) pairs) played by the PPO model in the
    zip ``model`` (``loaded``: its ``agents.ppo.load_model``, where read already) never answering:
    per step t, ``answer_probability[t]`` (the model's, before its t-th action) and
    ``belief_correct[t]``; ``own_answer_step``: the first step where answering is its most probable
    action (None if none)."""
    never = PPOPolicy(env, model, loaded=loaded, answer_threshold=math.inf)   # its most probable move, always
    episodes = []
    for index, seed in tqdm(plan, desc="answer probabilities", disable=not progress):
        obs, info = env.reset(seed=seed, options={"episode_index": index})
        never.reset()
        labels = set(info["label_indices"])
        probabilities, correct, own, done = [], [], None, False
        while not done:
            correct.append(int(np.argmax(obs["belief"])) in labels)
            obs, _, terminated, truncated, _ = env.step(never.act(obs))
            probabilities.append(float(never.probabilities[never.n_moves]))
            if own is None and int(np.argmax(never.probabilities)) == never.n_moves:
                own = len(probabilities) - 1
            done = terminated or truncated
        episodes.append({"scene_id": info["scene_id"], "room_id": info["room_id"], "seed": seed,
                         "answer_probability": probabilities, "belief_correct": correct, "own_answer_step": own})
    return episodes


def answered(episode: dict, threshold: float | None) -> tuple[bool, int]:
    """(right, steps) of ``episode`` answered at the first step whose answer probability reaches
    ``threshold`` (None: where answering is the model's most probable action); never reached, the
    env cuts it off unanswered, wrong, after every step."""
    if threshold is None:
        step = episode["own_answer_step"]
    else:
        step = next((t for t, p in enumerate(episode["answer_probability"]) if p >= threshold), None)
    if step is None:
        return False, len(episode["answer_probability"])
    return bool(episode["belief_correct"][step]), step + 1


def point(episodes: list[dict], threshold: float | None) -> dict:
    outcomes = [answered(episode, threshold) for episode in episodes]
    return {"threshold": threshold, "accuracy": float(np.mean([right for right, _ in outcomes])),
            "mean_steps": float(np.mean([steps for _, steps in outcomes]))}


def threshold_curve(episodes: list[dict], thresholds=THRESHOLDS) -> list[dict]:
    """{threshold, accuracy, mean_steps} for every threshold."""
    return [point(episodes, threshold) for threshold in thresholds]


def choose_threshold(curve: list[dict], max_mean_steps: float) -> float | None:
    """The curve's most accurate threshold at no more than ``max_mean_steps`` (ties: fewer steps,
    then the lower threshold); None where every threshold takes more steps."""
    within = [row for row in curve if row["mean_steps"] <= max_mean_steps]
    if not within:
        return None
    return min(within, key=lambda row: (-round(row["accuracy"], 9), row["mean_steps"], row["threshold"]))["threshold"]


def threshold_table(written: dict) -> str:
    """thresholds.json (``roomenv policy thresholds``'s) as a Markdown table."""
    config, own, chosen = written["config"], written["own"], written["chosen"]
    rows = [f"Answer thresholds of `{config['policy']}`, split `{config['split']}`: {config['n_rooms']} rooms x "
            f"{config['starts']} start poses", "", "| answers when | room acc. | mean steps |", "|---|---|---|",
            f"| answering is most probable (the model's own rule) | {100 * own['accuracy']:.1f}% | "
            f"{own['mean_steps']:.2f} |",
            *(f"| P(answer) >= {row['threshold']:.2f}{' (chosen)' if row['threshold'] == chosen else ''} | "
              f"{100 * row['accuracy']:.1f}% | {row['mean_steps']:.2f} |" for row in written["curve"])]
    budget = config["max_mean_steps"]
    if budget is not None:
        rows += ["", f"chosen: {chosen} (the most accurate at <= {budget} mean steps)" if chosen is not None else
                 f"no threshold of {THRESHOLDS[0]}..{THRESHOLDS[-1]} answers within {budget} mean steps"]
    return "\n".join(rows) + "\n"


def plot_thresholds(written: dict, path: Path) -> Path:
    """Accuracy against mean steps along the threshold curve, with the model's own rule."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curve, own = written["curve"], written["own"]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot([r["mean_steps"] for r in curve], [r["accuracy"] for r in curve], "o-", color="C0", markersize=4,
            label="answer when P(answer) >= threshold")
    for row in curve[::4]:
        ax.annotate(f"{row['threshold']:.2f}", (row["mean_steps"], row["accuracy"]), fontsize=7,
                    textcoords="offset points", xytext=(4, -10))
    ax.scatter([own["mean_steps"]], [own["accuracy"]], color="C1", s=70, edgecolor="black", zorder=3,
               label=f"its own rule: {100 * own['accuracy']:.1f}% at {own['mean_steps']:.2f} steps")
    chosen = next((row for row in curve if row["threshold"] == written["chosen"]), None)
    if chosen is not None:
        ax.scatter([chosen["mean_steps"]], [chosen["accuracy"]], marker="*", color="C3", s=160, zorder=4,
                   label=f"chosen {chosen['threshold']:.2f}: {100 * chosen['accuracy']:.1f}% at "
                   f"{chosen['mean_steps']:.2f} steps")
    if written["config"]["max_mean_steps"] is not None:
        ax.axvline(written["config"]["max_mean_steps"], color="grey", linestyle="--", linewidth=1,
                   label=f"budget {written['config']['max_mean_steps']} steps")
    ax.set_xlabel("mean steps")
    ax.set_ylabel("room accuracy")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Answer thresholds, {written['config']['split']}")
    fig.tight_layout()
    with atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=120, format="png")
    plt.close(fig)
    return path
