"""Bad input gets a one-line error naming the file, line, field or option, and never silently
wrong data (issue 14: each case here failed, or was silently wrong, before its fix)."""

import json
import shutil
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import roomenv  # noqa: F401
from eval.cli import main
from roomenv.errors import ConfigError, EnvStateError, RoomenvError
from roomenv.rooms import DataSourceError
from roomenv.scene.house_file import HouseFormatError, read_house
from roomenv.scene.mesh import MeshFormatError, read_semantic_ply
from roomenv.scene.mp3d import SceneFormatError, load_scene
from tests.test_house_file import GOOD

SMALL = dict(split="test", resolution=32, views_per_room=1)


def write(tmp_path, text, name="bad.house"):
    path = tmp_path / name
    path.write_text(text)
    return path


def jsonl(tmp_path, rows, name="rooms.jsonl"):
    path = tmp_path / name
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


# ---------------------------------------------------------------- wrong data without a word
def test_objects_come_from_every_instance_and_the_cap_keeps_every_label(tmp_path):
    path = jsonl(tmp_path, [{"id": "big", "room": "bathroom", "objects": ["bed"] * 64 + ["toilet", "sink"]}])
    env = gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=str(path))
    vocab = env.unwrapped.object_vocabulary
    with pytest.warns(UserWarning, match=r"big/0 has 66 object instances; .* keep 64 .* all 3 labels"):
        obs, _ = env.reset(seed=0)
    assert sorted(vocab[i] for i in np.flatnonzero(obs["objects"])) == ["bed", "sink", "toilet"]
    kept = [vocab[i] for i in obs["object_labels"][obs["object_mask"].astype(bool)]]
    assert len(kept) == 64 and {"toilet", "sink"} <= set(kept)
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # said once per room, not at every reset
        env.reset(seed=0)


def test_capped_positions_stay_aligned_with_their_labels(small_dataset):
    env = gym.make("RoomClassify-v0", source="mp3d", data_path=str(small_dataset), split="all", max_objects=2,
                   obs_keys=("objects", "object_labels", "object_positions", "object_mask"))
    base = env.unwrapped
    record = max(base.records, key=lambda r: len(set(r.object_labels["nyuClass"])))
    with pytest.warns(UserWarning, match="max_objects"):
        obs = base.language_observation(base.records.index(record))
    names = record.object_labels["nyuClass"]
    for label, position in zip(obs["object_labels"], obs["object_positions"]):
        matches = [i for i, n in enumerate(names) if n == base.object_vocabulary[label]]
        assert any(np.allclose(record.object_positions["nyuClass"][i], position) for i in matches)
    assert len(set(obs["object_labels"].tolist())) == 2   # two different labels, not two of the first


