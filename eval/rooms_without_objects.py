"""Episode transform: rooms that hold no object (in the evaluation label space, after name mapping)
leave the evaluation of object-reading agents; they are listed in the results with their count.
A robot's scene graph can have such rooms (a corridor its detector saw nothing in)."""

from __future__ import annotations

import numpy as np


def has_objects(obs: dict) -> bool:
    if "objects" in obs:
        return bool(np.asarray(obs["objects"]).any())
    if "object_mask" in obs:
        return bool(np.asarray(obs["object_mask"]).any())
    return True


def split_rooms_without_objects(episodes: list[dict], room_labels) -> tuple[list[dict], list[dict]]:
    """(episodes with objects, a listing of the rooms without: scene, room id, right answers)."""
    kept, left_out = [], []
    for episode in episodes:
        if has_objects(episode["obs"]):
            kept.append(episode)
        else:
            left_out.append({"scene_id": episode["scene_id"], "room_id": episode["room_id"],
                             "labels": [room_labels[i] for i in episode["labels"]]})
    return kept, left_out
