"""The offline study of when to answer (eval/stopping_rules.py)."""

import gymnasium as gym
import numpy as np
import pytest

import roomenv  # noqa: F401
from eval.stopping_rules import FEATURES, StoppingRule, TurnRecord, belief_steps, heading_order, score_stops
from roomenv.errors import ConfigError


def synthetic_episodes(n=300, turns=6, seed=0):
    """The belief turns right at turn k (and stays right); feature 0 says whether it is right now."""
    rng = np.random.default_rng(seed)
    k = rng.integers(0, turns, n)
    correct = (np.arange(turns)[None, :] >= k[:, None]).astype(float)
    X = rng.normal(size=(n, turns, 3))
    X[:, :, 0] = correct
    return X, correct, k


def test_a_rule_that_is_told_when_the_belief_turns_right_answers_then():
    X, correct, k = synthetic_episodes()
    stops = StoppingRule(0.01).fit(X, correct).stop_turns(X)
    np.testing.assert_array_equal(stops, k)
    assert score_stops(stops, correct) == (1.0, pytest.approx(k.mean() + 1))


def test_a_dear_step_makes_the_rule_answer_at_once():
    X, correct, _ = synthetic_episodes()
    stops = StoppingRule(0.5).fit(X, correct).stop_turns(X)
    assert (stops == 0).all()
    assert score_stops(stops, correct) == (correct[:, 0].mean(), 1.0)
    with pytest.raises(ConfigError, match="step cost must be >= 0, got -1"):
        StoppingRule(-1)


def test_a_free_step_makes_the_rule_wait_for_the_last_turn_when_looking_pays():
    X, correct, _ = synthetic_episodes()
    X[:, :, 0] = 0.0    # nothing tells the rule when the belief is right: waiting is right
    stops = StoppingRule(0.0).fit(X, correct).stop_turns(X)
    assert (stops == X.shape[1] - 1).all()


def test_told_nothing_the_rule_answers_where_accuracy_less_the_step_cost_peaks():
    accuracy = [0.30, 0.50, 0.60, 0.65, 0.68, 0.70]   # less 0.04 per step: 0.26 0.42 0.48 0.49 0.48 0.46
    correct = np.array([[e < 100 * a for a in accuracy] for e in range(100)], dtype=float)
    X = np.zeros((100, len(accuracy), 1))
    stops = StoppingRule(0.04).fit(X, correct).stop_turns(X)
    assert (stops == 3).all()
    assert score_stops(stops, correct) == (pytest.approx(0.65), 4.0)   # 3 turns and the answer
    assert (StoppingRule(0.11).fit(X, correct).stop_turns(X) == 1).all()   # 0.19 0.28 0.27 ...


def test_heading_order_turns_toward_the_deeper_half():
    deeper_right = np.array([1, 1, 1, 1, 3, 3, 3, 3], dtype=float)
    assert heading_order(deeper_right, 12, "left") == list(range(12))
    assert heading_order(deeper_right, 12, "deeper") == [0, 11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1]
    assert heading_order(deeper_right[::-1], 12, "deeper") == list(range(12))
    with pytest.raises(ConfigError, match="direction must be one of left, deeper, got 'up'"):
        heading_order(deeper_right, 12, "up")


class OneLabelScorer:
    """Scores room label 0 by how many objects have been seen, label 1 by whether object 2 has."""

    def scores(self, observation):
        objects = observation["objects"]
        raw = np.array([0.5 * objects.sum(), 3.0 * objects[2], 0.0])
        return raw - np.log(np.exp(raw).sum())


def test_belief_steps_describe_each_turn_of_the_chosen_direction():
    visible = np.zeros((1, 4, 5))
    visible[0, 0, 0] = visible[0, 1, 1] = visible[0, 3, 2] = 1    # heading 3 is one turn right
    record = TurnRecord(visible, np.array([[1, 1, 3, 3]], dtype=float), [[1]])
    X, correct = belief_steps(record, OneLabelScorer(), "deeper")   # the right is deeper: 0, 3, 2, 1
    assert X.shape == (1, 4, len(FEATURES))
    np.testing.assert_array_equal(X[0, :, FEATURES.index("labels seen")], [1, 2, 2, 3])
    np.testing.assert_array_equal(X[0, :, FEATURES.index("labels new at this step")], [1, 1, 0, 1])
    np.testing.assert_array_equal(X[0, :, FEATURES.index("steps since a label was new")], [0, 0, 1, 0])
    np.testing.assert_array_equal(X[0, :, FEATURES.index("turns")], [0, 1, 2, 3])
    np.testing.assert_array_equal(correct[0], [0, 1, 1, 1])        # object 2 is seen at the first turn
    _, left = belief_steps(record, OneLabelScorer(), "left")        # 0, 1, 2, 3: object 2 only at the end
    np.testing.assert_array_equal(left[0], [0, 0, 0, 1])


@pytest.mark.slow
def test_recorded_turns_are_what_the_env_shows():
    from eval.stopping_rules import record_turns

    env = gym.make("RoomClassifyActive-v0", split="test", resolution=32, max_steps=20,
                   obs_keys=("visible_objects", "seen_objects", "depth", "steps"))
    record = record_turns(env, [(3, 5), (7, 6)], progress=False)
    assert record.visible.shape[:2] == (2, 12) and record.strips.shape == (2, 8)
    for e, (index, seed) in enumerate([(3, 5), (7, 6)]):
        obs, info = env.reset(seed=seed, options={"episode_index": index})
        assert record.labels[e] == sorted(info["label_indices"])
        np.testing.assert_array_equal(record.visible[e, 0], obs["visible_objects"])
        for _ in range(11):
            obs, *_ = env.step(1)
        np.testing.assert_array_equal(record.visible[e, 11], obs["visible_objects"])
        np.testing.assert_array_equal(record.visible[e].max(0), obs["seen_objects"])   # the union of the turn
    with pytest.raises(ConfigError, match=r"record_turns reads \['depth'\]"):
        record_turns(gym.make("RoomClassifyActive-v0", split="test", resolution=32,
                              obs_keys=("visible_objects", "steps")), [(0, 0)], progress=False)
    env.close()


def test_the_analysis_script_refuses_bad_arguments_by_name(capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "stopping_analysis.py"
    spec = importlib.util.spec_from_file_location("stopping_analysis", path)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    for argv, message in ((["--costs", "0.01,x"], "step costs are numbers separated by commas, got '0.01,x'"),
                          (["--costs", "-0.1"], "step costs must be >= 0, got '-0.1'"),
                          (["--starts", "0"], "a positive whole number, got '0'")):
        with pytest.raises(SystemExit) as exit_:
            script.main(argv)
        assert exit_.value.code == 2 and message in capsys.readouterr().err
