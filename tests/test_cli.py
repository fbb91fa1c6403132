import json
import subprocess
import sys

import numpy as np

from eval.cli import main


def test_scene_info_json_on_real_house(real_house, capsys):
    assert main(["scene", "info", str(real_house), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["n_regions"] == 10 and len(info["rooms"]) == 10
    assert info["n_objects"] == 187 and len(info["objects"]) == 187
    kitchen = info["rooms"][9]
    assert kitchen["label"] == "kitchen" and kitchen["region_code"] == "k"
    assert "sink" in kitchen["object_counts"]["mpcat40"] and "sink" in kitchen["object_counts"]["nyuClass"]
    fridge = [o for o in info["objects"] if o["nyuClass"] == "dishwasher"]
    assert fridge and fridge[0]["mpcat40"] == "appliance"


def test_houses_generate_is_deterministic(tmp_path, capsys):
    for out in ("a", "b"):
        assert main(["houses", "generate", "--seed", "7", "--count", "3", "--out", str(tmp_path / out),
                     "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "3 house(s) in" in text and "procedural_000009" in text
    for seed in (7, 8, 9):
        name = f"procedural_{seed:06d}/procedural_{seed:06d}.house"
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_preview_and_scene_info_on_generated_house(tmp_path, small_dataset, capsys):
    scene = small_dataset / "procedural_000003"
    out = tmp_path / "plan.png"
    assert main(["houses", "preview", str(scene), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["scene", "info", str(scene)]) == 0
    text = capsys.readouterr().out
    assert "hallway" in text and "nyuClass" in text and "2 level(s)" in text


def test_errors_exit_1_with_a_message(tmp_path, capsys):
    assert main(["scene", "info", str(tmp_path / "missing.house")]) == 1
    assert "missing.house" in capsys.readouterr().err
    bad = tmp_path / "bad.house"
    bad.write_text("ASCII 1.1\nR 0 0\n")
    assert main(["scene", "info", str(bad)]) == 1
    assert "bad.house:2: R line has 2 fields" in capsys.readouterr().err


def test_help_and_usage_errors():
    run = subprocess.run([sys.executable, "-m", "eval.cli", "--help"], capture_output=True, text=True)
    assert run.returncode == 0 and "houses" in run.stdout
    run = subprocess.run([sys.executable, "-m", "eval.cli", "houses", "frobnicate"], capture_output=True, text=True)
    assert run.returncode == 2


def test_render_writes_views_maps_and_poses(small_dataset, tmp_path, capsys):
    out = tmp_path / "views"
    assert main(["render", str(small_dataset / "procedural_000005"), "--room", "1", "--views", "2",
                 "--resolution", "32", "--out", str(out)]) == 0
    assert "room 1" in capsys.readouterr().out
    names = sorted(p.name for p in out.iterdir())
    assert names == ["free_space.png", "poses.json", *(f"view_{i:03d}_{kind}.png" for i in range(2)
                                                        for kind in ("depth", "ids", "ids_colour", "rgb"))]
    poses = json.loads((out / "poses.json").read_text())
    assert poses["room"] == 1 and len(poses["poses"]) == 2 and poses["free_cells"] > 0
    from PIL import Image

    rgb = np.asarray(Image.open(out / "view_000_rgb.png"))
    assert rgb.shape == (32, 32, 3) and rgb.std() > 5


def test_houses_builtin_reports_the_set(capsys):
    assert main(["houses", "builtin", "--split", "test"]) == 0
    out = capsys.readouterr().out
    assert "built-in house set" in out and "(test): 8 houses" in out
