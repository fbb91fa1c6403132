"""The second hostile probe's cases (issue 37): silent wrong data, lost work and tracebacks in the
newer readers and commands, each now refused with one line naming the file, field and value."""

import json
import os

import gymnasium as gym
import numpy as np
import pytest

import roomenv  # noqa: F401
from eval.cli import main
from roomenv.errors import ConfigError
from roomenv.rooms import DataSourceError
from roomenv.scene.dsg import SceneGraphError, read_scene_graph, write_scene_graph
from tests.test_dsg import BEDROOM, KITCHEN, LABELS, OBJECTS, make_graph

pytest.importorskip("spark_dsg")


def _graph_with(tmp_path, change, name="bad.json"):
    graph = json.loads(make_graph(tmp_path / "good.json", [KITCHEN, BEDROOM], OBJECTS, LABELS).read_text())
    change(graph)
    path = tmp_path / name
    path.write_text(json.dumps(graph))
    return path


def _node(graph, name):
    return next(n for n in graph["nodes"] if n["attributes"]["name"] == name)["attributes"]


@pytest.mark.parametrize("node, field, value, message", [
    ("Fridge", "metadata", {"nyuClass": "spaceship", "mpcat40": "appliances"},
     r"object node O0 \('Fridge'\): metadata.nyuClass = 'spaceship' is not a nyuClass label"),
    ("Fridge", "metadata", {"nyuClass": "refridgerator", "mpcat40": "warp drive"},
     r"metadata.mpcat40 = 'warp drive' is not a mpcat40 label"),
    ("Fridge", "metadata", {"room_id": 7}, r"object node O0 \('Fridge'\): metadata.room_id = 7 names no room of this "
                                          r"graph \(its rooms: 0, 1\)"),
    ("Fridge", "semantic_label", 2**70, r"semantic_label = 1180591620717411303424 is not a label spark-dsg can hold"),
    ("R0", "metadata", {"gt_labels": ["kitchen", 5, None]}, r"room node R0 \('R0'\): metadata.gt_labels = "
                                                            r"\[\"kitchen\", 5, null\] must be a room label or a list"),
    ("R0", "metadata", {"gt_labels": {"kitchen": 1}}, r"metadata.gt_labels = \{\"kitchen\": 1\} must be"),
])
def test_scene_graph_values_that_were_read_wrong_are_refused(tmp_path, node, field, value, message):
    path = _graph_with(tmp_path, lambda g: _node(g, node).__setitem__(field, value))
    with pytest.raises(SceneGraphError, match="bad.json: .*" + message):
        read_scene_graph(path, embedding=False)


def test_an_object_of_room_minus_one_is_in_no_room_and_the_good_graph_reads(tmp_path):
    path = _graph_with(tmp_path, lambda g: _node(g, "Fridge").__setitem__("metadata", {"room_id": -1}))
    scene = read_scene_graph(path, embedding=False)
    assert [o.room_id for o in scene.objects] == [-1, 0, 1]


def test_the_same_graph_twice_is_refused(tmp_path):
    path = make_graph(tmp_path / "g.json", [KITCHEN, BEDROOM], OBJECTS, LABELS)
    with pytest.raises(DataSourceError, match=r"the scene graph .*g.json is given more than once"):
        gym.make("RoomClassify-v0", source="dsg", data_path=f"{path},{tmp_path}/./g.json")


def test_export_dsg_onto_a_full_disk_fails(tmp_path, small_dataset):
    from roomenv.scene.mp3d import find_scenes, load_scene

    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    scene = load_scene(find_scenes(small_dataset)[0])
    (tmp_path / "full.json").symlink_to("/dev/full")
    with pytest.raises(SceneGraphError, match=r"full.json: the scene graph could not be written"):
        write_scene_graph(scene, tmp_path / "full.json")


