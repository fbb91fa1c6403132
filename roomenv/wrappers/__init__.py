"""Wrappers of the room envs, one concern per module: :class:`SB3Observation` (what
Stable-Baselines3 accepts), :class:`RoomBelief` (a frozen classifier's belief over room labels) and
:class:`TopDownMap` (an occupancy map from depth and odometry). A PPO policy's own features and answer
action are beside PPO, in :mod:`agents.ppo_features`."""

from roomenv.wrappers.belief import SEEN_KEYS, RoomBelief, belief_seen_keys
from roomenv.wrappers.sb3 import SB3Observation, object_names
from roomenv.wrappers.top_down_map import MAX_MAP_CELLS, TopDownMap

__all__ = ["MAX_MAP_CELLS", "SEEN_KEYS", "RoomBelief", "SB3Observation", "TopDownMap", "belief_seen_keys",
           "object_names"]
