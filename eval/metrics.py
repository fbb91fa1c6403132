"""Accuracy metrics: image-wise, room-wise (argmax of scores summed over a room's views, as the
paper defines it, not a majority vote), per-class accuracy, macro-F1 and the confusion matrix."""

from __future__ import annotations

import numpy as np


def confusion_matrix(truth, predicted, n_classes: int) -> np.ndarray:
    matrix = np.zeros((n_classes, n_classes), dtype=np.int64)
    np.add.at(matrix, (np.asarray(truth, dtype=int), np.asarray(predicted, dtype=int)), 1)
    return matrix


def per_class_accuracy(matrix: np.ndarray, names) -> dict[str, float]:
    """Recall of every class present in the truth."""
    totals = matrix.sum(axis=1)
    return {names[i]: float(matrix[i, i] / totals[i]) for i in range(len(names)) if totals[i] > 0}


def macro_f1(matrix: np.ndarray) -> float:
    """Mean F1 over the classes present in the truth or the predictions."""
    tp = np.diag(matrix).astype(float)
    support, predicted = matrix.sum(axis=1), matrix.sum(axis=0)
    present = (support + predicted) > 0
    precision = np.divide(tp, predicted, out=np.zeros_like(tp), where=predicted > 0)
    recall = np.divide(tp, support, out=np.zeros_like(tp), where=support > 0)
    f1 = np.divide(2 * precision * recall, precision + recall, out=np.zeros_like(tp), where=(precision + recall) > 0)
    return float(f1[present].mean()) if present.any() else 0.0


def room_prediction(view_scores: np.ndarray) -> int:
    """Room-wise answer: the label whose scores summed over the views are highest."""
    return int(np.argmax(np.asarray(view_scores).sum(axis=0)))


def credited_truth(room: dict, predicted: int) -> int:
    """The room's true label for a prediction: the prediction itself when it is one of the room's
    right answers (``labels``: a room that is both dining room and kitchen), else ``label``."""
    return predicted if predicted in room.get("labels", ()) else room["label"]


def summarise(rooms: list[dict], names) -> dict:
    """``rooms``: dicts with ``label`` (index), ``view_scores`` (views x labels) and optionally
    ``labels`` (every right answer's index; an answer is right if it is any of them)."""
    room_pred = [room_prediction(r["view_scores"]) for r in rooms]
    truth = [credited_truth(r, p) for r, p in zip(rooms, room_pred)]
    image_pred = [int(np.argmax(s)) for r in rooms for s in r["view_scores"]]
    image_truth = [credited_truth(r, p) for r, p in zip((r for r in rooms for _ in r["view_scores"]), image_pred)]
    matrix = confusion_matrix(truth, room_pred, len(names))
    return {
        "accuracy": float(np.mean(np.array(truth) == np.array(room_pred))) if rooms else 0.0,
        "image_accuracy": float(np.mean(np.array(image_truth) == np.array(image_pred))) if rooms else 0.0,
        "macro_f1": macro_f1(matrix),
        "n_rooms": len(rooms),
        "n_images": len(image_truth),
        "per_class": per_class_accuracy(matrix, names),
        "confusion": matrix.tolist(),
    }
