import json

import numpy as np
import pytest

from eval.cli import main
from eval.metrics import confusion_matrix, macro_f1, room_prediction, summarise

ROWS = ([{"room": "kitchen", "objects": ["stove", "refrigerator", "sink", "door"]}] * 12
        + [{"room": "bathroom", "objects": ["toilet", "sink", "towel", "door"]}] * 12
        + [{"room": "bedroom", "objects": ["bed", "pillow", "lamp", "door"]}] * 12
        + [{"room": "bedroom", "objects": ["bed", "chair", "door"]}] * 3)


@pytest.fixture
def jsonl_pair(tmp_path):
    train, evaluation = tmp_path / "train.jsonl", tmp_path / "eval.jsonl"
    train.write_text("".join(json.dumps(r) + "\n" for r in ROWS))
    evaluation.write_text("".join(json.dumps(r) + "\n" for r in ROWS[::3]))
    return train, evaluation


def test_room_wise_sums_scores_not_votes():
    # two views weakly prefer label 0, one view strongly prefers label 1: the sum picks 1
    scores = np.log(np.array([[0.55, 0.45], [0.55, 0.45], [0.05, 0.95]]))
    assert room_prediction(scores) == 1
    summary = summarise([{"label": 1, "view_scores": scores}], ["a", "b"])
    assert summary["accuracy"] == 1.0 and summary["image_accuracy"] == pytest.approx(1 / 3)


def test_a_room_with_several_ground_truths_accepts_any_of_them():
    # a scene-graph room that is both dining room (0) and kitchen (1); a bedroom (2) answered kitchen
    scores = np.log(np.array([[0.1, 0.8, 0.1]]))
    rooms = [{"label": 0, "labels": [0, 1], "view_scores": scores}, {"label": 2, "labels": [2], "view_scores": scores}]
    summary = summarise(rooms, ["dining room", "kitchen", "bedroom"])
    assert summary["accuracy"] == 0.5 and summary["image_accuracy"] == 0.5
    assert summary["confusion"] == [[0, 0, 0], [0, 1, 0], [0, 1, 0]]   # credited to the label it got right


def test_macro_f1_and_confusion():
    matrix = confusion_matrix([0, 0, 1, 1], [0, 1, 1, 1], 3)
    assert matrix.tolist() == [[1, 1, 0], [0, 2, 0], [0, 0, 0]]
    assert macro_f1(matrix) == pytest.approx((2 / 3 + 0.8) / 2)


def test_bench_contract_on_room_object_files(jsonl_pair, tmp_path, capsys):
    train, evaluation = jsonl_pair
    out = tmp_path / "bench"
    code = main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(evaluation),
                 "--label-space", "nyuClass", "--agents", "majority,logreg,statistical", "--out", str(out),
                 "--quiet"])
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    for name in ("majority", "logreg", "statistical"):
        row = results["agents"][name]
        assert set(row) >= {"accuracy", "image_accuracy", "macro_f1", "n_rooms", "seconds_per_room", "per_class"}
        assert row["n_rooms"] == 13
    assert results["agents"]["logreg"]["accuracy"] == 1.0
    assert results["agents"]["majority"]["accuracy"] < 0.6
    import numpy
    import sklearn

    environment = results["environment"]   # what the numbers were computed with
    assert environment["packages"]["numpy"] == numpy.__version__
    assert environment["packages"]["scikit-learn"] == sklearn.__version__
    assert environment["python"].count(".") == 2 and environment["platform"]
    assert isinstance(environment["differs_from_lock"], dict)    # the repository's requirements.lock was read
    assert (out / "results.csv").read_text().startswith("agent,accuracy,image_accuracy")
    assert "| logreg | **100.0%** |" in (out / "results.md").read_text()
    assert (out / "confusion_logreg.png").is_file() and (out / "per_class_accuracy.png").is_file()
    assert "| method |" in capsys.readouterr().out


def test_bench_holdout_generalisation(jsonl_pair, tmp_path):
    train, evaluation = jsonl_pair
    out = tmp_path / "holdout"
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(evaluation),
                 "--agents", "logreg", "--holdout-objects", "bed", "--out", str(out), "--quiet"]) == 0
    results = json.loads((out / "results.json").read_text())
    row = results["agents"]["logreg"]
    assert row["n_rooms"] == 5                 # only bedrooms (whose informative objects include bed)
    assert row["n_train_rooms"] == 24          # bedrooms left the training set
    assert row["accuracy"] == 0.0              # never saw a bedroom: the paper's hard setting