HOUSE_CASES = [
    ("duplicate region", lambda t: t.replace("R  1 0  0 0  b", "R  0 0  0 0  b"),
     ["bad.house:5", "'region_index' = 0 repeats line 4"]),
    ("duplicate category", lambda t: t.replace("C  1  26 bed", "C  0  26 bed"),
     ["bad.house:13", "'category_index' = 0 repeats line 12"]),
    ("duplicate object id", lambda t: t.replace("O  1 1 1  4.5", "O  0 1 1  4.5"),
     ["bad.house:15", "'object_index' = 0 repeats line 14"]),
    ("cut at a line boundary", lambda t: "".join(t.splitlines(keepends=True)[:-1]),
     ["bad.house:2", "'n_objects' = 2, but the file has 1 O line(s)", "truncated"]),
    ("more objects than the header says", lambda t: t + t.splitlines()[-1].replace("O  1 1 1", "O  2 1 1") + "\n",
     ["'n_objects' = 2, but the file has 3 O line(s)"]),
    ("negative header count", lambda t: t.replace("H  -  -  0 0 4", "H  -  -  -5 0 4"),
     ["bad.house:2", "'n_images' = -5 is not a plausible count"]),
    ("absurd header count", lambda t: t.replace("H  -  -  0 0 4", "H  -  -  0 0 999999999999"),
     ["'n_vertices' = 999999999999 is not a plausible count"]),
    ("region box lo > hi", lambda t: t.replace("3 0 0  6 3 2.5  2.5", "7 0 0  6 3 2.5  2.5"),
     ["bad.house:5", "xlo = 7 is greater than xhi = 6"]),
    ("huge coordinate", lambda t: t.replace("O  0 0 0  1 1 0.9", "O  0 0 0  1e300 1 0.9"),
     ["bad.house:14", "'px' = 1e300 is implausible"]),
    ("100 km room", lambda t: t.replace("3 0 0  6 3 2.5  2.5", "3 0 0  6 3 2.5  2.5").replace(
        "R  1 0  0 0  b  4.5 1.5 0  3 0 0  6 3 2.5", "R  1 0  0 0  b  4.5 1.5 0  3 0 0  6 3 2.5").replace(
        "0 0 0  3 3 2.5  2.5", "0 0 0  3 3000 2.5  2.5"), ["bad.house:4", "box is 3000 m long along y"]),
    ("negative radius", lambda t: t.replace("0.4 0.4 0.9  0 0", "0.4 -0.4 0.9  0 0"),
     ["bad.house:14", "must not be negative"]),
]


@pytest.mark.parametrize("name,transform,parts", HOUSE_CASES, ids=[c[0] for c in HOUSE_CASES])
def test_house_reader_rejects_inconsistent_files(tmp_path, name, transform, parts):
    with pytest.raises(HouseFormatError) as info:
        read_house(write(tmp_path, transform(GOOD)))
    for part in parts:
        assert part in str(info.value)


def test_real_house_header_counts_hold(real_house):
    scene = read_house(real_house)
    assert len(scene.objects) == 187 and len({o.id for o in scene.objects}) == 187


def _copy_scene(small_dataset, tmp_path, seed=5):
    name = f"procedural_{seed:06d}"
    target = tmp_path / "data" / name
    shutil.copytree(small_dataset / name, target)
    return target


def test_missing_semantic_mesh_is_said_once(small_dataset, tmp_path, capsys):
    scene_dir = _copy_scene(small_dataset, tmp_path)
    (scene_dir / f"{scene_dir.name}_semantic.ply").unlink()
    env = gym.make("RoomClassify-v0", source="mp3d", data_path=str(scene_dir.parent), split="all",
                   obs_keys=("rgb", "semantic"), resolution=32, views_per_room=1)
    with pytest.warns(UserWarning, match="no semantic mesh .* all -1"):
        obs, _ = env.reset(seed=0)
    assert (obs["semantic"] == -1).all()
    env.close()
    assert main(["scene", "info", str(scene_dir)]) == 0
    assert "no _semantic.ply" in capsys.readouterr().out


def test_camera_height_is_checked_against_each_room():
    with pytest.raises(ConfigError, match=r"camera_height 2.9 m is at or above the ceiling of room procedural_\d+/\d+ "
                                          r"\(.*, 2\.\d\d m high\)"):
        gym.make("RoomClassify-v0", camera_height=2.9, **SMALL)


def test_free_space_grid_is_capped():
    from roomenv.scene.model import Box, Room
    from roomenv.sim.freespace import FreeSpaceError, compute_free_space

    room = Room(0, 0, "l", "living room", Box([0, 0, 0], [900, 900, 3]), np.zeros(3), 3.0)
    with pytest.raises(FreeSpaceError, match="900.0 x 900.0 m: .* 81,000,000 cells"):
        compute_free_space(None, room)


