"""logreg-in-room: logreg-nearby on the labels seen in the agent's own room only."""

import numpy as np
import pytest

from agents import make_agent
from roomenv.envs.base import NOT_VISIBLE

ROOMS, VOCABULARY = ("bedroom", "living room"), ("bed", "sofa", "lamp")


def observation(distances: dict, in_room=()) -> dict:
    """What has been seen: {label: nearest distance in metres}, and which labels were seen in the room."""
    hot = np.zeros(len(VOCABULARY), np.int8)
    distance = np.full(len(VOCABULARY), NOT_VISIBLE, np.float32)
    for name, d in distances.items():
        hot[VOCABULARY.index(name)], distance[VOCABULARY.index(name)] = 1, d
    seen_in_room = np.zeros(len(VOCABULARY), np.int8)
    seen_in_room[[VOCABULARY.index(name) for name in in_room]] = 1
    return {"objects": hot, "seen_distance": distance, "seen_in_room": seen_in_room}


def test_only_the_labels_seen_in_the_room_count():
    agent = make_agent("logreg-in-room", ROOMS, VOCABULARY, "nyuClass")
    assert agent.C == 0.1 and agent.range_m == 3.0
    features = agent.features(observation({"bed": 0.0, "sofa": 1.5, "lamp": 4.0}, in_room=("sofa", "lamp")))
    np.testing.assert_allclose(features, [0, 1, 1, 0, 0.5, 0.0])
    # a flag without the object seen (not what the env gives) counts for nothing
    np.testing.assert_allclose(agent.features(observation({"sofa": 2.4}, in_room=("bed", "sofa"))), [0, 1, 0, 0, 0.2, 0])


def test_a_bed_seen_through_the_door_does_not_make_a_bedroom():
    """Bedrooms show their bed and a sofa through the door; living rooms their sofa and a bed through
    the door, as near: the same objects at the same distances, which logreg-nearby cannot tell apart
    and the in-room flags can."""
    seen = {"bed": 1.5, "sofa": 2.0}
    bedroom, living_room = observation(seen, in_room=("bed",)), observation(seen, in_room=("sofa",))
    examples = [(bedroom, 0)] * 10 + [(living_room, 1)] * 10
    in_room = make_agent("logreg-in-room", ROOMS, VOCABULARY, "nyuClass", C=10.0).fit(examples)
    nearby = make_agent("logreg-nearby", ROOMS, VOCABULARY, "nyuClass", C=10.0).fit(examples)
    assert np.argmax(in_room.scores(bedroom)) == 0 and np.argmax(in_room.scores(living_room)) == 1
    np.testing.assert_allclose(nearby.scores(bedroom), nearby.scores(living_room))


def test_bad_input_is_refused_by_name():
    agent = make_agent("logreg-in-room", ROOMS, VOCABULARY, "nyuClass")
    with pytest.raises(ValueError, match=r"reads 'seen_in_room' .* has only \['objects', 'seen_distance'\]"):
        agent.features({"objects": np.ones(3), "seen_distance": np.zeros(3)})
    with pytest.raises(ValueError, match=r"'seen_in_room' has shape \(4,\), expected \(3,\)"):
        agent.features({"objects": np.ones(3), "seen_distance": np.zeros(3), "seen_in_room": np.ones(4)})


def test_the_belief_trains_on_partial_views_with_their_in_room_flags(few_rooms):
    """As the belief: trained on the partial views of a turn in place carrying seen_in_room; in the env
    its belief is its scores for what was seen in the room, and it changes only when that does."""
    from eval.policy_eval import fit_belief_agent, make_active_env

    pytest.importorskip("sklearn")
    agent = fit_belief_agent("logreg-in-room", split="test", progress=False, view_env={"resolution": 48})
    env = make_active_env("test", agent, resolution=48, max_steps=14, progress=False)
    assert {"seen_distance", "seen_in_room"} <= set(env.observation_space.spaces)
    obs, _ = env.reset(seed=1)
    changes = 0
    for _ in range(12):
        new, *_ = env.step(1)
        assert (new["seen_in_room"] <= new["seen_objects"]).all()
        in_room_same = (new["seen_in_room"] == obs["seen_in_room"]).all()
        nearer = ((new["seen_distance"] < obs["seen_distance"]) & (new["seen_in_room"] > 0)).any()
        if in_room_same and not nearer:
            np.testing.assert_array_equal(new["belief"], obs["belief"])
        changes += int(not np.array_equal(new["belief"], obs["belief"]))
        obs = new
    assert changes >= 2
    env.close()
