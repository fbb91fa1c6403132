"""Files from other people are never code: an SB3 model zip is read without unpickling anything,
and a Sweet Home 3D home reads models and textures only inside the folder, jar or zip they come
from. (Agent files: tests/test_agent_persistence.py.)"""

import base64
import json
import pickle
import warnings
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents.model_zip import load_model, record_spaces, space_from_json, space_to_json
from roomenv.errors import ConfigError


class _Touch:
    """Unpickling this creates the file ``path``: the stand-in for a hostile payload."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (Path.touch, (Path(self.path),))


class _TinyEnv(gym.Env):
    observation_space = gym.spaces.Dict({"belief": gym.spaces.Box(0.0, 1.0, (5,), np.float32),
                                         "depth": gym.spaces.Box(-np.inf, np.inf, (2, 3), np.float32)})
    action_space = gym.spaces.Discrete(4)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


@pytest.fixture(scope="module")
def tiny_zip(tmp_path_factory):
    from stable_baselines3 import PPO

    model = PPO("MultiInputPolicy", _TinyEnv(), n_steps=16, batch_size=16, seed=0, device="cpu")
    record_spaces(model, {"learning_rate": [3e-4, 0.0]})
    path = tmp_path_factory.mktemp("ppo") / "model.zip"
    model.save(path)
    return path, model


def _rewrite_data(source: Path, target: Path, change):
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for name in old.namelist():
            data = old.read(name)
            if name == "data":
                document = json.loads(data)
                change(document)
                data = json.dumps(document).encode()
            new.writestr(name, data)


def _payload(marker: Path) -> dict:
    return {":type:": "<class 'float'>", ":serialized:": base64.b64encode(pickle.dumps(_Touch(marker))).decode()}


def test_a_model_zip_loads_from_json_alone_and_acts_as_saved(tiny_zip):
    path, saved = tiny_zip
    model, space = load_model(path)
    assert space == saved.observation_space and model.action_space == saved.action_space
    assert np.isinf(space["depth"].low).all() and space["belief"].high.tolist() == [1.0] * 5
    obs = saved.observation_space.sample()
    assert model.predict(obs, deterministic=True)[0] == saved.predict(obs, deterministic=True)[0]
    assert model.lr_schedule(1.0) == pytest.approx(3e-4) and model.lr_schedule(0.0) == 0.0
    assert model.clip_range(0.5) == 0.2


def test_a_pickled_entry_in_a_model_zip_never_runs(tiny_zip, tmp_path):
    path, _ = tiny_zip
    marker = tmp_path / "ran"
    _rewrite_data(path, tmp_path / "clip.zip", lambda d: d.__setitem__("clip_range", _payload(marker)))
    model, _ = load_model(tmp_path / "clip.zip")   # SB3 would unpickle clip_range; roomenv replaces it
    assert not marker.exists() and model.clip_range(1.0) == 0.2
    _rewrite_data(path, tmp_path / "gamma.zip", lambda d: d.__setitem__("gamma", _payload(marker)))
    with pytest.raises(ConfigError, match=r"gamma.zip: its data pickles gamma, which roomenv never writes there"):
        load_model(tmp_path / "gamma.zip")
    assert not marker.exists()
    _rewrite_data(path, tmp_path / "old.zip", lambda d: d.pop("roomenv_spaces"))
    with pytest.raises(ConfigError, match=r"old.zip: this model zip records its spaces only as pickles"):
        load_model(tmp_path / "old.zip")
    _rewrite_data(path, tmp_path / "space.zip", lambda d: d["roomenv_spaces"].__setitem__("action_space", {"type": "X"}))
    with pytest.raises(ConfigError, match=r"space.zip: action_space: unknown space type 'X'"):
        load_model(tmp_path / "space.zip")
    with zipfile.ZipFile(path) as old, zipfile.ZipFile(tmp_path / "weights.zip", "w") as new:
        for name in old.namelist():   # a policy.pth that is a pickle of a payload, not tensors
            new.writestr(name, pickle.dumps(_Touch(marker)) if name == "policy.pth" else old.read(name))
    with pytest.raises(ConfigError, match=r"weights.zip: not a stable-baselines3 PPO model roomenv can read") as caught:
        load_model(tmp_path / "weights.zip")
    assert not marker.exists() and "\n" not in str(caught.value)


def test_spaces_survive_json_and_bad_descriptions_are_named():
    space = gym.spaces.Dict({"a": gym.spaces.Box(-1.0, 2.0, (2, 2), np.float32), "b": gym.spaces.Discrete(3, start=1),
                             "c": gym.spaces.MultiBinary(4), "d": gym.spaces.MultiDiscrete([2, 5])})
    assert space_from_json(json.loads(json.dumps(space_to_json(space))), "x") == space
    with pytest.raises(ConfigError, match=r"x.a: a Box space it cannot read"):
        space_from_json({"type": "Dict", "spaces": {"a": {"type": "Box", "shape": [2], "dtype": "<f4",
                                                           "low": [0, 0, 0], "high": [1, 1, 1]}}}, "x")
    with pytest.raises(ConfigError, match=r"x: a Box space it cannot read .*dtype object"):
        space_from_json({"type": "Box", "shape": [1], "dtype": "|O", "low": [0], "high": [1]}, "x")
    with pytest.raises(ConfigError, match=r"not Text"):
        space_to_json(gym.spaces.Text(5))


HOME = """<?xml version='1.0'?>
<home version='5500' wallHeight='250.0'>
  <level id='level0' name='Ground' elevation='0.0' floorThickness='12.0' height='250.0'/>
  <room level='level0' name='Kitchen'><point x='0' y='0'/><point x='400' y='0'/><point x='400' y='300'/><point x='0' y='300'/></room>
  <pieceOfFurniture level='level0' name='Fridge' model='{model}' x='100' y='100' width='60' depth='60' height='180'/>
