"""Exact accuracies of eval/metrics.py on tiny hand-made rooms."""

import numpy as np
import pytest

from eval.metrics import summarise

NAMES = ["dining room", "kitchen", "bedroom"]


def _views(*answers):
    """View scores whose argmax is each answer."""
    scores = np.full((len(answers), len(NAMES)), -5.0)
    scores[np.arange(len(answers)), answers] = 0.0
    return scores


def test_a_room_with_two_right_answers_credits_either_view_by_view():
    """A room labelled {0, 1} (dining room and kitchen) whose views predict 0, 1, 1: every view is
    right (image accuracy 3/3), and so is the room's summed answer (kitchen, 2 votes of 3)."""
    rooms = [{"label": 0, "labels": [0, 1], "view_scores": _views(0, 1, 1)}]
    summary = summarise(rooms, NAMES)
    assert summary["image_accuracy"] == 1.0 and summary["accuracy"] == 1.0 and summary["n_images"] == 3
    assert summary["confusion"][1][1] == 1   # credited as the kitchen it answered


def test_image_accuracy_counts_views_not_rooms():
    """Room A (bedroom) views 2, 2, 0; room B (kitchen only) views 0, 1: 3 of 5 views right; room-wise A
    right (bedroom), B: scores summed tie between 0 and 1, argmax takes the first (dining room): wrong."""
    rooms = [{"label": 2, "view_scores": _views(2, 2, 0)}, {"label": 1, "view_scores": _views(0, 1)}]
    summary = summarise(rooms, NAMES)
    assert summary["image_accuracy"] == pytest.approx(3 / 5) and summary["accuracy"] == 0.5
    assert summary["n_rooms"] == 2 and summary["per_class"]["kitchen"] == 0.0
