"""Fuzzing every reader with a seeded corpus of mutated valid files: each case loads and passes the
reader's invariants, or raises the reader's own error class - never another exception, a hang
(each case runs under a 10 s alarm) or a large allocation (checked by peak memory)."""

import json
import re
import resource
import signal
from contextlib import contextmanager

import numpy as np
import pytest

from roomenv import labels
from roomenv.rooms import DataSourceError, jsonl_records
from roomenv.scene.house_file import HouseFormatError, read_house
from roomenv.scene.mesh import MeshFormatError, MeshPart, read_glb, read_semantic_ply, write_glb, write_semantic_ply
from roomenv.scene.mp3d import SceneFormatError, read_metadata
from tests.test_house_file import GOOD

CASES = 120
TOKENS = ["1e300", "-1e300", "nan", "inf", "-5", "-1", "0", "999999999999", "3.5", "x", "#", "", "-0"]


class Hang(Exception):
    pass


@contextmanager
def alarm(seconds=10):
    def fire(signum, frame):
        raise Hang(f"case ran longer than {seconds} s")

    previous = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def mutate_text(text: str, rng: np.random.Generator) -> bytes:
    """One or two of: truncation, duplicated/dropped/swapped lines, swapped fields, odd numbers, random bytes."""
    lines = text.splitlines(keepends=True)
    for _ in range(int(rng.integers(1, 3))):
        kind = int(rng.integers(0, 7))
        i = int(rng.integers(0, len(lines))) if lines else 0
        if kind == 0 and lines:
            lines.insert(i, lines[i])
        elif kind == 1 and len(lines) > 1:
            del lines[i]
        elif kind == 2 and len(lines) > 1:
            j = int(rng.integers(0, len(lines)))
            lines[i], lines[j] = lines[j], lines[i]
        elif kind == 3 and lines:
            fields = lines[i].split()
            if len(fields) > 2:
                a, b = rng.choice(len(fields), 2, replace=False)
                fields[a], fields[b] = fields[b], fields[a]
                lines[i] = " ".join(fields) + "\n"
        elif kind == 4 and lines:
            fields = lines[i].split()
            if fields:
                fields[int(rng.integers(0, len(fields)))] = str(rng.choice(TOKENS))
                lines[i] = " ".join(fields) + "\n"
        elif kind == 5:
            data = "".join(lines).encode()
            return data[: int(rng.integers(0, max(1, len(data))))]
        else:
            data = bytearray("".join(lines).encode())
            for _ in range(int(rng.integers(1, 8))):
                if data:
                    data[int(rng.integers(0, len(data)))] = int(rng.integers(0, 256))
            return bytes(data)
    return "".join(lines).encode()


