"""Scene graphs (spark-dsg, Hydra's format) in and out: roomenv/scene/dsg.py, the 'dsg' source,
cross-source benchmarks and the CLI."""

import json
import warnings

import gymnasium as gym
import numpy as np
import pytest

import roomenv  # noqa: F401
from eval.cli import main
from roomenv import labels
from roomenv.errors import ConfigError, MissingFileError
from roomenv.rooms import DataSourceError
from roomenv.scene.dsg import SceneGraphError, read_scene_graph, write_scene_graph
from roomenv.scene.mp3d import load_scene

dsg = pytest.importorskip("spark_dsg")


def make_graph(path, rooms, objects, labelspace=None, room_labelspace=None, places=False, edges=True):
    """rooms: [(id, name, gt_labels or None, center, size)]; objects: [(id, name, semantic_label,
    position, room id or None)]. With ``places`` objects hang under places under rooms (Hydra)."""
    graph = dsg.DynamicSceneGraph()
    for room_id, name, gt, center, size in rooms:
        attributes = dsg.RoomNodeAttributes()
        attributes.name = name
        attributes.position = np.array(center, float)
        if size is not None:
            attributes.bounding_box = dsg.BoundingBox(np.array(size, float), np.array(center, float))
        if gt is not None:
            attributes.metadata.set({"gt_labels": gt})
        graph.add_node(dsg.DsgLayers.ROOMS, dsg.NodeSymbol("R", room_id), attributes)
    for object_id, name, label, position, room_id in objects:
        attributes = dsg.ObjectNodeAttributes()
        attributes.name = name
        attributes.semantic_label = label
        attributes.position = np.array(position, float)
        graph.add_node(dsg.DsgLayers.OBJECTS, dsg.NodeSymbol("O", object_id), attributes)
        if room_id is not None and edges:
            parent = dsg.NodeSymbol("R", room_id)
            if places:
                place = dsg.PlaceNodeAttributes()
                place.position = np.array(position, float)
                graph.add_node(dsg.DsgLayers.PLACES, dsg.NodeSymbol("p", object_id), place)
                graph.insert_edge(parent, dsg.NodeSymbol("p", object_id))
                parent = dsg.NodeSymbol("p", object_id)
            graph.insert_edge(parent, dsg.NodeSymbol("O", object_id))
    if labelspace:
        graph.set_labelspace(dsg.Labelspace(labelspace), graph.get_layer(dsg.DsgLayers.OBJECTS).id, 0)
    if room_labelspace:
        graph.set_labelspace(dsg.Labelspace(room_labelspace), graph.get_layer(dsg.DsgLayers.ROOMS).id, 0)
    graph.save(str(path), include_mesh=False)
    return path


KITCHEN = (0, "R0", ["kitchen"], (0, 0, 1), (4, 4, 2))
BEDROOM = (1, "R1", ["bedroom"], (10, 0, 1), (4, 4, 2))
OBJECTS = [(0, "Fridge", 0, (1, 1, 1), 0), (1, "stove", 1, (-1, 1, 0.5), 0), (2, "bed", 2, (10, 1, 0.5), 1)]
LABELS = {0: "fridge", 1: "stove", 2: "bed"}


def test_reads_the_real_hydra_apartment(real_dsg):
    scene = read_scene_graph(real_dsg, embedding=False)
    assert scene.id == "uh2_apartment" and len(scene.rooms) == 4 and len(scene.objects) == 31
    assert [r.labels for r in scene.rooms] == [("dining room", "kitchen"), ("bedroom",), ("office",), ("bedroom",)]
    assert [len(scene.objects_in(r.id)) for r in scene.rooms] == [10, 8, 6, 7]
    assert {o.raw_category for o in scene.objects} == {"bed", "cabinet", "chair", "counter", "mirror", "shelf",
                                                       "stairs", "table", "wardrobe"}
    assert scene.room_object_labels(1, "mpcat40") == ["bed", "cabinet", "chair", "furniture", "mirror", "shelving"]
    for room in scene.rooms:   # the reader copies spark-dsg's arrays (its views die with the graph)
        for obj in scene.objects_in(room.id):
            assert np.all(np.abs(obj.position - room.box.center) <= room.box.size / 2 + 1.0), (room.id, obj)
    np.testing.assert_allclose(scene.rooms[0].box.size, [11.7, 6.9, 1.926], atol=1e-3)


