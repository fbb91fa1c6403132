"""``logreg-in-room``: ``logreg-nearby`` on the objects of the agent's own room only, leaving out
those it sees through doorways and windows.

A turn in place sees other rooms through the room's doors: on the built-in val houses a fifth of
the labels a view shows have no object in the agent's room, and a belief over everything seen is
4-9 points below one over the room's own objects only (an oracle; docs/results.md). The active
env's ``seen_in_room`` says which labels were seen at least once in the agent's room, as far as the
view's geometry tells (:mod:`roomenv.sim.openings`: no wall, door or window above the object nearer
than itself). This agent keeps only those labels - the multi-hot and each one's nearness
``max(0, 1 - d / range_m)`` - and is trained on partial views (``--belief logreg-in-room``).
Keeping the labels seen through openings as features of their own instead was 1.9 points worse on
val after a full turn (65.6% against 67.5%): what shows through the doors of the training houses
does not carry over to new ones.
"""

from __future__ import annotations

import numpy as np

from agents.nearby_objects import NearbyObjectsAgent


class InRoomObjectsAgent(NearbyObjectsAgent):
    name = "logreg-in-room"
    needs = ("objects", "seen_distance", "seen_in_room")

    def features(self, obs: dict) -> np.ndarray:
        """The labels seen in the agent's room, then their nearness (0 for every other label)."""
        in_room = self.seen_array(obs, "seen_in_room", "the labels seen in the agent's own room", "flag")
        hot_and_nearness = super().features(obs).reshape(2, -1)
        return (hot_and_nearness * (in_room > 0) * (hot_and_nearness[0] > 0)).ravel()
