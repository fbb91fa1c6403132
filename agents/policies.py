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


POLICIES = {"answer-now": AnswerNowPolicy, "rotate": RotatePolicy, "random-walk": RandomWalkPolicy}


def make_policy(name: str, env, **options) -> Policy:
    if name not in POLICIES:
        raise ConfigError(f"unknown policy {name!r}; available: {', '.join(POLICIES)}")
    return POLICIES[name](env, **options)