# ---------------------------------------------------------------- readers of the other files
def test_roomenv_json_must_be_an_object(small_dataset, tmp_path):
    scene_dir = _copy_scene(small_dataset, tmp_path)
    sidecar = scene_dir / f"{scene_dir.name}_roomenv.json"
    sidecar.write_text("[1, 2]")
    with pytest.raises(SceneFormatError, match=f"{sidecar.name}: expected a JSON object"):
        load_scene(scene_dir)
    sidecar.write_text("{broken")
    with pytest.raises(SceneFormatError, match=f"{sidecar.name}:1: not valid JSON"):
        load_scene(scene_dir)


def test_nan_vertices_in_a_semantic_ply(small_dataset, tmp_path):
    scene_dir = _copy_scene(small_dataset, tmp_path)
    ply = scene_dir / f"{scene_dir.name}_semantic.ply"
    data = bytearray(ply.read_bytes())
    start = data.index(b"end_header\n") + len(b"end_header\n")
    data[start:start + 4] = np.array([np.nan], dtype="<f4").tobytes()
    ply.write_bytes(bytes(data))
    with pytest.raises(MeshFormatError, match=r"_semantic.ply: semantic mesh has 1 vertices with NaN"):
        read_semantic_ply(ply)
    env = gym.make("RoomClassify-v0", source="mp3d", data_path=str(scene_dir.parent), split="all",
                   resolution=32, views_per_room=1)
    with pytest.raises(MeshFormatError):
        env.reset(seed=0)


def test_no_mesh_message_names_the_paths_and_language_agents_still_run(small_dataset, tmp_path):
    from roomenv.scene.mesh import load_scene_mesh

    with pytest.raises(FileNotFoundError, match=r"neither a GLB \(/x/a.glb\) nor a semantic PLY \(no path given\)"):
        load_scene_mesh("/x/a.glb", None)
    scene_dir = _copy_scene(small_dataset, tmp_path)
    for suffix in (".glb", "_semantic.ply"):
        (scene_dir / f"{scene_dir.name}{suffix}").unlink()
    env = gym.make("RoomClassify-v0", source="mp3d", data_path=str(scene_dir.parent), split="all")
    obs, info = env.reset(seed=0)
    assert sorted(obs) == ["object_labels", "object_mask", "object_positions", "objects", "room_size"]
    assert obs["objects"].sum() > 0 and info["n_views"] == 1
    with pytest.raises(ConfigError, match="no meshes here, so no \\['rgb'\\]"):
        gym.make("RoomClassify-v0", source="mp3d", data_path=str(scene_dir.parent), split="all", obs_keys=("rgb",))


def test_room_object_file_errors_name_file_and_line(tmp_path):
    path = tmp_path / "rooms.jsonl"
    path.write_bytes(b'{"room": "kitchen", "objects": ["sink"]}\n{"room": "kitch\xff", "objects": []}\n')
    with pytest.raises(DataSourceError, match=r"rooms.jsonl:2: not UTF-8 text"):
        gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=str(path))
    path = jsonl(tmp_path, [{"id": "a", "room": "kitchen", "objects": ["sink"]},
                            {"id": "a", "room": "bedroom", "objects": ["bed"]}])
    with pytest.warns(UserWarning, match=r"1 room id\(s\) appear more than once .* 'a' on lines 1, 2"):
        gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=str(path))
    path = jsonl(tmp_path, [{"room": "kitchen", "objects": [3]}])
    with pytest.raises(DataSourceError, match=r"rooms.jsonl:1: field 'objects' must be a list of label strings"):
        gym.make("RoomClassify-v0", source="rooms-jsonl", data_path=str(path))


