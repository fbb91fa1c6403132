"""Benchmark outputs: results.json, results.csv, a Markdown table shaped like the paper's Table 1,
and plots (per-class accuracy bars, confusion matrices)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from eval.output import atomic_path, atomic_write, prepare_dir  # noqa: E402

COLUMNS = ("accuracy", "image_accuracy", "macro_f1", "n_rooms", "n_images", "seconds_per_room", "seconds_per_image",
           "fit_seconds")


def write_json(results: dict, out: Path) -> Path:
    """Strict JSON (a NaN or infinity is a bug, not a number to write)."""
    return atomic_write(out / "results.json", json.dumps(results, indent=1, allow_nan=False) + "\n")


def write_csv(results: dict, out: Path) -> Path:
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(["agent", *COLUMNS])
    for name, row in results["agents"].items():
        writer.writerow([name, *(row.get(c, "") for c in COLUMNS)])
    return atomic_write(out / "results.csv", text.getvalue())


def markdown_table(results: dict) -> str:
    config = results["config"]
    lines = [f"| method | {config['label_space']} room acc. | image acc. | macro-F1 | rooms | s/room | s/image | fit s |",
             "|---|---|---|---|---|---|---|---|"]
    best = max((r["accuracy"] for r in results["agents"].values()), default=0)
    for name, r in results["agents"].items():
        acc = f"{100 * r['accuracy']:.1f}%"
        acc = f"**{acc}**" if r["accuracy"] == best else acc
        per_image = f"{r['seconds_per_image']:.4f}" if r.get("seconds_per_image") is not None else "-"
        lines.append(f"| {name} | {acc} | {100 * r['image_accuracy']:.1f}% | {r['macro_f1']:.3f} | "
                     f"{r['n_rooms']} | {r['seconds_per_room']:.4f} | {per_image} | {r.get('fit_seconds', 0):.1f} |")
    source = config["source"]
    where = f"{config.get('train')} -> {config.get('eval')}" if source != "builtin" else \
        f"{config['train_split']} -> {config['eval_split']}"
    header = f"Room classification, source `{source}` ({where})"
    if config.get("holdout_objects"):
        header += f", held-out objects: {', '.join(config['holdout_objects'])}"
    return f"{header}\n\n" + "\n".join(lines) + "\n"


def markdown_rooms(results: dict) -> str:
    """Per-room table: ground truth, the room's object labels, each agent's answer (a right answer
    in bold); rooms without objects follow, unscored."""
    agents = results["agents"]
    lines = [f"| room | ground truth | objects ({results['config']['label_space']}) | " + " | ".join(agents) + " |",
             "|---|---|---|" + "---|" * len(agents)]
    for i, room in enumerate(results.get("rooms", [])):
        answers = []
        for row in agents.values():
            answer = row["rooms"][i]
            answers.append(f"**{answer['answer']}**" if answer["correct"] else answer["answer"])
        lines.append(f"| {room['scene_id']}/{room['room_id']} | {' / '.join(room['labels'])} | "
                     f"{', '.join(room['objects'])} | " + " | ".join(answers) + " |")
    for room in results.get("rooms_without_objects", []):
        lines.append(f"| {room['scene_id']}/{room['room_id']} | {' / '.join(room['labels'])} | (none: not scored) | "
                     + " | ".join("-" for _ in agents) + " |")
    return "\n".join(lines) + "\n"


def plot_per_class(results: dict, out: Path) -> Path:
    agents = results["agents"]
    classes = sorted({c for r in agents.values() for c in r["per_class"]})
    fig, ax = plt.subplots(figsize=(max(8, len(classes) * 0.6), 4.5))
    width = 0.8 / max(1, len(agents))
    for i, (name, r) in enumerate(agents.items()):
        ax.bar(np.arange(len(classes)) + i * width, [r["per_class"].get(c, 0) for c in classes], width, label=name)
    ax.set_xticks(np.arange(len(classes)) + 0.4 - width / 2, classes, rotation=60, ha="right")
    ax.set_ylabel("room-wise accuracy")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8)
    ax.set_title("Per-class accuracy")
    fig.tight_layout()
    path = out / "per_class_accuracy.png"
    _save(fig, path)
    plt.close(fig)
    return path


def plot_confusion(results: dict, name: str, out: Path) -> Path:
    labels = results["room_labels"]
    matrix = np.array(results["agents"][name]["confusion"], dtype=float)
    keep = (matrix.sum(axis=0) + matrix.sum(axis=1)) > 0
    matrix = matrix[keep][:, keep]
    shown = [label for label, k in zip(labels, keep) if k]
    norm = matrix / np.maximum(matrix.sum(axis=1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(1 + 0.45 * len(shown), 1 + 0.45 * len(shown)))
    ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
    ax.set_xticks(range(len(shown)), shown, rotation=70, ha="right", fontsize=7)
    ax.set_yticks(range(len(shown)), shown, fontsize=7)
    for i in range(len(shown)):
        for j in range(len(shown)):
            if matrix[i, j]:
                ax.text(j, i, int(matrix[i, j]), ha="center", va="center", fontsize=6,
                        color="white" if norm[i, j] > 0.5 else "black")
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(f"{name}: room-wise confusion")
    fig.tight_layout()
    path = out / f"confusion_{name}.png"
    _save(fig, path)
    plt.close(fig)
    return path


def _save(fig, path: Path):
    with atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=120, format="png")


def write_all(results: dict, out: str | Path) -> list[Path]:
    """Tables and plots into ``out``; results.json last, so its presence means a complete run."""
    out = prepare_dir(out)
    paths = [write_csv(results, out), atomic_write(out / "results.md", markdown_table(results)),
             atomic_write(out / "rooms.md", markdown_rooms(results))]
    paths.append(plot_per_class(results, out))
    paths.extend(plot_confusion(results, name, out) for name in results["agents"])
    paths.insert(0, write_json(results, out))
    return paths
