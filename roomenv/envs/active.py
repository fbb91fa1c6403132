"""``RoomClassifyActive-v0``: active view selection. The agent starts at a sampled free pose in a
room, moves (forward 0.25 m, turn 30 degrees, optionally look up/down) on the room's free space and
ends the episode by answering a room label.

Actions: 0 forward, 1 turn left, 2 turn right, [3 look up, 4 look down when ``look_actions``], then
one answer action per room label. Reward: +1 for a right answer, 0 for a wrong one, minus
``step_cost`` for every step. The episode is truncated after ``max_steps`` steps without an answer.

Observations: the agent knows only what its camera has shown - ``rgb`` (``depth``, ``semantic`` on
request), ``visible_objects`` (multi-hot of the labels covering enough pixels of the current
view), ``seen_objects`` (their union over the episode), on request ``visible_distance`` and
``seen_distance`` (per label, how far away its nearest visible object is in this view / the
nearest it has been seen this episode, in metres; :data:`~roomenv.envs.base.NOT_VISIBLE` for a
label not seen: what a detector with a depth camera reports), on request ``visible_in_room`` and
``seen_in_room`` (the labels of the objects seen in the agent's own room in this view / so far,
not through a doorway or window: :mod:`roomenv.sim.openings`), ``steps`` (steps taken) and, on
request, habitat's odometry: ``gps`` (where the agent is relative to its start pose, in metres, in
the start's frame: forward, left) and ``compass`` (its heading relative to the start, radians in
[-pi, pi), counter-clockwise, i.e. turning left is positive). The whole
room's object lists (``objects``, ``object_labels``, ...) are not observations here: with them an
agent could answer at the first step without looking (RoomClassify-v0 keeps them).
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from roomenv import options
from roomenv.envs.base import NOT_VISIBLE, STRUCTURE_KEYS, RoomEnvBase
from roomenv.sim.freespace import Pose
from roomenv.errors import EnvStateError

FORWARD, TURN_LEFT, TURN_RIGHT, LOOK_UP, LOOK_DOWN = range(5)


#: the largest float32 under pi: a heading in [-pi, pi) stays there once it is float32
_PI_BELOW = np.nextafter(np.float32(math.pi), np.float32(0.0))


class RoomClassifyActiveEnv(RoomEnvBase):
    """Active view selection: move in the room, then answer its label.

    ## Description
    The agent starts at a free-space pose of a room, moves on the room's free space (kept the agent's
    0.25 m radius from every surface) and ends the episode by answering a room label. It knows only
    what its camera has shown.

    ## Observation Space
    A ``Dict``; by default ``rgb``, ``visible_objects`` (multi-hot of the labels covering enough pixels
    of the view), ``seen_objects`` (their union this episode) and ``steps``. On request: ``depth``,
    ``semantic``, ``visible_distance`` / ``seen_distance`` (metres to each label's nearest object,
    1000 when unseen), ``visible_in_room`` / ``seen_in_room`` (labels seen in the agent's own room,
    not through a doorway or window), ``gps`` (forward, left metres from the start, in its frame) and
    ``compass`` (radians from the start heading, left positive). The room's object lists are refused.

    ## Action Space
    ``Discrete(n_moves + 23)``: 0 forward ``forward_step`` metres, 1 / 2 turn left / right
    ``turn_deg`` (with ``look_actions``: 3 / 4 look up / down ``look_deg``), then one answer per
    room label. A move into occupied space leaves the agent where it was.

    ## Rewards
    +1 for a right answer, 0 for a wrong one, minus ``step_cost`` at every step.

    ## Starting State
    A free-space pose of the next room, drawn from the room and the reset seed.

    ## Episode End
    Terminated by an answer; truncated after ``max_steps`` steps without one.

    ## Arguments
    ``max_steps`` (20), ``step_cost`` (0.01), ``forward_step`` (0.25), ``turn_deg`` (30),
    ``look_actions`` (False), ``look_deg`` (15), and the options every room env takes (see
    :class:`~roomenv.envs.room_classify.RoomClassifyEnv`).

    ## Registered Configurations
    ``RoomClassifyActive-v0``.
    """

    default_obs_keys = ("rgb", "visible_objects", "seen_objects", "steps")
    extra_obs_keys = ("seen_objects", "seen_distance", "seen_in_room", "steps", "gps", "compass")
    excluded_obs_keys = ("objects", *STRUCTURE_KEYS)
    needs_meshes = True
    excluded_reason = ("the agent knows only what its camera has shown (visible_objects, seen_objects); with the "
                       "whole room's object list it could answer at step 1 without looking (RoomClassify-v0 has them)")

    def __init__(self, max_steps: int = 20, step_cost: float = 0.01, forward_step: float = 0.25,
                 turn_deg: float = 30.0, look_actions: bool = False, look_deg: float = 15.0, **kwargs):
        # the 'steps' and 'gps' spaces need these
        self.max_steps = options.integer("max_steps", max_steps, 1, 100_000)
        self.forward_step = options.number("forward_step", forward_step, 0.01, 5.0)
        super().__init__(**kwargs)
        self.done = False
        self.seen = np.zeros(len(self.object_vocabulary), dtype=np.int8)
        self.seen_distance = np.full(len(self.object_vocabulary), NOT_VISIBLE, dtype=np.float32)
        self.seen_in_room = np.zeros(len(self.object_vocabulary), dtype=np.int8)
        self.step_cost = options.number("step_cost", step_cost, 0.0, 1.0)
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
        #: every right answer (a scene-graph room may be both dining room and kitchen)
        self.label_indices = tuple(self.room_labels.index(label) for label in record.labels)
        sim = self.simulator()
        self.pose = sim.sample_poses(record.room_id, self._episode_rng(), 1, self.camera_height)[0]
        self.pitch = 0.0
        self.steps = 0
        self.done = False
        self.seen = np.zeros(len(self.object_vocabulary), dtype=np.int8)
        self.seen_distance = np.full(len(self.object_vocabulary), NOT_VISIBLE, dtype=np.float32)
        self.seen_in_room = np.zeros(len(self.object_vocabulary), dtype=np.int8)
        self.trajectory = [self.pose]
        self.start_pose = self.pose
        self._free = sim.free_space(record.room_id)
        self._obs = self._observation(self.pose, self.pitch)
        return self._copy_obs(), self._info()

    def _info(self, **extra) -> dict:
        return {"scene_id": self.record.scene_id, "room_id": self.record.room_id,
                "label": self.record.label, "label_index": self.label_index,
                "labels": list(self.record.labels), "label_indices": list(self.label_indices),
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
            correct = answer in self.label_indices
            reward += float(correct)
            terminated = True
            extra = {"answer": answer, "correct": correct}
        else:
            extra = {"collided": self._move(action)}
            self._obs = self._observation(self.pose, self.pitch)
        truncated = not terminated and self.steps >= self.max_steps
        self.done = terminated or truncated
        return self._copy_obs(), reward, terminated, truncated, self._info(**extra)

    def _space(self, key: str) -> spaces.Space:
        if key == "seen_objects":
            return spaces.MultiBinary(len(self.object_vocabulary))
        if key == "seen_distance":
            return super()._space("visible_distance")
        if key == "seen_in_room":
            return super()._space("visible_in_room")
        if key == "steps":
            return spaces.Box(0, self.max_steps, (1,), np.int64)
        if key == "gps":   # no farther from the start than every step forward
            reach = self.max_steps * self.forward_step
            return spaces.Box(-reach, reach, (2,), np.float32)
        if key == "compass":
            return spaces.Box(-math.pi, math.pi, (1,), np.float32)
        return super()._space(key)

    def odometry(self) -> tuple[np.ndarray, np.ndarray]:
        """(gps, compass): the agent's position relative to its episode's start pose, in metres in the
        start's frame (forward, left), and its heading relative to the start's, in [-pi, pi)."""
        start, pose = self.start_pose, self.pose
        dx, dy = pose.x - start.x, pose.y - start.y
        cos, sin = math.cos(start.yaw), math.sin(start.yaw)
        gps = np.array([cos * dx + sin * dy, -sin * dx + cos * dy], dtype=np.float32)
        heading = (pose.yaw - start.yaw + math.pi) % (2 * math.pi) - math.pi
        # in float32 a heading just under pi rounds up to float32(pi), above pi: kept just under it
        return gps, np.clip(np.array([heading], dtype=np.float32), -_PI_BELOW, _PI_BELOW)

    @property
    def needs_visible(self) -> bool:
        return "seen_objects" in self.obs_keys

    @property
    def needs_distance(self) -> bool:
        return "seen_distance" in self.obs_keys or super().needs_distance

    @property
    def needs_in_room(self) -> bool:
        return "seen_in_room" in self.obs_keys or super().needs_in_room

    def _observation(self, pose, pitch: float = 0.0) -> dict:
        """The view's keys, ``seen_objects`` (the union of every view's visible objects so far),
        ``seen_distance`` (per label, the nearest it has been seen so far, in metres),
        ``seen_in_room`` (the union of every view's ``visible_in_room``), ``steps``
        (steps taken) and ``gps`` / ``compass`` (:meth:`odometry`)."""
        obs = self._view_obs(pose, pitch)
        if "visible_objects" in obs:
            self.seen = np.maximum(self.seen, obs["visible_objects"])
        if "visible_distance" in obs:
            self.seen_distance = np.minimum(self.seen_distance, obs["visible_distance"])
        if "visible_in_room" in obs:
            self.seen_in_room = np.maximum(self.seen_in_room, obs["visible_in_room"])
        obs["seen_objects"] = self.seen.copy()
        obs["seen_distance"] = self.seen_distance.copy()
        obs["seen_in_room"] = self.seen_in_room.copy()
        obs["steps"] = np.array([self.steps], dtype=np.int64)
        if "gps" in self.obs_keys or "compass" in self.obs_keys:
            obs["gps"], obs["compass"] = self.odometry()
        return {k: obs[k] for k in self.obs_keys}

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