</home>
"""
TETRA = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"


@pytest.mark.parametrize("where", ["../secret/model.obj", "ABSOLUTE", "inside/../../secret/model.obj", "link/model.obj"])
def test_a_home_reads_no_model_outside_its_resources(tmp_path, where):
    from roomenv.scene.sh3d import import_home

    secret = tmp_path / "secret"
    secret.mkdir()
    (secret / "model.obj").write_text(TETRA)
    resources = tmp_path / "resources"
    (resources / "inside").mkdir(parents=True)
    (resources / "link").symlink_to(secret)   # a link inside that points outside
    model = str(secret / "model.obj") if where == "ABSOLUTE" else where
    (resources / "Home.xml").write_text(HOME.format(model=model))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        imported = import_home(resources / "Home.xml", resources=resources, embedding=False)
    assert any(f"model {model!r} not found in the resources" in str(w.message) for w in caught)
    # drawn as a box of the piece's size, not the secret tetrahedron (whose faces would be 4)
    boxes = [mesh for name, (mesh, _) in imported.meshes.items() if "furniture" in name]
    assert boxes and all(len(mesh.faces) == 12 for mesh in boxes)
    # the same model inside the folder is read (the check is not a refusal of every model)
    (resources / "inside" / "model.obj").write_text(TETRA)
    (resources / "Home.xml").write_text(HOME.format(model="inside/model.obj"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        inside = import_home(resources / "Home.xml", resources=resources, embedding=False)
    assert sum(len(mesh.faces) for name, (mesh, _) in inside.meshes.items() if "furniture" in name) == 4


def _home(tmp_path, body: str, name: str = "Home.xml") -> Path:
    path = tmp_path / name
    path.write_text("<?xml version='1.0'?>\n<home version='5500' wallHeight='250.0'>\n"
                    "<level id='L' name='Ground' elevation='0' height='250'/>\n" + body + "\n</home>\n")
    return path


ROOM = ("<room level='L' name='Kitchen'><point x='0' y='0'/><point x='400' y='0'/><point x='400' y='300'/>"
        "<point x='0' y='300'/></room>")


@pytest.mark.parametrize("body, message", [
    (ROOM + "<pieceOfFurniture level='L' name='Odd' model='m.obj' x='100' y='100' width='60' depth='60' height='80' "
     "modelRotation='nan 0 0 0 1 0 0 0 1'/>", r"<pieceOfFurniture> 'Odd' attribute 'modelRotation' = 'nan 0 0 0 1 0 0 "
     r"0 1' holds a NaN"),
    (ROOM + "<wall level='L' xStart='0' yStart='0' xEnd='400' yEnd='0' height='250' thickness='10' arcExtent='6.2832'/>",
     r"<wall> attribute 'arcExtent' = '6.2832' is a full circle"),
    ("<level id='L' name='Again' elevation='250' height='250'/>" + ROOM, r"<level> id 'L' is given to 2 levels"),
    (ROOM + "<furnitureGroup name='g'>" * 1500 + "</furnitureGroup>" * 1500, r"is nested more than 64 groups deep"),
])
def test_a_home_that_would_write_wrong_geometry_is_refused_by_element(tmp_path, body, message):
    from roomenv.scene.sh3d import HomeFormatError, import_home

    with pytest.raises(HomeFormatError, match=message):
        import_home(_home(tmp_path, body), resources=tmp_path, embedding=False)


def test_a_model_with_nan_vertices_is_drawn_as_a_box(tmp_path):
    from roomenv.scene.sh3d import import_home

    (tmp_path / "m.obj").write_text("v nan 0 0\n" + TETRA)
    body = ROOM + "<pieceOfFurniture level='L' name='Odd' model='m.obj' x='100' y='100' width='60' depth='60' height='80'/>"
    with pytest.warns(UserWarning, match=r"model 'm.obj' has NaN or infinite vertex coordinates: drawn as a box"):
        imported = import_home(_home(tmp_path, body), resources=tmp_path, embedding=False)
    assert all(np.isfinite(mesh.vertices).all() for mesh, _ in imported.meshes.values())


def test_an_import_is_written_whole_verified_and_never_over_another_home(tmp_path, monkeypatch, capsys):
    from eval.cli import main
    from roomenv.scene import mesh as mesh_module

    out = tmp_path / "out"
    first = _home(tmp_path, ROOM, "a b.xml")
    assert main(["scene", "import-sh3d", str(first), "--out", str(out), "--no-embedding"]) == 0
    assert sorted(p.name for p in (out / "sh3d_a_b").iterdir()) == [
        "sh3d_a_b.glb", "sh3d_a_b.house", "sh3d_a_b_roomenv.json", "sh3d_a_b_semantic.ply"]
    assert main(["scene", "import-sh3d", str(first), "--out", str(out), "--no-embedding"]) == 0   # same home again
    second = _home(tmp_path, ROOM.replace("Kitchen", "Bedroom"), "a_b.xml")
    capsys.readouterr()
    assert main(["scene", "import-sh3d", str(second), "--out", str(out), "--no-embedding"]) == 1
    assert "already holds the scene of" in capsys.readouterr().err
    kept = json.loads((out / "sh3d_a_b" / "sh3d_a_b_roomenv.json").read_text())
    assert kept["sweethome3d_file"] == str(first)   # the first home's scene, untouched
    # interrupted while writing: nothing of the new scene is left, not even a staging folder
    third = _home(tmp_path, ROOM, "c.xml")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(mesh_module, "write_semantic_ply", interrupted)
    monkeypatch.setattr("roomenv.scene.mp3d.write_semantic_ply", interrupted)
    assert main(["scene", "import-sh3d", str(third), "--out", str(out), "--no-embedding"]) == 130
    assert sorted(p.name for p in out.iterdir()) == ["sh3d_a_b"]
    monkeypatch.undo()
    # a point 9,999.99 m away: the written .house would not read back, so nothing is written
    far = _home(tmp_path, ROOM.replace("<point x='400' y='300'/>", "<point x='999999' y='300'/>"), "far.xml")
    assert main(["scene", "import-sh3d", str(far), "--out", str(out), "--no-embedding"]) == 1
    assert "far.xml: the scene written from it fails roomenv's own checks" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["sh3d_a_b"]