def test_a_path_given_is_used_or_refused(tmp_path, capsys):
    with pytest.raises(DataSourceError, match=r"source 'builtin' reads the built-in houses, so data_path '/nowhere' "
                                              r"would be ignored"):
        gym.make("RoomClassify-v0", data_path="/nowhere")
    for extra in (["--data", str(tmp_path)], ["--eval", str(tmp_path / "G.json")]):
        assert main(["bench", "--source", "builtin", *extra, "--agents", "majority", "--out", str(tmp_path / "o")]) == 1
        err = capsys.readouterr().err
        assert "would be ignored" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_gym_make_with_an_unknown_option_is_a_roomenv_error():
    with pytest.raises(ConfigError, match=r"RoomClassifyEnv has no option 'nonsense_kw'; its options are "
                                          r"views_per_room, view_stride, source, data_path"):
        gym.make("RoomClassify-v0", nonsense_kw=1)


def test_a_failed_reset_leaves_the_env_usable(tmp_path):
    rooms = tmp_path / "rooms.jsonl"
    rooms.write_text("".join(json.dumps({"room": r, "objects": o}) + "\n"
                             for r, o in (("kitchen", ["stove"]), ("bedroom", ["bed"]))))
    env = gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=str(rooms))
    with pytest.raises(ConfigError, match="episode_index"):
        env.reset(options={"episode_index": -1})
    obs, info = env.reset(seed=0)
    _, reward, terminated, _, info = env.step(info["label_index"])
    assert reward == 1.0 and terminated


def test_a_lone_surrogate_in_an_object_name_is_named(tmp_path):
    path = tmp_path / "rooms.jsonl"
    path.write_text('{"room": "bedroom", "objects": ["bed\\ud800"]}\n')
    with pytest.raises(DataSourceError, match=r"rooms.jsonl:1: field 'objects' has 'bed\\ud800', which holds a lone "
                                              r"UTF-16 surrogate"):
        gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=str(path), object_names="free")


def _results(episodes):
    return {"policies": {"rotate": {"episodes": episodes}}}


def test_policy_compare_refuses_a_file_twice_bad_steps_and_deep_json(tmp_path, capsys):
    good = [{"correct": True, "steps": 3, "return": 0.9, "scene_id": "s", "room_id": 1, "seed": 0}]
    (tmp_path / "r.json").write_text(json.dumps(_results(good)))
    assert main(["policy", "compare", str(tmp_path / "r.json"), str(tmp_path / "r.json")]) == 1
    assert "r.json is given 2 times: pooling it again would count its episodes twice" in capsys.readouterr().err
    for name, steps in (("nan", float("nan")), ("inf", float("inf")), ("negative", -5)):
        (tmp_path / f"{name}.json").write_text(json.dumps(_results([{**good[0], "steps": steps}])))
        assert main(["policy", "compare", str(tmp_path / f"{name}.json"), "--format", "json"]) == 1
        assert "steps a finite number >= 0" in capsys.readouterr().err
    (tmp_path / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    assert main(["policy", "compare", str(tmp_path / "deep.json")]) == 1
    err = capsys.readouterr().err
    assert "deep.json: not a results.json" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_policy_train_refuses_a_run_directory_that_holds_files(tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    (out / "belief.agent").write_bytes(b"an older run's")
    assert main(["policy", "train", "--timesteps", "64", "--out", str(out), "--quiet"]) == 1
    assert f"--out {out} already holds files (belief.agent)" in capsys.readouterr().err
    assert (out / "belief.agent").read_bytes() == b"an older run's"


def test_a_semantic_mesh_cut_short_is_refused(tmp_path):
    from roomenv.scene.mesh import MeshFormatError, read_semantic_ply, write_semantic_ply

    rng = np.random.default_rng(0)
    write_semantic_ply(tmp_path / "whole.ply", rng.random((30, 3)).astype(np.float32), rng.integers(0, 30, (20, 3)),
                       np.arange(20), np.full((30, 4), 100, np.uint8))
    assert len(read_semantic_ply(tmp_path / "whole.ply").faces) == 20
    data = (tmp_path / "whole.ply").read_bytes()
    (tmp_path / "cut.ply").write_bytes(data[:len(data) // 3])
    with pytest.raises(MeshFormatError, match=r"cut.ply: the PLY file is cut short: its header's elements "
                                              r"\(vertex 30, face 20\) take at least 1044 bytes"):
        read_semantic_ply(tmp_path / "cut.ply")
