"""Paired comparison of two policies run on the same episodes (``roomenv policy eval`` runs every
policy on the same rooms and start poses): the episodes each gets right that the other does not, and
the difference in accuracy with its paired standard error. Pairing removes what the rooms share (an
easy room is easy for both), so a difference of a point is told from noise with far fewer episodes
than two independent accuracies would need."""

from __future__ import annotations

import math

from roomenv.errors import ConfigError

#: what identifies an episode: every policy of a comparison must have run the same ones, in order
EPISODE_KEY = ("scene_id", "room_id", "seed")


def paired_comparison(episodes: list[dict], reference: list[dict]) -> dict:
    """``episodes`` against ``reference`` (results.json's per-episode rows, ``correct`` each):
    ``right_alone`` / ``reference_right_alone`` (episodes only one of the two gets right),
    ``difference`` (accuracy of ``episodes`` less that of ``reference``) and its ``standard_error``."""
    if len(episodes) != len(reference) or not episodes:
        raise ConfigError(f"a paired comparison needs the same episodes for both policies, got {len(episodes)} "
                          f"and {len(reference)}")
    for number, (one, other) in enumerate(zip(episodes, reference)):
        if any(one.get(key) != other.get(key) for key in EPISODE_KEY):
            raise ConfigError(f"episode {number} differs between the two policies: "
                              f"{ {k: one.get(k) for k in EPISODE_KEY} } against { {k: other.get(k) for k in EPISODE_KEY} }")
    differences = [int(bool(one["correct"])) - int(bool(other["correct"])) for one, other in zip(episodes, reference)]
    n = len(differences)
    mean = sum(differences) / n
    variance = sum((d - mean) ** 2 for d in differences) / (n - 1) if n > 1 else 0.0
    return {"right_alone": differences.count(1), "reference_right_alone": differences.count(-1),
            "difference": mean, "standard_error": math.sqrt(variance / n), "n_episodes": n}


def pooled_policies(results: list[dict], names: list[str] | None = None) -> dict[str, list[dict]]:
    """The episodes of each policy of ``names`` (default: the first file's) over several results.json
    files (e.g. the same policies on several samples of start poses), in file order; every file must
    hold them all."""
    names = list(results[0]["policies"]) if names is None else names
    pooled = {name: [] for name in names}
    for number, result in enumerate(results):
        missing = [name for name in names if name not in result["policies"]]
        if missing:
            raise ConfigError(f"results file {number + 1} has no policy {', '.join(map(repr, missing))} (it holds "
                              f"{', '.join(result['policies'])}): pool files of the same policies, or choose "
                              "those they share")
        for name in names:
            pooled[name] += result["policies"][name]["episodes"]
    return pooled
