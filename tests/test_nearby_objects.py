"""logreg-nearby: a logistic regression on what has been seen and how near."""

import numpy as np
import pytest

from agents import make_agent
from roomenv.envs.base import NOT_VISIBLE

ROOMS, VOCABULARY = ("bedroom", "living room"), ("bed", "sofa", "lamp")


def observation(distances: dict) -> dict:
    """What has been seen: {label: nearest distance in metres}."""
    hot = np.zeros(len(VOCABULARY), np.int8)
    distance = np.full(len(VOCABULARY), NOT_VISIBLE, np.float32)
    for name, d in distances.items():
        hot[VOCABULARY.index(name)], distance[VOCABULARY.index(name)] = 1, d
    return {"objects": hot, "seen_distance": distance}


def test_features_are_the_objects_and_their_nearness():
    agent = make_agent("logreg-nearby", ROOMS, VOCABULARY, "nyuClass")
    assert agent.C == 0.1 and agent.range_m == 3.0
    features = agent.features(observation({"bed": 0.0, "sofa": 1.5, "lamp": 4.0}))
    np.testing.assert_allclose(features, [1, 1, 1, 1.0, 0.5, 0.0])
    np.testing.assert_allclose(agent.features(observation({"sofa": 2.4})), [0, 1, 0, 0, 0.2, 0])


def test_it_tells_a_near_bed_from_one_seen_far_off_where_objects_alone_cannot():
    """Bedrooms show their bed near, living rooms a bed far off through a door: the same objects."""
    rng = np.random.default_rng(0)
    examples = [(observation({"bed": rng.uniform(0.5, 2.0), "lamp": 2.0}), 0) for _ in range(20)]
    examples += [(observation({"bed": rng.uniform(4.0, 8.0), "lamp": 2.0}), 1) for _ in range(20)]
    nearby = make_agent("logreg-nearby", ROOMS, VOCABULARY, "nyuClass", C=10.0).fit(examples)
    plain = make_agent("logreg", ROOMS, VOCABULARY, "nyuClass", C=10.0).fit(examples)
    near, far = observation({"bed": 1.0, "lamp": 2.0}), observation({"bed": 6.0, "lamp": 2.0})
    assert np.argmax(nearby.scores(near)) == 0 and np.argmax(nearby.scores(far)) == 1
    np.testing.assert_allclose(plain.scores(near), plain.scores(far))   # the same multi-hot


def test_bad_input_is_refused_by_name():
    agent = make_agent("logreg-nearby", ROOMS, VOCABULARY, "nyuClass")
    with pytest.raises(ValueError, match=r"reads 'seen_distance' .* has only \['objects'\]: use RoomClassifyActive-v0"):
        agent.features({"objects": np.ones(3)})
    with pytest.raises(ValueError, match=r"'seen_distance' has shape \(2,\), expected \(3,\)"):
        agent.features({"objects": np.ones(3), "seen_distance": np.zeros(2)})
    with pytest.raises(ValueError, match="range_m must be"):
        make_agent("logreg-nearby", ROOMS, VOCABULARY, "nyuClass", range_m=0)