def test_bench_few_objects_keeps_one_to_n_labels_per_room(jsonl_pair, tmp_path):
    from eval.benchmark import few_objects

    hot = np.zeros(10, dtype=np.int8)
    hot[[1, 3, 5, 7]] = 1
    structure = {"objects": hot, "object_labels": np.array([1, 3, 3, 5, 7, 0]),
                 "object_mask": np.array([1, 1, 1, 1, 1, 0], dtype=np.int8)}
    episodes = [{"label": 0, "obs": structure, "views": None, "n_views": 2} for _ in range(50)]
    cut = few_objects(episodes, 2, seed=0)
    sizes = [int(e["obs"]["objects"].sum()) for e in cut]
    assert set(sizes) == {1, 2}
    for episode in cut:
        first = episode["obs"]
        kept = set(np.flatnonzero(first["objects"]))
        assert kept <= {1, 3, 5, 7} and episode["n_views"] == 2
        assert set(first["object_labels"][first["object_mask"] == 1]) == kept
    assert [e["obs"]["objects"].tolist() for e in few_objects(episodes, 2, seed=0)] == \
        [e["obs"]["objects"].tolist() for e in cut]
    assert hot.sum() == 4                      # the input is not changed
    train, evaluation = jsonl_pair
    out = tmp_path / "few"
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(evaluation),
                 "--agents", "logreg", "--few-objects", "1", "--out", str(out), "--quiet"]) == 0
    row = json.loads((out / "results.json").read_text())["agents"]["logreg"]
    assert row["n_rooms"] == 13 and row["accuracy"] < 1.0     # "door" or "sink" alone is ambiguous
    assert json.loads((out / "results.json").read_text())["config"]["few_objects"] == 1


def test_translate_observation_renames_and_drops_labels():
    from eval.benchmark import translate_observation

    vocabulary, target = ("pillow", "stove", "vase", "refrigerator"), ("appliance", "cushion")
    rename = {"pillow": "cushion", "stove": "appliance", "vase": None, "refrigerator": "appliance"}
    hot = np.array([1, 1, 1, 1], dtype=np.int8)
    obs = {"objects": hot, "object_labels": np.array([0, 1, 2, 3, -1]),
           "object_mask": np.array([1, 1, 1, 1, 0], dtype=np.int8)}
    out = translate_observation(obs, vocabulary, target, rename)
    assert out["objects"].tolist() == [1, 1]
    assert out["object_labels"].tolist() == [1, 0, -1, 0, -1]
    assert out["object_mask"].tolist() == [1, 1, 0, 1, 0]   # the vase has no mpcat40 category
    assert translate_observation(obs, vocabulary, vocabulary) is obs


def test_bench_extra_training_rooms_from_nyuclass(tmp_path, capsys):
    nyu = [{"room": "kitchen", "objects": ["stove", "refrigerator", "sink", "door"]}] * 4 \
        + [{"room": "bedroom", "objects": ["bed", "pillow", "lamp", "door"]}] * 4 \
        + [{"room": "bathroom", "objects": ["vase"]}]                       # nothing left in mpcat40
    mp = [{"room": "kitchen", "objects": ["appliance", "sink", "door"]},   # = the converted kitchens
          {"room": "bathroom", "objects": ["toilet", "sink", "towel", "door"]}]
    files = {}
    for name, rows in (("nyu", nyu), ("mp", mp)):
        files[name] = tmp_path / f"{name}.jsonl"
        files[name].write_text("".join(json.dumps(r) + "\n" for r in rows))
    out = tmp_path / "extra"
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(files["mp"]), "--eval", str(files["mp"]),
                 "--label-space", "mpcat40", "--extra-train", str(files["nyu"]),
                 "--extra-train-label-space", "nyuClass", "--agents", "logreg", "--out", str(out), "--quiet"]) == 0
    row = json.loads((out / "results.json").read_text())["agents"]["logreg"]
    # 2 mpcat40 rooms + 3 of the 4 kitchens (one is the mpcat40 kitchen) + 4 bedrooms; no vase room
    assert row["n_train_rooms"] == 9
    # without --extra-train-label-space the nyuClass file is read as mpcat40: the error says which flag
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(files["mp"]), "--eval", str(files["mp"]),
                 "--label-space", "mpcat40", "--extra-train", str(files["nyu"]), "--agents", "logreg",
                 "--out", str(tmp_path / "refused"), "--quiet"]) == 1
    error = capsys.readouterr().err
    assert f"{files['nyu']}:1: field 'objects' has labels outside mpcat40: ['refrigerator', 'stove']" in error
    assert f"or, if {files['nyu']} lists another label space's objects, name it with extra_train_label_space " \
           "(--extra-train-label-space)" in error


