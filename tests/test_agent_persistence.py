"""Every registered agent and variant saves and loads: fit on toy rooms where trainable, save,
load into a fresh object, and the scores are equal (tiny models where a model is needed)."""

import numpy as np
import pytest

from agents import REGISTRY, VARIANTS, agent_class, make_agent
from roomenv import labels

ROOMS = labels.ROOM_LABELS
VOCAB = labels.vocabulary("nyuClass")


def room(names, spacing=0.5):
    rgb = np.random.default_rng(len(names) + sum(map(len, names))).integers(0, 255, (32, 32, 3), dtype=np.uint8)
    hot = np.zeros(len(VOCAB), dtype=np.int8)
    hot[[VOCAB.index(n) for n in names]] = 1
    ids = np.full(8, -1)
    ids[: len(names)] = [VOCAB.index(n) for n in names]
    positions = np.zeros((8, 3), np.float32)
    positions[: len(names), 0] = np.arange(len(names)) * spacing
    depth = np.full((32, 32), 1.0 + 0.7 * len(names), np.float32) + np.linspace(0, 0.5, 32, dtype=np.float32)
    distance = np.full(len(VOCAB), 1000.0, np.float32)   # how near each label was seen (the active env's)
    distance[ids[: len(names)]] = 0.5 + np.arange(len(names)) * spacing
    in_room = hot.copy()   # what the active env saw in the agent's room: all but a door seen through another
    in_room[VOCAB.index("door")] = 0
    return {"rgb": rgb, "depth": depth, "objects": hot, "visible_objects": hot, "seen_distance": distance,
            "seen_in_room": in_room,
            "object_labels": ids, "object_mask": (ids >= 0).astype(np.int8),
            "object_positions": positions, "room_size": np.array([4.0, 3.0, 2.5], np.float32)}


TOY = ([(room(["stove", "refrigerator", "door", "sink"]), ROOMS.index("kitchen"))] * 6
       + [(room(["toilet", "sink", "door", "towel"]), ROOMS.index("bathroom"))] * 6
       + [(room(["bed", "lamp", "door", "pillow"]), ROOMS.index("bedroom"))] * 6
       + [(room(["door", "picture"]), ROOMS.index("hallway"))] * 6)
PROBES = [room(["stove", "sink"]), room(["toilet", "towel", "door"], spacing=3.0), room(["bed"])]
NEEDS_LM = {"zero-shot-lm", "structured-lm", "zero-shot-ensemble"}
NEEDS_VLM = {"clip": "tiny_clip", "blip-vqa": "tiny_blip", "blip2-caption": "tiny_blip2"}
FAST = {"graphsage": {"epochs": 20}, "embedding-mlp": {"epochs": 3}, "structured-lm": {"epochs": 1},
        "blip-vqa": {"epochs": 1, "lr": 1e-3},
        "ensemble": {"member_options": {"embedding-mlp": {"epochs": 3}, "graphsage": {"epochs": 20}}}}


def options_for(name, tiny_lm, request):
    base = VARIANTS.get(name, (name, {}))[0]
    options = dict(FAST.get(base, {}))
    if base in NEEDS_LM:
        options["model"] = tiny_lm
    if base in NEEDS_VLM:
        options["model"] = request.getfixturevalue(NEEDS_VLM[base])
    if base == "zero-shot-lm":
        options["dtype"] = "float32"
    return options


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted([*REGISTRY, *VARIANTS]))
def test_every_agent_round_trips_through_save_and_load(name, tiny_lm, tmp_path, request):
    agent = make_agent(name, ROOMS, VOCAB, "nyuClass", **options_for(name, tiny_lm, request))
    if agent.trainable:
        agent.fit(TOY)
    path = tmp_path / f"{name}.pkl"
    agent.save(path)
    expected = [agent.scores(o) for o in PROBES]
    again = agent_class(name).load(path)
    assert type(again) is type(agent)
    for probe, want in zip(PROBES, expected):
        got = again.scores(probe)
        assert got.shape == (len(ROOMS),) and np.all(np.isfinite(got))
        np.testing.assert_allclose(got, want, atol=1e-5)


def test_load_names_a_missing_foreign_or_broken_file(tmp_path):
    from agents.base import Agent
    from agents.baselines import LogRegAgent, MajorityAgent
    from roomenv.errors import ConfigError, MissingFileError

    agent = make_agent("logreg", ROOMS, VOCAB, "nyuClass").fit(TOY)
    agent.save(tmp_path / "logreg.pkl")
    with pytest.raises(ConfigError, match=r"logreg.pkl holds an agent of class agents.baselines:LogRegAgent, not "
                                          r"agents.baselines:MajorityAgent"):
        MajorityAgent.load(tmp_path / "logreg.pkl")
    again = Agent.load(tmp_path / "logreg.pkl")   # the base class loads any agent, as its own class
    assert type(again) is LogRegAgent
    np.testing.assert_allclose(again.scores(PROBES[0]), agent.scores(PROBES[0]))
    with pytest.raises(MissingFileError, match="agent file not found: .*absent.pkl"):
        LogRegAgent.load(tmp_path / "absent.pkl")
    (tmp_path / "text.pkl").write_text("not a pickle")
    with pytest.raises(ConfigError, match=r"text.pkl: not an agent file written by Agent.save \(UnpicklingError"):
        LogRegAgent.load(tmp_path / "text.pkl")
    import pickle

    (tmp_path / "gone.pkl").write_bytes(pickle.dumps({"agent_class": "agents.nowhere:GoneAgent", "state": {}}))
    with pytest.raises(ConfigError, match=r"gone.pkl holds an agent of class 'agents.nowhere:GoneAgent', which this"):
        Agent.load(tmp_path / "gone.pkl")
    (tmp_path / "list.pkl").write_bytes(pickle.dumps([1, 2]))
    with pytest.raises(ConfigError, match=r"list.pkl: not an agent file written by Agent.save \(it holds a list\)"):
        LogRegAgent.load(tmp_path / "list.pkl")
    # written before agent files named their class: its own class loads it; the base class cannot know it
    (tmp_path / "old.pkl").write_bytes(pickle.dumps(agent.__getstate__()))
    np.testing.assert_allclose(LogRegAgent.load(tmp_path / "old.pkl").scores(PROBES[0]), agent.scores(PROBES[0]))
    with pytest.raises(ConfigError, match=r"old.pkl was written before agent files named their class: load it "
                                          r"with the agent's own class"):
        Agent.load(tmp_path / "old.pkl")
    # a dict, or a class record, whose state is not an agent's (before: loaded as a broken agent, or a TypeError)
    for name, saved in (("dict", {"C": 1.0}), ("state", {"agent_class": "agents.baselines:LogRegAgent", "state": 5})):
        (tmp_path / f"{name}.pkl").write_bytes(pickle.dumps(saved))
        with pytest.raises(ConfigError, match=rf"{name}.pkl: not an agent file written by Agent.save \(its state "
                                              r"lacks \['room_labels', 'object_vocabulary', 'label_space'\]\)"):
            LogRegAgent.load(tmp_path / f"{name}.pkl")