def mutate_bytes(data: bytes, rng: np.random.Generator) -> bytes:
    data = bytearray(data)
    kind = int(rng.integers(0, 4))
    if kind == 0:
        return bytes(data[: int(rng.integers(0, len(data)))])
    if kind == 1:
        for _ in range(int(rng.integers(1, 16))):
            data[int(rng.integers(0, len(data)))] = int(rng.integers(0, 256))
        return bytes(data)
    if kind == 2:   # NaN / huge floats somewhere in the body
        at = int(rng.integers(len(data) // 4, len(data) - 4))
        data[at:at + 4] = np.array([rng.choice([np.nan, np.inf, 1e38, -1e30])], dtype="<f4").tobytes()
        return bytes(data)
    at = int(rng.integers(0, len(data)))
    return bytes(data[:at] + bytes(rng.integers(0, 256, int(rng.integers(1, 64)), dtype=np.uint8)) + data[at:])


def run_corpus(make_case, load, error_class, check, cases=CASES):
    rng = np.random.default_rng(20261215)
    before = peak_rss_mb()
    outcomes = {"loaded": 0, "rejected": 0}
    for number in range(cases):
        case = make_case(rng)
        with alarm():
            try:
                result = load(case)
            except error_class:
                outcomes["rejected"] += 1
                continue
            except Exception as error:  # noqa: BLE001 - the point of the test
                pytest.fail(f"case {number}: {type(error).__name__}: {error}")
        check(result)
        outcomes["loaded"] += 1
    assert peak_rss_mb() - before < 500, "a mutated file made a reader allocate hundreds of MB"
    assert outcomes["rejected"] > 0    # the corpus does reach the error paths
    return outcomes


def check_scene(scene):
    room_ids = [r.id for r in scene.rooms]
    assert len(set(room_ids)) == len(room_ids)
    assert len({o.id for o in scene.objects}) == len(scene.objects)
    for room in scene.rooms:
        assert np.all(room.box.lo <= room.box.hi) and np.all(np.isfinite(room.box.lo))
    for obj in scene.objects:
        assert obj.room_id in room_ids or obj.room_id == -1
        assert np.all(np.isfinite(obj.position)) and np.all(np.abs(obj.position) <= 10_000)
        assert np.all(obj.obb.radii >= 0)


def test_fuzz_house_reader(tmp_path):
    path = tmp_path / "fuzz.house"

    def load(data):
        path.write_bytes(data)
        return read_house(path)

    outcomes = run_corpus(lambda rng: mutate_text(GOOD, rng), load, HouseFormatError, check_scene, cases=300)
    assert outcomes["loaded"] > 0


def test_fuzz_room_object_lists(tmp_path):
    rows = [{"id": "a", "room": "kitchen", "objects": ["stove", "sink"]},
            {"id": "b", "room": "bedroom", "objects": ["bed", "lamp"]},
            {"room": "bathroom", "objects": ["toilet"]}]
    text = "".join(json.dumps(r) + "\n" for r in rows)
    path = tmp_path / "fuzz.jsonl"
    vocab = set(labels.vocabulary("nyuClass"))

    def load(data):
        path.write_bytes(data)
        return jsonl_records(path, "nyuClass")

    def check(records):
        for record in records:
            assert record.label in labels.ROOM_LABELS
            assert set(record.object_labels["nyuClass"]) <= vocab

    with _quiet():
        run_corpus(lambda rng: mutate_text(text, rng), load, DataSourceError, check, cases=200)


@contextmanager
def _quiet():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def _tiny_mesh():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1], [0, 0, 1]], dtype=np.float32)
    faces = np.array([[0, 1, 2], [1, 3, 2], [0, 4, 1]], dtype=np.int32)
    return vertices, faces, np.array([-1, 3, 7], dtype=np.int32)


def check_part(part: MeshPart):
    assert np.isfinite(part.vertices).all()
    assert len(part.faces) == 0 or (part.faces.min() >= 0 and part.faces.max() < len(part.vertices))
    assert len(part.face_ids) == len(part.faces)


def test_fuzz_semantic_ply(tmp_path):
    vertices, faces, ids = _tiny_mesh()
    good = tmp_path / "good.ply"
    write_semantic_ply(good, vertices, faces, ids, np.full((len(vertices), 4), 200, np.uint8))
    data, path = good.read_bytes(), tmp_path / "fuzz.ply"
    header_end = data.index(b"end_header")

    def make(rng):
        if rng.random() < 0.3:   # header counts: huge, negative, not numbers
            head = data[:header_end].decode()
            head = head.replace("element vertex 5", f"element vertex {rng.choice(['999999999999', '-3', 'x', '6'])}")
            return head.encode() + data[header_end:]
        return mutate_bytes(data, rng)

    def load(case):
        path.write_bytes(case)
        return read_semantic_ply(path)

    with _quiet():
        run_corpus(make, load, MeshFormatError, check_part)


def test_fuzz_glb(tmp_path):
    vertices, faces, ids = _tiny_mesh()
    good = tmp_path / "good.glb"
    write_glb(good, [MeshPart(vertices, faces, ids, colors=np.full((len(vertices), 4), 200, np.uint8), name="a")])
    data, path = good.read_bytes(), tmp_path / "fuzz.glb"

    def load(case):
        path.write_bytes(case)
        return read_glb(path)

    def check(parts):
        for part in parts:
            check_part(part)

    with _quiet():
        run_corpus(lambda rng: mutate_bytes(data, rng), load, MeshFormatError, check)