def test_dsg_source_in_the_env_and_multi_label_rooms(real_dsg):
    env = gym.make("RoomClassify-v0", source="dsg", data_path=str(real_dsg), label_space="mpcat40")
    base = env.unwrapped
    assert base.obs_keys == ("objects", "room_size", "object_labels", "object_positions", "object_mask")
    assert len(base.records) == 4 and base.name_report.to_dict()["n_mapped"] == 31
    obs, info = env.reset(seed=0)
    assert info["labels"] == ["dining room", "kitchen"] and obs["object_mask"].sum() == 10
    np.testing.assert_allclose(obs["room_size"], [11.7, 6.9, 1.926], atol=1e-3)
    for answer in ("kitchen", "dining room"):   # either ground truth is a right answer
        env.reset(options={"episode_index": 0})
        assert env.step(base.room_labels.index(answer))[1] == 1.0
    env.reset(options={"episode_index": 0})
    assert env.step(base.room_labels.index("bedroom"))[1] == 0.0
    from gymnasium.utils.env_checker import check_env
    check_env(base)
    # the active env observes only rendered views: a graph without meshes is refused, saying why
    with pytest.raises(ConfigError, match="observes only what its camera shows.*source 'dsg' has only object lists"):
        gym.make("RoomClassifyActive-v0", source="dsg", data_path=str(real_dsg))


@pytest.mark.parametrize("suffix", [".json", ".sparkdsg"])
def test_round_trip_keeps_rooms_labels_memberships_and_positions(small_dataset, real_house, tmp_path, suffix):
    for source in (load_scene(sorted(small_dataset.iterdir())[0]), load_scene(real_house)):
        path = write_scene_graph(source, tmp_path / f"{source.id}{suffix}")
        back = read_scene_graph(path, embedding=False)
        assert back.id == source.id
        assert [(r.id, r.label, r.region_code) for r in back.rooms] == [(r.id, r.label, r.region_code) for r in source.rooms]
        for a, b in zip(source.rooms, back.rooms):
            np.testing.assert_allclose(b.box.lo, a.box.lo, atol=1e-3)
            np.testing.assert_allclose(b.box.hi, a.box.hi, atol=1e-3)
        assert len(back.objects) == len(source.objects)
        for a, b in zip(source.objects, back.objects):
            assert (b.room_id, b.nyu_class, b.mpcat40, b.raw_category) == (a.room_id, a.nyu_class, a.mpcat40, a.raw_category)
            np.testing.assert_allclose(b.position, a.position, atol=1e-3)
        pairs = lambda portals: {frozenset((p.room0, p.room1)) for p in portals}  # noqa: E731  (edges: one per pair)
        assert pairs(back.portals) == {p for p in pairs(source.portals) if len(p) == 2 and min(p) >= 0}
        # spark-dsg itself reads what roomenv wrote
        graph = dsg.DynamicSceneGraph.load(str(path))
        assert graph.get_layer(dsg.DsgLayers.ROOMS).num_nodes() == len(source.rooms)
        assert graph.get_layer(dsg.DsgLayers.OBJECTS).num_nodes() == len(source.objects)


def test_membership_through_places_by_box_and_objects_in_no_room(tmp_path):
    objects = [(0, "Fridge", 0, (1, 1, 1), 0), (1, "stove", 1, (-1, 1, 0.5), None),   # no edge: in R0's box
               (2, "bed", 2, (10, 1, 0.5), 1), (3, "bed", 2, (50, 50, 0), None)]     # in no room at all
    path = make_graph(tmp_path / "g.json", [KITCHEN, BEDROOM], objects, LABELS, places=True)
    with pytest.warns(UserWarning) as caught:
        scene = read_scene_graph(path, embedding=False)
    messages = " ".join(str(w.message) for w in caught)
    assert "1 object(s) have no room edge and were placed by room box" in messages
    assert "1 object(s) are in no room" in messages
    assert [o.room_id for o in scene.objects] == [0, 0, 1, -1]
    assert scene.room_object_labels(0, "nyuClass") == ["refrigerator", "stove"]


