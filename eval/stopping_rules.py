"""How much can *when to answer* gain with a given belief? An offline study of stopping rules on a
turn in place, the way a policy in ``RoomClassifyActive-v0`` sees a room when it never steps forward.

From each start pose the camera turns left through a full turn, and each heading's
``visible_objects`` is recorded once (:func:`record_turns`). Any turn direction's episode is then a
union of headings: turning left visits headings 0, 1, 2, ...; turning toward the deeper half of the
first view (as :class:`agents.ppo_features.MirrorFrame`'s "deeper-left" frame does) visits 0, -1, -2,
... when the first view is deeper on the right. :func:`belief_steps` scores what has been seen
after each turn with the belief's agent and describes each step by what a policy could know then
(:data:`FEATURES`).

:class:`StoppingRule` is an oracle-free rule learned from such episodes by backward induction
(least-squares Monte Carlo, as for American options): at turn t it answers when the predicted
chance that the belief is right now, less the step cost, is at least the predicted value of going
on. Fitted on one set of rooms and applied to another, it tells how much any policy that answers
from this belief could gain by stopping well; fitted and applied on the same rooms, it shows how
much of that gain is noise (``scripts/stopping_analysis.py`` prints both; docs/results.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.policies import RotatePolicy
from agents.ppo_features import deeper_on_right, depth_strips
from roomenv.errors import ConfigError

#: what describes step t of an episode (all known to a policy at that step)
FEATURES = ("top probability", "top-2 margin", "entropy", "labels seen", "labels new at this step",
            "steps since a label was new", "turns", "mean depth of the first view")
DIRECTIONS = ("left", "deeper")
#: the regressions' ridge penalty: small, so that a step cost of 0.01 is not lost in their shrinkage
RIDGE = 1e-3


@dataclass
class TurnRecord:
    """One full turn in place per episode: ``visible[e, k]`` the labels seen at heading k (k left
    turns from the start), ``strips[e]`` the first view's policy depth strips, ``labels[e]`` the
    room's label indices."""

    visible: np.ndarray
    strips: np.ndarray
    labels: list[list[int]]


def record_turns(env, plan, progress: bool = True) -> TurnRecord:
    """Turn left through 360 degrees from each (episode index, reset seed) of ``plan`` in ``env``
    (the active env with ``visible_objects`` and ``depth``)."""
    from tqdm.auto import tqdm

    missing = [k for k in ("visible_objects", "depth") if k not in env.observation_space.spaces]
    if missing:
        raise ConfigError(f"record_turns reads {missing}: add them to the env's obs_keys")
    turns = RotatePolicy(env).budget
    visible, strips, labels = [], [], []
    for index, seed in tqdm(plan, desc="turns in place", disable=not progress):
        obs, info = env.reset(seed=seed, options={"episode_index": index})
        strips.append(depth_strips(obs["depth"]))
        headings = [obs["visible_objects"].copy()]
        for _ in range(turns - 1):
            obs, *_ = env.step(1)   # turn left
            headings.append(obs["visible_objects"].copy())
        visible.append(headings)
        labels.append(sorted(info["label_indices"]))
    return TurnRecord(np.asarray(visible), np.asarray(strips), labels)


def heading_order(strips: np.ndarray, turns: int, direction: str) -> list[int]:
    """The headings an episode visits, turn by turn: ``left``, or toward the ``deeper`` half of the
    first view (the right when its four right strips are deeper on average, as MirrorFrame decides)."""
    if direction not in DIRECTIONS:
        raise ConfigError(f"direction must be one of {', '.join(DIRECTIONS)}, got {direction!r}")
    right = direction == "deeper" and deeper_on_right(strips)
    return [(-t) % turns if right else t for t in range(turns)]


def belief_steps(record: TurnRecord, agent, direction: str = "deeper") -> tuple[np.ndarray, np.ndarray]:
    """(X, correct): ``X[e, t]`` the :data:`FEATURES` of episode e after t turns, ``correct[e, t]``
    whether the belief's argmax (``agent.scores`` of what has been seen) is right then."""
    n_episodes, turns, _ = record.visible.shape
    X = np.zeros((n_episodes, turns, len(FEATURES)))
    correct = np.zeros((n_episodes, turns))
    for e in range(n_episodes):
        seen = np.zeros_like(record.visible[e, 0])
        last_new = 0
        for t, heading in enumerate(heading_order(record.strips[e], turns, direction)):
            new = int(np.count_nonzero((record.visible[e, heading] > 0) & (seen == 0)))
            seen = np.maximum(seen, record.visible[e, heading])
            scores = np.asarray(agent.scores({"objects": seen.copy()}), dtype=np.float64)
            p = np.exp(scores - scores.max())
            p /= p.sum()
            top = np.sort(p)[::-1]
            last_new = t if new else last_new
            X[e, t] = [top[0], top[0] - top[1], -(p * np.log(p + 1e-12)).sum(), np.count_nonzero(seen), new,
                       t - last_new, t, record.strips[e].mean()]
            correct[e, t] = int(np.argmax(scores)) in record.labels[e]
    return X, correct


class StoppingRule:
    """Answer at the first turn t where q_t(x) - cost (t + 1) >= c_t(x): q_t a ridge regression of
    "the belief is right now" on step t's features, c_t one of the value the rule itself gets by
    going on (fitted backward from the last turn); the same linear family for both, so that
    neither side of the comparison is shrunk more than the other. Steps count the answer, as the
    env does: answering after t turns takes t + 1 steps."""

    def __init__(self, step_cost: float):
        if not step_cost >= 0:
            raise ConfigError(f"step cost must be >= 0, got {step_cost!r}")
        self.step_cost = float(step_cost)

    def fit(self, X: np.ndarray, correct: np.ndarray) -> StoppingRule:
        from sklearn.linear_model import Ridge

        turns = X.shape[1]
        self.right_now = [Ridge(alpha=RIDGE).fit(X[:, t], correct[:, t]) for t in range(turns)]
        self.going_on = [None] * turns
        value = correct[:, -1] - self.step_cost * turns   # what answering at the last turn gets
        for t in range(turns - 2, -1, -1):
            self.going_on[t] = Ridge(alpha=RIDGE).fit(X[:, t], value)
            stop = self._stop(X[:, t], t)
            value = np.where(stop, correct[:, t] - self.step_cost * (t + 1), value)
        return self

    def _stop(self, x: np.ndarray, t: int) -> np.ndarray:
        return self.right_now[t].predict(x) - self.step_cost * (t + 1) >= self.going_on[t].predict(x)

    def stop_turns(self, X: np.ndarray) -> np.ndarray:
        """The turn each episode answers after (the last turn at the latest)."""
        turns = X.shape[1]
        stops = np.full(len(X), turns - 1)
        undecided = np.ones(len(X), dtype=bool)
        for t in range(turns - 1):
            now = undecided & self._stop(X[:, t], t)
            stops[now], undecided = t, undecided & ~now
        return stops


def score_stops(stops: np.ndarray, correct: np.ndarray) -> tuple[float, float]:
    """(accuracy, mean steps) when episode e answers after ``stops[e]`` turns."""
    return float(correct[np.arange(len(stops)), stops].mean()), float(np.mean(stops + 1))