# ---------------------------------------------------------------- env options and state
@pytest.mark.parametrize("kwargs,message", [
    (dict(resolution="88"), "resolution must be an int or \\(width, height\\)"),
    (dict(resolution=(32.5, 32)), "resolution width must be an integer"),
    (dict(shuffle="no"), "shuffle must be True or False, got 'no'"),
    (dict(views_per_room=2.5), "views_per_room must be an integer, got 2.5"),
    (dict(hfov_deg=float("nan")), "hfov_deg must be a finite number"),
    (dict(camera_height="1.5"), "camera_height must be a number"),
    (dict(max_objects=True), "max_objects must be an integer"),
    (dict(obs_keys="rgb"), "obs_keys must be a list of key names"),
    (dict(obs_keys=0), "obs_keys must be a list of key names, got 0"),
    (dict(view_cache=""), "view_cache must be a directory path, got ''"),
])
def test_env_kwargs_of_the_wrong_type_are_errors(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        gym.make("RoomClassify-v0", **{**SMALL, **kwargs})


def test_a_split_that_is_not_a_name_is_an_error(small_dataset):
    """Before, a list as the split was a TypeError ("unhashable type") from deep in the split table."""
    with pytest.raises(RoomenvError, match=r"unknown split \['test'\]; expected one of \['train', 'val', 'test', 'all'\]"):
        gym.make("RoomClassify-v0", split=["test"], resolution=32)
    with pytest.raises(RoomenvError, match=r"unknown split \{\}; expected one of"):
        gym.make("RoomClassify-v0", source="mp3d", data_path=str(small_dataset), split={})


@pytest.mark.parametrize("kwargs,message", [
    (dict(turn_deg=float("nan")), "turn_deg must be a finite number"),
    (dict(forward_step=-1), "forward_step must be within"),
    (dict(look_deg=90), "look_deg must be within"),
    (dict(max_steps=3.0), "max_steps must be an integer"),
])
def test_active_env_options(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        gym.make("RoomClassifyActive-v0", split="test", resolution=32, **kwargs)


def test_episode_index_must_be_an_integer_and_steps_end_with_the_episode():
    env = gym.make("RoomClassify-v0", **SMALL)
    with pytest.raises(ConfigError, match="episode_index must be an integer, got 1.5"):
        env.reset(seed=0, options={"episode_index": 1.5})
    env.close()
    env = gym.make("RoomClassifyActive-v0", split="test", resolution=32, obs_keys=("steps",), max_steps=2)
    env.reset(seed=0)
    *_, terminated, truncated, _ = env.step(env.unwrapped.n_moves)   # answer
    assert terminated
    with pytest.raises(EnvStateError, match="episode is over"):
        env.step(1)
    env.reset(seed=0)
    env.step(1)
    *_, terminated, truncated, _ = env.step(1)
    assert truncated
    with pytest.raises(EnvStateError, match="episode is over"):
        env.step(1)
    env.close()


FORK_SCRIPT = """
import gymnasium as gym, roomenv
env = gym.make("RoomClassify-v0", split="test", resolution=32, views_per_room=1)
env.reset(seed=0)     # this process has rendered: a forked worker cannot start EGL
envs = gym.make_vec("RoomClassify-v0", num_envs=2, vectorization_mode="async", split="test",
                    resolution=32, views_per_room=1)
try:
    envs.reset(seed=0)
except Exception as error:
    print("ERROR", type(error).__name__, error)
"""


@pytest.mark.slow
def test_async_fork_after_rendering_fails_fast():
    run = subprocess.run([sys.executable, "-c", FORK_SCRIPT], capture_output=True, text=True, timeout=240)
    assert "ERROR" in run.stdout, run.stderr[-2000:]
    assert "forked from one that had already rendered" in run.stdout and "'spawn'" in run.stdout


# ---------------------------------------------------------------- the CLI: one line, exit 1, before any work
def _no_traceback(capsys, *parts):
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.startswith("roomenv: error: "), err
    assert len(err.strip().splitlines()) == 1, err
    for part in parts:
        assert part in err, err


@pytest.fixture
def rooms_file(tmp_path):
    rows = ([{"room": "kitchen", "objects": ["stove", "sink"]}] * 4 + [{"room": "bedroom", "objects": ["bed"]}] * 4)
    return jsonl(tmp_path, rows)


def test_bench_bad_options_fail_before_any_work(rooms_file, tmp_path, capsys, monkeypatch):
    import eval.benchmark

    monkeypatch.setattr(eval.benchmark, "run_benchmark", lambda config: pytest.fail("work started"))
    common = ["bench", "--source", "rooms-jsonl", "--train", str(rooms_file), "--eval", str(rooms_file)]
    cases = [
        (["--agents", "", "--out", str(tmp_path / "o")], "--agents names no agent"),
        (["--agents", "logreg,logreg", "--out", str(tmp_path / "o")], "more than once"),
        (["--agents", "logreg", "--agent-options", '{"zero-shot-lm": {"model": "x"}}', "--out", str(tmp_path / "o")],
         "not in --agents"),
        (["--agents", "logreg", "--holdout-objects", "nosuchobject", "--out", str(tmp_path / "o")],
         "['nosuchobject'] not in the nyuClass object vocabulary"),
        (["--agents", "statistical", "--agent-options", '{"statistical": {"k": 0}}', "--out", str(tmp_path / "o")],
         "k must be a positive integer"),
        (["--agents", "logreg", "--out", str(rooms_file)], "exists and is not a directory"),
        (["--agents", "logreg", "--views", "0", "--out", str(tmp_path / "o")], "--views must be within 1..100"),
    ]
    for extra, message in cases:
        assert main(common + extra) == 1, extra
        _no_traceback(capsys, message)


def test_bench_out_in_an_unwritable_place(rooms_file, tmp_path, capsys, monkeypatch):
    import eval.benchmark

    monkeypatch.setattr(eval.benchmark, "run_benchmark", lambda config: pytest.fail("work started"))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(rooms_file), "--eval", str(rooms_file),
                 "--agents", "logreg", "--out", str(blocker / "sub")]) == 1
    _no_traceback(capsys, "cannot write there")


