"""``RoomClassifyActive-v0``: active view selection. The agent starts at a sampled free pose in a
room, moves (forward 0.25 m, turn 30 degrees, optionally look up/down) on the room's free space and
ends the episode by answering a room label.

Actions: 0 forward, 1 turn left, 2 turn right, [3 look up, 4 look down when ``look_actions``], then
one answer action per room label. Reward: +1 for a right answer, 0 for a wrong one, minus
``step_cost`` for every step. The episode is truncated after ``max_steps`` steps without an answer.
"""

from __future__ import annotations

import math

from gymnasium import spaces

from roomenv import options
from roomenv.envs.base import RoomEnvBase
from roomenv.sim.freespace import Pose
from roomenv.errors import ConfigError, EnvStateError

FORWARD, TURN_LEFT, TURN_RIGHT, LOOK_UP, LOOK_DOWN = range(5)


class RoomClassifyActiveEnv(RoomEnvBase):
    def __init__(self, max_steps: int = 20, step_cost: float = 0.01, forward_step: float = 0.25,
                 turn_deg: float = 30.0, look_actions: bool = False, look_deg: float = 15.0, **kwargs):
        super().__init__(**kwargs)
        self.done = False
        if not self.has_images:
            raise ConfigError("RoomClassifyActive-v0 needs a source with meshes (builtin, or mp3d with .glb/_semantic.ply)")
        self.max_steps = options.integer("max_steps", max_steps, 1, 100_000)
        self.step_cost = options.number("step_cost", step_cost, 0.0, 1.0)
        self.forward_step = options.number("forward_step", forward_step, 0.01, 5.0)
        self.turn = math.radians(options.number("turn_deg", turn_deg, 1.0, 180.0))
        self.look_actions = options.boolean("look_actions", look_actions)
        self.look = math.radians(options.number("look_deg", look_deg, 1.0, 45.0))
        self.n_moves = 5 if self.look_actions else 3
        self.action_space = spaces.Discrete(self.n_moves + len(self.room_labels))
        self.action_names = (["forward", "turn_left", "turn_right"]
                             + (["look_up", "look_down"] if self.look_actions else [])
                             + [f"answer:{label}" for label in self.room_labels])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        record = self._start_episode(seed, options)
        self.label_index = self.room_labels.index(record.label)
        sim = self.simulator()
        self.pose = sim.sample_poses(record.room_id, self._episode_rng(), 1, self.camera_height)[0]
        self.pitch = 0.0
        self.steps = 0
        self.done = False
        self.trajectory = [self.pose]
        self._free = sim.free_space(record.room_id)
        self._obs = self._observation(self.pose, self.pitch)
        return self._copy_obs(), self._info()

    def _info(self, **extra) -> dict:
        return {"scene_id": self.record.scene_id, "room_id": self.record.room_id,
                "label": self.record.label, "label_index": self.label_index,
                "episode_index": self.episode_index, "steps": self.steps,
                "pose": (self.pose.x, self.pose.y, self.pose.z, self.pose.yaw), "pitch": self.pitch,
                **extra}

    def step(self, action):
        if self.record is None:
            raise EnvStateError("call reset() before step()")
        if self.done:
            raise EnvStateError("episode is over (answered or truncated): call reset()")
        action = self._check_action(action)
        self.steps += 1
        reward, terminated, extra = -self.step_cost, False, {}
        if action >= self.n_moves:
            answer = action - self.n_moves
            correct = answer == self.label_index
            reward += float(correct)
            terminated = True
            extra = {"answer": answer, "correct": correct}
        else:
            extra = {"collided": self._move(action)}
            self._obs = self._observation(self.pose, self.pitch)
        truncated = not terminated and self.steps >= self.max_steps
        self.done = terminated or truncated
        return self._copy_obs(), reward, terminated, truncated, self._info(**extra)

    def _move(self, action: int) -> bool:
        """Apply a motion; returns True when a forward move was blocked by occupied space."""
        pose = self.pose
        if action == FORWARD:
            x = pose.x + self.forward_step * math.cos(pose.yaw)
            y = pose.y + self.forward_step * math.sin(pose.yaw)
            if not self._free.is_free(x, y):
                return True
            self.pose = Pose(x, y, pose.z, pose.yaw)
            self.trajectory.append(self.pose)
        elif action in (TURN_LEFT, TURN_RIGHT):
            sign = 1.0 if action == TURN_LEFT else -1.0
            self.pose = Pose(pose.x, pose.y, pose.z, (pose.yaw + sign * self.turn) % (2 * math.pi))
        elif action == LOOK_UP:
            self.pitch = min(self.pitch + self.look, math.radians(45))
        elif action == LOOK_DOWN:
            self.pitch = max(self.pitch - self.look, -math.radians(45))
        return False

    def render(self):
        if self.render_mode != "rgb_array" or self.record is None:
            return None
        return self._render_frame(self.trajectory, self.pose)
