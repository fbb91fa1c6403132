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
    (tmp_path / "text.agent").write_text("not an agent")
    with pytest.raises(ConfigError, match=r"text.agent: not an agent file written by Agent.save \(not an .npz archive\)"):
        LogRegAgent.load(tmp_path / "text.agent")


def _agent_document(path, document, **arrays):
    import json

    with open(path, "wb") as handle:   # np.savez would add .npz to a path
        np.savez(handle, __roomenv_agent__=np.array(json.dumps(document)), **arrays)


def test_agent_files_hold_json_and_arrays_and_name_what_is_wrong(tmp_path):
    """An agent file is an .npz of a JSON document and arrays; each way a file can be wrong is named."""
    import json
    import zipfile

    from agents.agent_file import AgentFileError
    from agents.base import Agent
    from agents.baselines import LogRegAgent

    agent = make_agent("logreg", ROOMS, VOCAB, "nyuClass").fit(TOY)
    agent.save(tmp_path / "logreg.agent")
    with zipfile.ZipFile(tmp_path / "logreg.agent") as archive:
        assert all(name.endswith(".npy") for name in archive.namelist())
    with np.load(tmp_path / "logreg.agent", allow_pickle=False) as data:   # readable with no pickle at all
        document = json.loads(str(data["__roomenv_agent__"][()]))
    assert document["agent_class"] == "agents.baselines:LogRegAgent" and document["version"] == 1
    base = {"format": "roomenv-agent", "version": 1, "agent_class": "agents.baselines:LogRegAgent"}
    cases = {
        "gone": ({**base, "agent_class": "agents.nowhere:GoneAgent", "state": {"__t": "dict", "v": []}},
                 r"holds an agent of class 'agents.nowhere:GoneAgent', which this roomenv does not have"),
        "os": ({**base, "agent_class": "os:system", "state": {"__t": "dict", "v": []}},
               r"holds an agent of class 'os:system', which this roomenv does not have"),
        "foreign": ({**base, "state": {"__t": "object", "class": "subprocess:Popen", "state": {"__t": "dict", "v": []}}},
                    r"names a class 'subprocess:Popen', which is not a roomenv, scikit-learn or torch.nn class"),
        "version": ({**base, "version": 7, "state": {}}, r"format version 7; this roomenv reads version 1"),
        "state": ({**base, "state": 5}, r"its state is not a dict"),
        "lacks": ({**base, "state": {"__t": "dict", "v": [["C", 1.0]]}},
                  r"its state lacks \['room_labels', 'object_vocabulary', 'label_space'\]"),
        "array": ({**base, "state": {"__t": "array", "ref": "a9"}}, r"refers to an array 'a9' it does not hold"),
        "kind": ({**base, "state": {"__t": "lambda"}}, r"an entry of unknown kind 'lambda'"),
        "generator": ({**base, "state": {"__t": "generator", "state": {"__t": "dict", "v": [["bit_generator", "X"]]}}},
                      r"unknown random generator 'X'"),
    }
    for name, (doc, message) in cases.items():
        _agent_document(tmp_path / f"{name}.agent", doc)
        with pytest.raises(AgentFileError, match=rf"{name}.agent.*{message}"):
            Agent.load(tmp_path / f"{name}.agent")
    with open(tmp_path / "plain.agent", "wb") as handle:   # an .npz, but not an agent's
        np.savez(handle, x=np.zeros(3))
    with pytest.raises(AgentFileError, match=r"plain.agent: not an agent file written by Agent.save \(KeyError"):
        LogRegAgent.load(tmp_path / "plain.agent")
    _agent_document(tmp_path / "objects.agent", {**base, "state": {"__t": "array", "ref": "a0"}},
                    a0=np.array([{"x": 1}], dtype=object))
    with pytest.raises(AgentFileError, match=r"objects.agent.*array 'a0'.*allow_pickle"):
        LogRegAgent.load(tmp_path / "objects.agent")