def test_bench_errors(jsonl_pair, tmp_path, capsys):
    train, evaluation = jsonl_pair
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(evaluation),
                 "--agents", "logreg,oracle", "--out", str(tmp_path)]) == 1
    assert "unknown agent 'oracle'" in capsys.readouterr().err
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(evaluation),
                 "--agents", "logreg", "--agent-options", '{"logreg": {"CC": 1}}', "--out", str(tmp_path)]) == 1
    assert "agent 'logreg' has no option(s) ['CC']" in capsys.readouterr().err
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(evaluation),
                 "--agents", "logreg", "--agent-options", '{"logreg": {"C": -1}}', "--out", str(tmp_path)]) == 1
    assert "agent 'logreg' option 'C' must be positive" in capsys.readouterr().err
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(evaluation),
                 "--agents", "logreg", "--agent-options", '[1]', "--out", str(tmp_path)]) == 1
    assert "must be a JSON object of objects" in capsys.readouterr().err
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(evaluation),
                 "--agents", "logreg", "--few-objects", "-1", "--out", str(tmp_path)]) == 1
    assert "--few-objects must be 0 (off) or positive, got -1" in capsys.readouterr().err
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(evaluation),
                 "--agents", "logreg", "--extra-train", str(train), "--extra-train-label-space", "mpcat40",
                 "--out", str(tmp_path)]) == 1
    assert "cannot convert mpcat40 object labels to nyuClass" in capsys.readouterr().err
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--out", str(tmp_path)]) == 1
    assert "source 'rooms-jsonl' needs --eval: a room->object JSONL file" in capsys.readouterr().err
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(tmp_path / "x.jsonl"),
                 "--agents", "majority", "--out", str(tmp_path)]) == 1
    assert "room-object file not found" in capsys.readouterr().err


@pytest.mark.slow
def test_bench_on_rendered_builtin_episodes(tmp_path):
    out = tmp_path / "builtin"
    assert main(["bench", "--source", "builtin", "--train-split", "val", "--eval-split", "test",
                 "--agents", "majority,logreg", "--views", "2", "--resolution", "32", "--out", str(out),
                 "--quiet"]) == 0
    results = json.loads((out / "results.json").read_text())
    row = results["agents"]["logreg"]
    assert row["n_rooms"] > 30 and row["accuracy"] > results["agents"]["majority"]["accuracy"]
    assert json.loads((out / "results.json").read_text())["config"]["source"] == "builtin"


MPCAT40_ROWS = ([{"room": "kitchen", "objects": ["appliance", "sink", "cabinet"]}] * 10
                + [{"room": "bathroom", "objects": ["toilet", "sink", "towel", "shower"]}] * 10
                + [{"room": "bedroom", "objects": ["bed", "cushion", "lighting"]}] * 10)


def test_translate_observation_keeps_names():
    from eval.benchmark import joint_vocabulary, translate_observation

    joint = joint_vocabulary(("bed", "lamp", "toilet"), ("toilet", "cushion", "bed"))
    assert joint == ("bed", "lamp", "toilet", "cushion")
    obs = {"objects": np.array([1, 1, 0], np.int8), "object_labels": np.array([1, 0, -1]),
           "object_mask": np.array([1, 1, 0])}
    out = translate_observation(obs, ("toilet", "cushion", "bed"), joint)
    assert [joint[i] for i in np.flatnonzero(out["objects"])] == ["toilet", "cushion"]
    assert out["object_labels"].tolist() == [3, 2, -1] and out["objects"].dtype == np.int8


def test_bench_trains_on_mpcat40_and_tests_on_nyuclass(jsonl_pair, tmp_path):
    _, evaluation = jsonl_pair                       # nyuClass rooms
    train = tmp_path / "mpcat40_train.jsonl"
    train.write_text("".join(json.dumps(r) + "\n" for r in MPCAT40_ROWS))
    out = tmp_path / "transfer"
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(evaluation),
                 "--train-label-space", "mpcat40", "--label-space", "nyuClass",
                 "--agents", "logreg,statistical", "--out", str(out), "--quiet"]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["config"]["train_label_space"] == "mpcat40"
    per_class = results["agents"]["logreg"]["per_class"]
    # names shared by both spaces (sink, toilet, towel, bed) carry over
    assert per_class["bathroom"] == 1.0 and per_class["bedroom"] == 1.0
    # without the flag the mpcat40 file is rejected as nyuClass data: a clear error, not silent mixing
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(evaluation),
                 "--agents", "logreg", "--out", str(out), "--quiet"]) == 1


