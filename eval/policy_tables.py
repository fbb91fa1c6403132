"""What ``roomenv policy eval`` and ``policy compare`` print and write: each policy's accuracy,
steps and return, and its paired comparison with the first policy on the same episodes (Markdown
and CSV), and the reader of a results.json they wrote."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

from eval.paired import EPISODE_KEY, paired_comparison
from roomenv.errors import ConfigError

POLICY_COLUMNS = ("accuracy", "mean_steps", "mean_return", "n_episodes")
#: a policy's paired comparison with the first policy evaluated (``eval.paired``), in results.csv
PAIRED_COLUMNS = ("difference", "standard_error", "right_alone", "reference_right_alone")


def add_paired(rows: dict) -> None:
    """Give every policy but the first a ``paired`` entry: its comparison with the first on the same
    episodes (``eval.paired.paired_comparison``), the first named as ``reference``."""
    reference, *others = rows
    for name in others:
        rows[name]["paired"] = {"reference": reference,
                                **paired_comparison(rows[name]["episodes"], rows[reference]["episodes"])}


def paired_cell(row: dict) -> str:
    """'+1.3 ± 0.8 (2 / 0)': the difference from the reference in points, its standard error, and
    the episodes this policy / the reference alone gets right; empty for the reference itself."""
    paired = row.get("paired")
    if paired is None:
        return ""
    return (f"{100 * paired['difference']:+.1f} ± {100 * paired['standard_error']:.1f} "
            f"({paired['right_alone']} / {paired['reference_right_alone']})")


def policy_csv(results: dict) -> str:
    """One row per policy: its name, ``POLICY_COLUMNS``, then ``PAIRED_COLUMNS`` as ``paired_*`` (empty
    for the first policy, the reference); the per-episode rows stay in results.json."""
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(("policy", *POLICY_COLUMNS, *(f"paired_{column}" for column in PAIRED_COLUMNS)))
    for name, row in results["policies"].items():
        paired = row.get("paired", {})
        writer.writerow((name, *(row[column] for column in POLICY_COLUMNS),
                         *(paired.get(column, "") for column in PAIRED_COLUMNS)))
    return text.getvalue()


def policy_table(results: dict) -> str:
    config = results["config"]
    belief = (f"belief from `{config['belief_file']}`" if "belief_file" in config else
              f"belief `{config['belief']}` trained on {config['belief_data']}")
    if "answer_threshold" in config:
        belief += f"; PPO models answer at P(answer) >= {config['answer_threshold']}"
    lines = [f"Active view selection, split `{config['split']}`: {config['n_rooms']} rooms x {config['starts']} "
             f"start poses, {belief}", "",
             *policy_rows(results["policies"])]
    return "\n".join(lines) + "\n"


def policy_rows(rows: dict) -> list[str]:
    """The Markdown table of policies: accuracy, steps, return, episodes and the paired comparison
    with the first policy (points, standard error, episodes right alone: this / the first)."""
    reference = next(iter(rows))
    lines = [f"| policy | room acc. | mean steps | mean return | episodes | vs {reference} |", "|---|---|---|---|---|---|"]
    for name, row in rows.items():
        lines.append(f"| {name} | {100 * row['accuracy']:.1f}% | {row['mean_steps']:.2f} | {row['mean_return']:.3f} | "
                     f"{row['n_episodes']} | {paired_cell(row)} |")
    return lines


def read_policy_results(path: Path) -> dict:
    """A results.json that `roomenv policy eval` wrote, or an error naming the file and what is wrong."""
    try:
        results = json.loads(path.read_text())
    except (UnicodeDecodeError, ValueError) as error:
        raise ConfigError(f"{path}: not a JSON file ({error})") from None
    except RecursionError:
        raise ConfigError(f"{path}: not a results.json of `roomenv policy eval` (JSON nested too deeply)") from None
    policies = results.get("policies") if isinstance(results, dict) else None
    if not isinstance(policies, dict) or not policies or not all(
            isinstance(row, dict) and isinstance(row.get("episodes"), list) and row["episodes"]
            for row in policies.values()):
        raise ConfigError(f"{path}: not a results.json of `roomenv policy eval` (no policies with episodes)")
    for name, row in policies.items():
        for number, episode in enumerate(row["episodes"]):
            _check_episode(path, name, number, episode)
    return results


def _check_episode(path: Path, name: str, number: int, episode) -> None:
    if not isinstance(episode, dict) or not {"correct", "steps", "return", *EPISODE_KEY} <= set(episode):
        raise ConfigError(f"{path}: policy {name!r}, episode {number}: needs correct, steps and return, and "
                          f"{', '.join(EPISODE_KEY)} (which episode it is: policies are paired by them)")
    if not isinstance(episode["correct"], bool) or not all(
            isinstance(episode[key], (int, float)) and not isinstance(episode[key], bool)
            and math.isfinite(episode[key]) for key in ("steps", "return")) or episode["steps"] < 0:
        raise ConfigError(f"{path}: policy {name!r}, episode {number}: correct must be true or false, steps "
                          f"a finite number >= 0 and return a finite number, got "
                          f"{[episode[k] for k in ('correct', 'steps', 'return')]}")
