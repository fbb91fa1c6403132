"""Policies for ``RoomClassifyActive-v0``: where to look and when to answer. One interface -
``reset()``, ``act(observation) -> action`` - for scripted and learned policies alike. Scripted
policies answer with the argmax of the observation's ``belief`` (see ``roomenv.wrappers.RoomBelief``).

* ``answer-now``: answer from the first view.
* ``rotate``: turn left in place through 360 degrees (12 turns of 30 degrees by default), then answer.
* ``random-walk``: ``budget`` random moves (forward, left, right; seeded), then answer.
"""

from __future__ import annotations

import math

import numpy as np

from roomenv.errors import ConfigError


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


class RotatePolicy(Policy):
    name = "rotate"

    def __init__(self, env):
        super().__init__(env)
        self.turns = max(1, round(2 * math.pi / self.turn))
        self.done_turns = 0

    def reset(self):
        self.done_turns = 0

    def act(self, obs) -> int:
        if self.done_turns < self.turns:
            self.done_turns += 1
            return 1          # turn left
        return self.answer(obs)


class RandomWalkPolicy(Policy):
    name = "random-walk"

    def __init__(self, env, budget: int = 12, seed: int = 0):
        super().__init__(env)
        self.budget, self.rng = int(budget), np.random.default_rng(seed)
        self.moves = 0

    def reset(self):
        self.moves = 0

    def act(self, obs) -> int:
        if self.moves < self.budget:
            self.moves += 1
            return int(self.rng.choice([0, 0, 1, 2]))   # forward twice as often as each turn
        return self.answer(obs)


POLICIES = {"answer-now": AnswerNowPolicy, "rotate": RotatePolicy, "random-walk": RandomWalkPolicy}


def make_policy(name: str, env, **options) -> Policy:
    if name not in POLICIES:
        raise ConfigError(f"unknown policy {name!r}; available: {', '.join(POLICIES)}")
    return POLICIES[name](env, **options)