def test_per_class_accuracy_covers_only_classes_with_true_rooms(tmp_path):
    from eval.reports import write_all

    rooms = [{"label": 0, "view_scores": np.log([[0.9, 0.1, 1e-9]])},
             {"label": 0, "view_scores": np.log([[0.2, 0.8, 1e-9]])}]
    summary = summarise(rooms, ["a", "b", "c"])
    assert summary["per_class"] == {"a": 0.5}        # b was predicted but never true; c never seen
    summary.update(seconds_per_room=0.0, fit_seconds=0.0, n_train_rooms=1)
    results = {"config": {"label_space": "nyuClass", "source": "rooms-jsonl"}, "room_labels": ["a", "b", "c"],
               "agents": {"x": summary}}
    write_all(results, tmp_path)
    text = (tmp_path / "results.json").read_text()
    json.loads(text, parse_constant=lambda name: pytest.fail(f"results.json holds {name}"))   # strict JSON


class StubImageAgent:
    """Scores from each view's mean colour (a fixed random linear map): reads images only."""

    needs = ("rgb",)
    trainable = False
    rooms: list = []

    def __init__(self, room_labels, object_vocabulary, label_space="nyuClass", seed=0):
        self.weights = np.random.default_rng(0).normal(size=(len(room_labels), 3))

    def reset(self):
        StubImageAgent.rooms.append([])

    def scores(self, obs):
        from agents.base import log_softmax

        scores = log_softmax(self.weights @ (obs["rgb"].reshape(-1, 3).mean(axis=0) / 25.0))
        StubImageAgent.rooms[-1].append(scores)
        return scores


@pytest.mark.slow
def test_bench_scores_every_view_of_rendered_rooms(tmp_path, monkeypatch):
    """An image agent's room-wise answer is the argmax of its scores summed over the room's views."""
    import agents

    monkeypatch.setitem(agents.REGISTRY, "stub-image", f"{__name__}:StubImageAgent")
    StubImageAgent.rooms = []
    out = tmp_path / "stub"
    assert main(["bench", "--source", "builtin", "--train-split", "val", "--eval-split", "test",
                 "--agents", "stub-image", "--views", "3", "--resolution", "32", "--out", str(out), "--quiet"]) == 0
    row = json.loads((out / "results.json").read_text())["agents"]["stub-image"]
    views = [np.stack(v) for v in StubImageAgent.rooms]
    # 3 views a room, but a room with fewer free cells than 3 x the pose stride (4) has fewer (a
    # furnished closet of the test split has 7 free cells: 2 views)
    assert len(views) == row["n_rooms"] and all(1 <= len(v) <= 3 for v in views)
    assert sum(len(v) == 3 for v in views) >= row["n_rooms"] - 2
    assert row["n_images"] == sum(len(v) for v in views)
    assert any(not np.allclose(v[0], v[1]) for v in views)          # the views of a room differ
    predicted = np.bincount([int(np.argmax(v.sum(axis=0))) for v in views], minlength=23)
    np.testing.assert_array_equal(np.sum(row["confusion"], axis=0), predicted)


def test_a_bench_config_out_of_range_is_refused_when_made():
    """The API refuses what the CLI refuses, by the flag of the field, before any work."""
    from eval.benchmark import BenchConfig
    from roomenv.errors import ConfigError

    for fields, said in (({"views": 0}, "--views must be within 1..100, got 0"),
                         ({"train_views": 101}, "--train-views must be within 1..100, got 101"),
                         ({"eval_stride": 2.5}, "--eval-stride must be within 1..100, got 2.5"),
                         ({"workers": -1}, "--workers must be 0 (no Ray) or a positive number of workers, got -1"),
                         ({"ray_address": "auto"}, "--ray-address needs --workers N"),
                         ({"resolution": 4}, "--resolution must be within 8..4096 pixels, got 4"),
                         ({"few_objects": -2}, "--few-objects must be 0 (off) or positive, got -2"),
                         ({"env_options": ["antialias"]}, "env_options must be a dict of env option names")):
        with pytest.raises(ConfigError) as refused:
            BenchConfig(**fields)
        assert said in str(refused.value)
    assert BenchConfig(views=100, train_views=1, eval_stride=None, workers=2, ray_address="auto").views == 100


def test_env_options_reach_the_rendered_envs_and_an_unknown_one_is_refused():
    from eval.benchmark import BenchConfig, env_kwargs, make_env
    from roomenv.errors import ConfigError

    config = BenchConfig(agents=("cnn",), env_options={"antialias": True})
    assert env_kwargs(config, "eval", ("rgb",))["antialias"] is True
    language = BenchConfig(source="rooms-jsonl", eval="x.jsonl", env_options={"antialias": True})
    assert "antialias" not in env_kwargs(language, "eval")    # nothing rendered
    with pytest.raises(ConfigError, match="has no option 'shininess'"):
        make_env(BenchConfig(env_options={"shininess": 1}), "eval", ("rgb",))
