"""roomenv: classify the rooms of 3D houses from views and scene-graph objects.

    import gymnasium as gym, roomenv
    env = gym.make("RoomClassify-v0")            # built-in procedural houses
    env = gym.make("RoomClassifyActive-v0")      # active view selection
"""

from gymnasium.envs.registration import register

__version__ = "0.1.0"

# gym.make's passive env checker is off: in gymnasium 1.4 a failed first reset (a bad option) leaves it
# unable to check the next step, so every later valid step raises its TypeError. The full
# gymnasium.utils.env_checker.check_env runs on every id in tests/test_envs.py instead.
register(id="RoomClassify-v0", entry_point="roomenv.envs.room_classify:RoomClassifyEnv", disable_env_checker=True)
register(id="RoomClassifyActive-v0", entry_point="roomenv.envs.active:RoomClassifyActiveEnv",
         max_episode_steps=None, disable_env_checker=True)
