"""Policies for ``RoomClassifyActive-v0``: where to look and when to answer. One interface -
``reset()``, ``act(observation) -> action`` - for scripted and learned policies alike. Scripted
policies answer with the argmax of the observation's ``belief`` (see ``roomenv.wrappers.RoomBelief``).

* ``answer-now``: answer from the first view.
* ``rotate``: turn left in place through 360 degrees (12 turns of 30 degrees by default), then answer.
* ``random-walk``: ``budget`` random moves (forward, left, right; seeded), then answer.
* ``greedy`` (oracle-free: it reads only the observation's belief and depth): turn through 360
  degrees remembering how far the camera sees in each heading, then turn toward the heading with
  the most free space ahead (the deepest view: most of the room not yet seen up close), walk
  forward while the way ahead is clear (up to ``walk`` steps), and answer; it answers early when the
  belief's top probability reaches ``confident``.
* ``ppo``: a stable-baselines3 PPO or sb3-contrib RecurrentPPO model (``agents.ppo``), loaded from
  its zip; a recurrent model's LSTM state starts afresh at every episode.
"""

from __future__ import annotations

import importlib
import math

import numpy as np

from roomenv.errors import ConfigError

#: the active env's settings for policies (128x128: the speed target's resolution)
POLICY_ENV = dict(resolution=128, max_steps=20, step_cost=0.01)


class Policy:
    name = "policy"

    def __init__(self, env):
        base = env.unwrapped
        if not hasattr(base, "n_moves"):
            raise ConfigError(f"{self.name} acts in RoomClassifyActive-v0, not in {type(base).__name__}")
        self.n_moves, self.turn = base.n_moves, base.turn

    def reset(self):
        """Called at the start of every episode."""

    def answer(self, obs) -> int:
        if "belief" not in obs:
            raise ConfigError(f"{self.name} answers from the observation's 'belief': wrap the env in RoomBelief")
        return self.n_moves + int(np.argmax(obs["belief"]))

    def act(self, obs) -> int:
        raise NotImplementedError


class AnswerNowPolicy(Policy):
    name = "answer-now"

    def act(self, obs) -> int:
        return self.answer(obs)


class MoveThenAnswerPolicy(Policy):
    """``budget`` moves chosen by ``move()``, then the belief's answer."""

    def __init__(self, env, budget: int):
        super().__init__(env)
        self.budget, self.taken = int(budget), 0

    def reset(self):
        self.taken = 0

    def move(self) -> int:
        raise NotImplementedError

    def act(self, obs) -> int:
        if self.taken < self.budget:
            self.taken += 1
            return self.move()
        return self.answer(obs)


class RotatePolicy(MoveThenAnswerPolicy):
    name = "rotate"

    def __init__(self, env):
        super().__init__(env, budget=0)
        self.budget = max(1, round(2 * math.pi / self.turn))   # a full turn in place

    def move(self) -> int:
        return 1          # turn left


class RandomWalkPolicy(MoveThenAnswerPolicy):
    name = "random-walk"

    def __init__(self, env, budget: int = 12, seed: int = 0):
        super().__init__(env, budget)
        self.rng = np.random.default_rng(seed)

    def move(self) -> int:
        return int(self.rng.choice([0, 0, 1, 2]))   # forward twice as often as each turn


class GreedyPolicy(Policy):
    name = "greedy"

    def __init__(self, env, confident: float = 0.9, walk: int = 4, clear: float = 1.0):
        super().__init__(env)
        if "depth" not in env.observation_space.spaces:
            raise ConfigError("greedy reads 'depth' (how far it sees each way): add it to the env's obs_keys")
        self.confident, self.walk, self.clear = float(confident), int(walk), float(clear)
        self.n_turns = max(1, round(2 * math.pi / self.turn))
        self.max_steps = int(env.unwrapped.max_steps)
        self.reset()

    def reset(self):
        self.depths, self.plan, self.steps = [], None, 0

    @staticmethod
    def ahead(obs) -> float:
        """Median depth of the middle third of the view: how far the way ahead is clear."""
        depth = np.asarray(obs["depth"])
        h, w = depth.shape
        return float(np.median(depth[h // 3: 2 * h // 3, w // 3: 2 * w // 3]))

    def act(self, obs) -> int:
        self.steps += 1
        belief = np.exp(np.asarray(obs["belief"], dtype=np.float64))
        if belief.max() / belief.sum() >= self.confident or self.steps >= self.max_steps:
            return self.answer(obs)
        if len(self.depths) < self.n_turns:            # look around first
            self.depths.append(self.ahead(obs))
            return 1
        if self.plan is None:                          # then face the deepest heading (shortest way)
            best = int(np.argmax(self.depths))         # heading k: k left turns from the start
            turns = best if best <= self.n_turns // 2 else best - self.n_turns
            self.plan = [1] * turns if turns >= 0 else [2] * -turns
            self.walked = 0
        if self.plan:
            return self.plan.pop(0)
        if self.walked < self.walk and self.ahead(obs) > self.clear:
            self.walked += 1
            return 0
        return self.answer(obs)


POLICIES = {"answer-now": AnswerNowPolicy, "rotate": RotatePolicy, "random-walk": RandomWalkPolicy,
            "greedy": GreedyPolicy}


def check_policy_name(name: str) -> str:
    """``name`` if it names a scripted policy or a PPO model's zip; else a ConfigError listing them."""
    if not name.endswith(".zip") and name not in POLICIES:
        raise ConfigError(f"unknown policy {name!r}; available: {', '.join(POLICIES)}, or a PPO model's .zip")
    return name


#: the class that plays a PPO model's zip (imported when one is asked for: it needs stable-baselines3)
ZIP_POLICY = "agents.ppo:PPOPolicy"


def make_policy(name: str, env, **options) -> Policy:
    """A scripted policy by name, or a PPO model by the path of its zip."""
    if check_policy_name(name).endswith(".zip"):
        module, cls = ZIP_POLICY.split(":")
        return getattr(importlib.import_module(module), cls)(env, name, **options)
    return POLICIES[name](env, **options)