def test_holdout_that_leaves_no_room_is_an_error(rooms_file, tmp_path, capsys):
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(rooms_file), "--eval", str(rooms_file),
                 "--agents", "logreg", "--holdout-objects", "toilet", "--out", str(tmp_path / "o"), "--quiet"]) == 1
    _no_traceback(capsys, "no room left to evaluate", "['toilet']")
    assert not (tmp_path / "o" / "results.json").exists()


def test_results_are_written_atomically(rooms_file, tmp_path):
    from eval.reports import write_all

    out = tmp_path / "o"
    results = {"config": {"label_space": "nyuClass", "source": "rooms-jsonl"}, "room_labels": ["kitchen"],
               "agents": {"a": {"accuracy": float("nan"), "image_accuracy": 0.0, "macro_f1": 0.0, "n_rooms": 1,
                                "seconds_per_room": 0.0, "fit_seconds": 0.0, "per_class": {}, "confusion": [[1]]}}}
    with pytest.raises(ValueError, match="Out of range float values are not JSON compliant"):
        write_all(results, out)
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(("results.json", ".results"))) == []


def test_render_bad_options(small_dataset, tmp_path, capsys):
    scene = str(small_dataset / "procedural_000005")
    out = str(tmp_path / "views")
    cases = [
        (["--room", "0", "--resolution", "0"], "--resolution must be an integer within [8, 4096], got 0"),
        (["--room", "0", "--views", "0"], "--views must be an integer within [1, 100], got 0"),
        (["--room", "0", "--camera-height", "10"], "--camera-height 10 m is at or above the ceiling of room 0"),
        (["--room", "0", "--camera-height", "-1"], "--camera-height must be within"),
        (["--room", "99"], "has no room 99"),
        (["--room", "0", "--hfov", "nan"], "--hfov must be a finite number"),
    ]
    for extra, message in cases:
        assert main(["render", scene, "--out", out, *extra]) == 1, extra
        _no_traceback(capsys, message)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["render", scene, "--room", "0", "--views", "1", "--out", str(blocker)]) == 1
    _no_traceback(capsys, "exists and is not a directory")


@pytest.mark.parametrize("command", [["houses", "generate"], ["render", "SCENE", "--room", "0"], ["bench"],
                                     ["policy", "train"], ["policy", "eval", "--policy", "rotate"]])