def test_fuzz_scene_metadata(tmp_path):
    text = json.dumps({"source": "procedural", "seed": 3, "attributions": [{"model": "bed", "creator": "x",
                                                                            "license": "CC0"}]}, indent=1)
    path = tmp_path / "fuzz_roomenv.json"

    def load(case):
        path.write_bytes(case)
        return read_metadata(path)

    def check(metadata):
        assert isinstance(metadata, dict)
        assert isinstance(metadata.get("source", ""), str)

    run_corpus(lambda rng: mutate_text(text, rng), load, SceneFormatError, check)


#: a two-room home, one element a line, with the attributes the importer reads
HOME = """<?xml version='1.0'?>
<home version='5500' wallHeight='250.0'>
  <level id='level0' name='Ground' elevation='0.0' floorThickness='12.0' height='250.0'/>
  <room level='level0' name='Kitchen'><point x='0' y='0'/><point x='400' y='0'/><point x='400' y='300'/><point x='0' y='300'/></room>
  <room level='level0' name='Bedroom'><point x='400' y='0'/><point x='800' y='0'/><point x='800' y='300'/><point x='400' y='300'/></room>
  <wall level='level0' xStart='0' yStart='0' xEnd='800' yEnd='0' height='250' thickness='10'/>
  <wall level='level0' xStart='400' yStart='0' xEnd='400' yEnd='300' height='250' thickness='10' leftSideColor='FF808080'/>
  <doorOrWindow level='level0' name='Door' x='400' y='150' angle='1.5708' width='90' depth='10' height='200' doorOrWindow='true'/>
  <pieceOfFurniture level='level0' name='Fridge' x='100' y='100' width='60' depth='60' height='180' color='FFFFFFFF'/>
  <pieceOfFurniture level='level0' name='Bed' x='600' y='150' angle='0.3' width='140' depth='200' height='50' elevation='0'/>
  <pieceOfFurniture level='level0' name='Sink' x='300' y='50' width='60' depth='50' height='90' modelRotation='1 0 0 0 1 0 0 0 1'/>
</home>
"""
ATTRIBUTE = re.compile(r"(\w+)='([^']*)'")


def mutate_home(rng: np.random.Generator) -> bytes:
    """Mostly one to three attribute values replaced by odd numbers or words, else a text mutation."""
    if rng.random() >= 0.6:
        return mutate_text(HOME, rng)
    text = HOME
    for _ in range(int(rng.integers(1, 4))):
        spots = list(ATTRIBUTE.finditer(text))
        spot = spots[int(rng.integers(0, len(spots)))]
        text = text[:spot.start(2)] + str(rng.choice([*TOKENS, "NaN", "-400", "0 0"])) + text[spot.end(2):]
    return text.encode()


def test_fuzz_sweet_home_3d(tmp_path):
    from roomenv.scene.sh3d import HomeFormatError, import_home

    path = tmp_path / "Home.xml"

    def load(case):
        path.write_bytes(case)
        return import_home(path, tmp_path, embedding=False).scene

    with _quiet():
        outcomes = run_corpus(mutate_home, load, HomeFormatError, check_scene, cases=1000)
    assert outcomes["loaded"] > 100


def test_fuzz_scene_graph(tmp_path):
    pytest.importorskip("spark_dsg")
    from roomenv.scene.dsg import SceneGraphError, read_scene_graph
    from tests.test_dsg import BEDROOM, KITCHEN, LABELS, OBJECTS, make_graph

    good = make_graph(tmp_path / "good.json", [KITCHEN, BEDROOM], OBJECTS, labelspace=LABELS)
    text = json.dumps(json.loads(good.read_text()), indent=1)   # a value a line, so line mutations reach them
    path = tmp_path / "fuzz.json"

    def load(case):
        path.write_bytes(case)
        return read_scene_graph(path, embedding=False)

    with _quiet():
        outcomes = run_corpus(lambda rng: mutate_text(text, rng), load, SceneGraphError, check_scene, cases=200)
    assert outcomes["loaded"] > 0