def test_room_labels_from_gt_labels_labelspace_or_name(tmp_path):
    rooms = [(0, "R0", None, (0, 0, 1), (4, 4, 2)),            # labelspace name (semantic_label 0 below)
             (1, "Corridor", None, (10, 0, 1), (4, 4, 2)),      # its name, mapped
             (2, "R2", [], (20, 0, 1), (4, 4, 2)),              # empty gt_labels: unlabelled
             (3, "Balcony", None, (30, 0, 1), (4, 4, 2))]       # outdoor: unlabelled
    objects = [(i, "bed", 0, (10 * i, 0, 1), i) for i in range(4)]
    graph = dsg.DynamicSceneGraph()
    path = make_graph(tmp_path / "g.json", rooms, objects, {0: "bed"}, room_labelspace={0: "Study"})
    graph = dsg.DynamicSceneGraph.load(str(path))
    for node in graph.get_layer(dsg.DsgLayers.ROOMS).nodes:   # only R0 takes its label from the labelspace
        node.attributes.semantic_label = 0 if node.id.category_id == 0 else node.attributes.NO_SEMANTIC_LABEL
    graph.save(str(path), include_mesh=False)
    with pytest.warns(UserWarning, match="2 room\\(s\\) have no room label"):
        scene = read_scene_graph(path, embedding=False)
    assert [r.label for r in scene.rooms] == ["office", "hallway", None, None]


def test_labels_outside_the_labelspace_fall_back_to_names(tmp_path):
    objects = [(0, "refrigerator", 7, (1, 1, 1), 0), (1, "stove", 1, (-1, 1, 0.5), 0)]
    path = make_graph(tmp_path / "g.json", [KITCHEN], objects, {1: "stove"})
    with pytest.warns(UserWarning, match="1 object\\(s\\) have a semantic_label outside the objects labelspace"):
        scene = read_scene_graph(path, embedding=False)
    assert scene.room_object_labels(0, "nyuClass") == ["refrigerator", "stove"]


