"""roomenv bench --workers N: episode collection, rendering and scoring as Ray tasks give the serial
run's results; a dying worker's tasks are retried; unreachable clusters fail in one line."""

import json
import subprocess
import sys

import pytest

from eval.benchmark import BenchConfig, run_benchmark
from eval.cli import main

ray = pytest.importorskip("ray")
pytestmark = pytest.mark.slow
AGENTS = ("majority", "logreg", "color-histogram")   # language, and an image agent that trains on views


def config(dataset, **extra):
    return BenchConfig(source="mp3d", train=str(dataset), eval=str(dataset), train_split="train",
                       eval_split="test", agents=AGENTS, views=3, train_views=2, resolution=48,
                       progress=False, **extra)


def comparable(results):
    """What must not change between a serial and a parallel run."""
    return {"rooms": results["rooms"],
            "agents": {name: {k: row[k] for k in ("accuracy", "image_accuracy", "rooms", "confusion", "n_images")}
                       for name, row in results["agents"].items()}}


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty view cache per run, so the workers really render."""
    def use(name):
        monkeypatch.setenv("ROOMENV_CACHE", str(tmp_path / name))
    return use


def test_two_workers_give_the_serial_results_even_when_a_worker_dies(small_dataset, fresh_cache, tmp_path,
                                                                     monkeypatch):
    fresh_cache("serial")
    serial = run_benchmark(config(small_dataset))
    assert all(len(room["poses"]) == 3 for room in serial["rooms"])
    # two workers, one of them killed in its first task: Ray retries the task on another worker,
    # and the results are the serial run's
    marker = tmp_path / "kill-marker"
    monkeypatch.setenv("ROOMENV_TEST_KILL_WORKER_ONCE", str(marker))
    fresh_cache("parallel")
    parallel = run_benchmark(config(small_dataset, workers=2))
    assert marker.is_file()   # a worker did die
    assert comparable(parallel) == comparable(serial)
    assert not ray.is_initialized()   # the run shut down the Ray it started


def test_language_rooms_run_in_chunks(tmp_path):
    train = tmp_path / "rooms.jsonl"
    rows = [{"room": "kitchen", "objects": ["refrigerator", "stove"]}, {"room": "bedroom", "objects": ["bed"]}] * 6
    train.write_text("".join(json.dumps(r) + "\n" for r in rows))
    base = dict(source="rooms-jsonl", train=str(train), eval=str(train), agents=("majority", "logreg"), progress=False)
    serial, parallel = run_benchmark(BenchConfig(**base)), run_benchmark(BenchConfig(**base, workers=2))
    assert comparable(parallel) == comparable(serial) and parallel["agents"]["logreg"]["accuracy"] == 1.0


def test_unreachable_cluster_is_a_one_line_error(tmp_path, capsys):
    from eval.ray_executor import RayClusterError, RayExecutor

    with pytest.raises(RayClusterError, match="cannot reach the Ray cluster at 127.0.0.1:9"):
        RayExecutor(2, "127.0.0.1:9")
    with pytest.raises(RayClusterError, match="expected 'auto' or HOST:PORT"):
        RayExecutor(2, "nonsense")
    train = tmp_path / "rooms.jsonl"
    train.write_text(json.dumps({"room": "kitchen", "objects": ["stove"]}) + "\n")
    code = main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(train), "--agents",
                 "majority", "--workers", "2", "--ray-address", "127.0.0.1:9", "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and err == ["roomenv: error: cannot reach the Ray cluster at 127.0.0.1:9: Connection refused"]
    assert main(["bench", "--source", "rooms-jsonl", "--train", str(train), "--eval", str(train), "--agents",
                 "majority", "--ray-address", "auto", "--out", str(tmp_path / "o")]) == 1
    assert "--ray-address needs --workers N" in capsys.readouterr().err


def test_without_workers_ray_is_never_imported(tmp_path):
    train = tmp_path / "rooms.jsonl"
    train.write_text(json.dumps({"room": "kitchen", "objects": ["stove"]}) + "\n")
    script = ("import sys; from eval.benchmark import BenchConfig, run_benchmark; "
              f"run_benchmark(BenchConfig(source='rooms-jsonl', train={str(train)!r}, eval={str(train)!r}, "
              "agents=('majority',), progress=False)); print('ray' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
