"""roomenv: classify the rooms of 3D houses from views and scene-graph objects.

    import gymnasium as gym, roomenv
    env = gym.make("RoomClassify-v0")            # built-in procedural houses
    env = gym.make("RoomClassifyActive-v0")      # active view selection
"""

from gymnasium.envs.registration import register

__version__ = "0.1.0"

register(id="RoomClassify-v0", entry_point="roomenv.envs.room_classify:RoomClassifyEnv")
register(id="RoomClassifyActive-v0", entry_point="roomenv.envs.active:RoomClassifyActiveEnv",
         max_episode_steps=None)