def test_every_seed_option_refuses_a_negative_seed_before_any_work(command, small_dataset, tmp_path, capsys):
    """Before, render --seed -1 was numpy's "expected non-negative integer" traceback, and policy
    train / eval started their work with it."""
    command = [str(small_dataset / "procedural_000005") if part == "SCENE" else part for part in command]
    with pytest.raises(SystemExit) as exit_:
        main([*command, "--seed", "-1", "--out", str(tmp_path / "o")])
    assert exit_.value.code == 2 and not (tmp_path / "o").exists()
    assert capsys.readouterr().err.strip().splitlines()[-1].endswith("error: argument --seed: must not be negative, got -1")


def test_houses_commands_bad_options(small_dataset, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for count in ("0", "-2"):
        assert main(["houses", "generate", "--count", count, "--out", str(tmp_path / "h")]) == 1
        _no_traceback(capsys, f"--count must be at least 1, got {count}")
    assert main(["houses", "generate", "--count", "1", "--out", str(blocker)]) == 1
    _no_traceback(capsys, "exists and is not a directory")
    assert main(["houses", "preview", str(tmp_path / "nowhere"), "--out", str(tmp_path / "p.png")]) == 1
    _no_traceback(capsys, "nowhere")
    assert main(["houses", "preview", str(small_dataset / "procedural_000005"), "--out", str(blocker / "p.png")]) == 1
    _no_traceback(capsys, "exists and is not a directory")
    assert main(["houses", "preview", str(small_dataset / "procedural_000005"), "--out", str(tmp_path / "plan")]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {tmp_path / 'plan.png'}"
    assert (tmp_path / "plan.png").is_file()


def test_scene_info_bad_inputs(tmp_path, capsys):
    bad = write(tmp_path, GOOD.replace("R  1 0  0 0  b", "R  0 0  0 0  b"))
    assert main(["scene", "info", str(bad)]) == 1
    _no_traceback(capsys, "bad.house:5", "repeats line 4")
    (tmp_path / "empty").mkdir()
    assert main(["scene", "info", str(tmp_path / "empty")]) == 1
    _no_traceback(capsys, "no .house file")


def test_debug_shows_the_traceback(tmp_path):
    run = subprocess.run([sys.executable, "-m", "eval.cli", "--debug", "scene", "info", str(tmp_path / "x.house")],
                         capture_output=True, text=True)
    assert run.returncode != 0 and "Traceback" in run.stderr and "x.house" in run.stderr


def test_every_input_error_class_is_a_roomenv_error():
    from agents import UnknownAgentError
    from agents.base import NotFittedError
    from agents.models import ModelNotAvailableError
    from roomenv.labels import UnknownLabelError
    from roomenv.scene.builtin import UnknownSplitError
    from roomenv.scene.mp3d import SceneNotFoundError
    from roomenv.sim.renderer import RendererError

    for cls in (HouseFormatError, MeshFormatError, SceneFormatError, SceneNotFoundError, DataSourceError,
                UnknownLabelError, UnknownSplitError, UnknownAgentError, NotFittedError, ModelNotAvailableError,
                RendererError, ConfigError, EnvStateError):
        assert issubclass(cls, RoomenvError), cls


def test_image_agents_on_object_lists_fail_before_any_work(rooms_file, tmp_path, capsys):
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(rooms_file), "--eval", str(rooms_file),
                 "--agents", "logreg,cnn", "--out", str(tmp_path / "o"), "--quiet"]) == 1
    _no_traceback(capsys, "agents ['cnn'] read views", "has only object lists")
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(rooms_file), "--eval", str(rooms_file),
                 "--agents", "logreg,logreg-nearby", "--out", str(tmp_path / "o"), "--quiet"]) == 1
    _no_traceback(capsys, "agents ['logreg-nearby'] read ['seen_distance'], which only RoomClassifyActive-v0 observes")