_RAN: list = []


def _ran(what):
    _RAN.append(what)


class _Payload:
    """Unpickling this calls _ran (by reference): the stand-in for a hostile file's os.system."""

    def __reduce__(self):
        return (_ran, ("ran",))


def test_a_pickled_agent_is_refused_before_any_of_it_runs(tmp_path, capsys):
    """A pickle (roomenv's old agent files, or a hostile one) is never unpickled by Agent.load; the
    refusal says how to convert a file you trust, and only the convert command unpickles, when asked."""
    import pickle

    from agents.agent_file import AgentFileError
    from agents.base import Agent
    from agents.baselines import LogRegAgent
    from eval.cli import main

    _RAN.clear()
    (tmp_path / "hostile.pkl").write_bytes(pickle.dumps({"agent_class": "agents.baselines:LogRegAgent",
                                                         "state": {"x": _Payload()}}))
    with pytest.raises(AgentFileError, match=r"hostile.pkl is a pickle .*roomenv does not open them.*roomenv agent "
                                             r"convert .*hostile.pkl NEW.agent"):
        Agent.load(tmp_path / "hostile.pkl")
    assert _RAN == []
    assert main(["agent", "convert", str(tmp_path / "hostile.pkl"), str(tmp_path / "new.agent")]) == 1
    assert "pass --trust-pickle" in capsys.readouterr().err and _RAN == []
    # an agent file of roomenv before 0.4 (a pickle of its class name and state), trusted and converted once
    agent = make_agent("logreg", ROOMS, VOCAB, "nyuClass").fit(TOY)
    old = {"agent_class": "agents.baselines:LogRegAgent", "state": agent.__getstate__()}
    (tmp_path / "old.pkl").write_bytes(pickle.dumps(old))
    with pytest.raises(AgentFileError, match="is a pickle"):
        LogRegAgent.load(tmp_path / "old.pkl")
    assert main(["agent", "convert", str(tmp_path / "old.pkl"), str(tmp_path / "new.agent"), "--trust-pickle"]) == 0
    assert "wrote" in capsys.readouterr().out
    np.testing.assert_allclose(LogRegAgent.load(tmp_path / "new.agent").scores(PROBES[0]), agent.scores(PROBES[0]))
    (tmp_path / "list.pkl").write_bytes(pickle.dumps([1, 2]))
    assert main(["agent", "convert", str(tmp_path / "list.pkl"), str(tmp_path / "x.agent"), "--trust-pickle"]) == 1
    assert "not an agent pickle written by roomenv" in capsys.readouterr().err


def test_saving_refuses_a_state_an_agent_file_cannot_hold(tmp_path):
    from agents.agent_file import AgentFileError

    agent = make_agent("majority", ROOMS, VOCAB, "nyuClass").fit(TOY)
    agent.extra = open   # a builtin function: no agent file may name it
    with pytest.raises(AgentFileError, match=r"an agent file stores only roomenv, scikit-learn and torch.nn "
                                             r"objects, not a builtins:builtin_function_or_method"):
        agent.save(tmp_path / "x.agent")
    agent.extra = np.array([object()])
    with pytest.raises(AgentFileError, match="an array of Python objects"):
        agent.save(tmp_path / "x.agent")


def test_a_model_zip_given_as_an_agent_file_is_one_line(tmp_path):
    import zipfile

    from agents.agent_file import AgentFileError
    from agents.base import Agent

    with zipfile.ZipFile(tmp_path / "model.zip", "w") as archive:   # what --belief-file model.zip hands it
        archive.writestr("data", "{}")
        archive.writestr("policy.pth", b"weights")
    with pytest.raises(AgentFileError, match=r"model.zip: not an agent file written by Agent.save \(KeyError") as caught:
        Agent.load(tmp_path / "model.zip")
    assert "\n" not in str(caught.value)