def test_bad_graphs_give_one_line_errors_naming_the_file(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(SceneGraphError, match=r"bad.json: spark-dsg cannot read this scene graph \(.*parse error"):
        read_scene_graph(bad)
    with pytest.raises(MissingFileError, match="scene graph file not found"):
        read_scene_graph(tmp_path / "absent.json")
    no_rooms = make_graph(tmp_path / "no_rooms.json", [], OBJECTS[:1], LABELS)
    with pytest.raises(SceneGraphError, match=r"no_rooms.json: the scene graph has no ROOMS layer"):
        read_scene_graph(no_rooms)
    no_objects = make_graph(tmp_path / "no_objects.json", [KITCHEN], [], LABELS)
    with pytest.raises(SceneGraphError, match=r"no_objects.json: the scene graph has no OBJECTS layer"):
        read_scene_graph(no_objects)
    empty_room = make_graph(tmp_path / "empty_room.json", [KITCHEN, BEDROOM], OBJECTS[:2], LABELS)
    with pytest.warns(UserWarning, match=r"1 room\(s\) have no objects: 1"):
        read_scene_graph(empty_room, embedding=False)
    assert main(["scene", "info", str(bad)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("roomenv: error: ") and "bad.json" in err[-1]
    with pytest.raises(DataSourceError, match="scene graph file not found: .*nope.json"):
        gym.make("RoomClassify-v0", source="dsg", data_path=f"{empty_room},{tmp_path / 'nope.json'}")
    with pytest.raises(labels.UnknownLabelError, match="unknown label space 'hydra'"):
        gym.make("RoomClassify-v0", source="dsg", data_path=str(empty_room), label_space="hydra")



def test_implausible_coordinates_are_refused_naming_the_file_node_and_field(tmp_path):
    """A position of 1e300 m or a room box 5 km wide is a corrupt graph: before, both loaded as they
    were. (spark-dsg itself calls a box with a negative side invalid: the room then has no box.)"""
    far = make_graph(tmp_path / "far.json", [KITCHEN, BEDROOM],
                     [*OBJECTS[:2], (2, "bed", 2, (10, 1, 1e300), 1)], LABELS)
    with pytest.raises(SceneGraphError, match=r"far.json: object node O2 \('bed'\): position = "
                                              r"\[10.0, 1.0, 1e\+300\] is implausible \(each must be finite"):
        read_scene_graph(far, embedding=False)
    wide = make_graph(tmp_path / "wide.json", [KITCHEN, (1, "R1", ["bedroom"], (10, 0, 1), (4, 5000, 2))],
                      OBJECTS, LABELS)
    with pytest.raises(SceneGraphError, match=r"wide.json: room node R1 .*dimensions .* <= 1000 m"):
        read_scene_graph(wide, embedding=False)
    graph = json.loads(make_graph(tmp_path / "good.json", [KITCHEN, BEDROOM], OBJECTS, LABELS).read_text())
    for node in graph["nodes"]:
        if node["attributes"]["name"] == "Fridge":    # an oriented box as roomenv writes one, with a bad radius
            node["attributes"]["metadata"] = {"obb": {"center": [1, 1, 1], "axis0": [1, 0, 0], "axis1": [0, 1, 0],
                                                      "radii": [0.5, "x", 0.5]}}
        if node["attributes"]["name"] == "R0":
            node["attributes"]["metadata"] = {"gt_labels": ["kitchen"], "height": -3}
    bad_obb = tmp_path / "bad_obb.json"
    bad_obb.write_text(json.dumps(graph))
    with pytest.raises(SceneGraphError, match=r"bad_obb.json: room node R0 \('R0'\): height = -3.0 is implausible"):
        read_scene_graph(bad_obb, embedding=False)
    next(n for n in graph["nodes"] if n["attributes"]["name"] == "R0")["attributes"]["metadata"]["height"] = 2.5
    bad_obb.write_text(json.dumps(graph))
    with pytest.raises(SceneGraphError, match=r"bad_obb.json: object node O0 \('Fridge'\): metadata.obb.radii "
                                              r"must be 3 numbers, got \[0.5, 'x', 0.5\]"):
        read_scene_graph(bad_obb, embedding=False)

@pytest.mark.parametrize("node, metadata, message", [
    ("R0", {"gt_labels": ["kitchen"], "height": True}, r"room node R0 \('R0'\): metadata 'height' must be a number, got True"),
    ("R0", {"gt_labels": ["kitchen"], "level_id": "2"}, r"room node R0 \('R0'\): metadata 'level_id' must be a whole number, got '2'"),
    ("R0", {"gt_labels": ["kitchen"], "region_code": 5}, r"metadata 'region_code' must be a string, got 5"),
    ("Fridge", {"room_id": 1.0}, r"object node O0 \('Fridge'\): metadata 'room_id' must be a whole number, got 1.0"),
    ("Fridge", {"category_index": "x"}, r"object node O0 \('Fridge'\): metadata 'category_index' must be a whole number"),
    ("Fridge", {"nyuClass": 3, "mpcat40": "appliances"}, r"metadata 'nyuClass' must be a string, got 3"),
])
def test_metadata_of_the_wrong_type_is_refused_naming_the_node_and_key(tmp_path, node, metadata, message):
    """Before, a room height of JSON true was read as 1 m, a level_id "2" as level 0 and a room_id
    1.0 as no room at all (membership from edges instead), silently; a category_index "x" was a
    ValueError from int()."""
    graph = json.loads(make_graph(tmp_path / "good.json", [KITCHEN, BEDROOM], OBJECTS, LABELS).read_text())
    next(n for n in graph["nodes"] if n["attributes"]["name"] == node)["attributes"]["metadata"] = metadata
    bad = tmp_path / "bad_metadata.json"
    bad.write_text(json.dumps(graph))
    with pytest.raises(SceneGraphError, match="bad_metadata.json: .*" + message):
        read_scene_graph(bad, embedding=False)
    metadata = {"gt_labels": ["kitchen"], "height": 2, "level_id": 0, "region_code": "k"} if node == "R0" else \
        {"room_id": 0, "category_index": 7, "nyuClass": "refridgerator", "mpcat40": "appliances"}
    next(n for n in graph["nodes"] if n["attributes"]["name"] == node)["attributes"]["metadata"] = metadata
    bad.write_text(json.dumps(graph))
    scene = read_scene_graph(bad, embedding=False)   # the same keys with the right types are read
    if node == "R0":
        assert (scene.rooms[0].height, scene.rooms[0].level_id, scene.rooms[0].region_code) == (2.0, 0, "k")
    else:
        assert (scene.objects[0].room_id, scene.objects[0].category_index, scene.objects[0].nyu_class) == \
            (0, 7, "refrigerator")   # Matterport's misspelling, mended as every reader mends it


def test_cli_export_and_info(small_dataset, tmp_path, capsys):
    scene_dir = sorted(small_dataset.iterdir())[0]
    out = tmp_path / "graph.json"
    assert main(["scene", "export-dsg", str(scene_dir), "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert main(["scene", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    source = load_scene(scene_dir)
    assert info["n_regions"] == len(source.rooms) and info["n_objects"] == len(source.objects)
    assert main(["scene", "export-dsg", str(scene_dir), "--out", str(tmp_path / "graph.txt")]) == 1
    assert "a scene graph file ends in one of" in capsys.readouterr().err


def test_bench_trains_on_room_lists_and_evaluates_on_graphs(tmp_path):
    train = tmp_path / "train.jsonl"
    rows = [{"room": "kitchen", "objects": ["refrigerator", "stove", "sink"]},
            {"room": "bedroom", "objects": ["bed", "night stand", "lamp"]}] * 5
    train.write_text("".join(json.dumps(r) + "\n" for r in rows))
    g1 = make_graph(tmp_path / "g1.json", [KITCHEN, BEDROOM], OBJECTS, LABELS)
    hallway = (2, "Corridor", None, (20, 0, 1), (4, 4, 2))                   # no objects: listed, not scored
    g2 = make_graph(tmp_path / "g2.json", [BEDROOM, hallway], [(0, "Double bed", 0, (10, 0, 0.5), 1)], {0: "Double bed"})
    out = tmp_path / "bench"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main(["bench", "--train-source", "rooms-jsonl", "--train", str(train), "--source", "dsg",
                     "--eval", f"{g1},{g2}", "--agents", "majority,logreg", "--out", str(out), "--quiet"])
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    logreg = results["agents"]["logreg"]
    assert logreg["n_rooms"] == 3 and logreg["accuracy"] == 1.0
    assert [(r["scene_id"], r["room_id"], r["labels"], r["answer"]) for r in logreg["rooms"]] == [
        ("g1", 0, ["kitchen"], "kitchen"), ("g1", 1, ["bedroom"], "bedroom"), ("g2", 1, ["bedroom"], "bedroom")]
    assert results["n_rooms_without_objects"] == 1
    assert results["rooms_without_objects"] == [{"scene_id": "g2", "room_id": 2, "labels": ["hallway"]}]
    names = results["object_names"]["eval"]
    assert {(m["name"], m["label"]) for m in names["mapped"]} == {("fridge", "refrigerator"), ("stove", "stove"),
                                                                  ("bed", "bed"), ("Double bed", "bed")}
    # a missing --eval for a scene-graph source is a one-line usage error
    assert main(["bench", "--source", "dsg", "--train-source", "rooms-jsonl", "--train", str(train),
                 "--out", str(tmp_path / "x"), "--quiet"]) == 1


def test_an_object_without_a_room_edge_goes_to_the_smallest_of_nested_room_boxes(tmp_path):
    """A closet's box inside a bedroom's: an object in both boxes belongs to the closet (the room
    that holds it most tightly), one in the bedroom's box only to the bedroom."""
    bedroom = (0, "R0", ["bedroom"], (0, 0, 1), (8, 8, 2))
    closet = (1, "R1", ["closet"], (2, 2, 1), (2, 2, 2))     # wholly inside the bedroom's box
    objects = [(0, "shelves", 0, (2.5, 2.5, 1), None), (1, "bed", 1, (-2, -2, 0.5), None)]
    path = make_graph(tmp_path / "g.json", [bedroom, closet], objects, {0: "shelves", 1: "bed"})
    with pytest.warns(UserWarning, match="2 object\\(s\\) have no room edge and were placed by room box"):
        scene = read_scene_graph(path, embedding=False)
    assert [o.room_id for o in scene.objects] == [1, 0]
