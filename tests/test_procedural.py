import collections

import numpy as np
import pytest

from roomenv import labels
from roomenv.scene import furniture
from roomenv.scene.house_file import write_house
from roomenv.scene.mp3d import load_mesh, load_scene, write_generated
from roomenv.scene.procedural import WALL, generate_house, room_statistics

STRUCTURAL = {"door", "window"}


@pytest.fixture(scope="module")
def houses():
    return [generate_house(seed) for seed in range(30)]


def test_same_seed_gives_identical_files(tmp_path):
    a = write_generated(generate_house(7), tmp_path / "a")
    b = write_generated(generate_house(7), tmp_path / "b")
    for suffix in (".house", "_semantic.ply", "_roomenv.json"):
        name = f"{a.name}{suffix}"
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    mesh_a, mesh_b = load_mesh(load_scene(a)), load_mesh(load_scene(b))
    for x, y in zip(mesh_a.merged(), mesh_b.merged()):
        np.testing.assert_array_equal(x, y)
    assert write_house(generate_house(8).scene) != (a / f"{a.name}.house").read_text()


def test_written_house_round_trips(tmp_path):
    house = generate_house(3)
    directory = write_generated(house, tmp_path)
    scene = load_scene(directory)
    assert write_house(scene) == write_house(house.scene)
    assert [(r.id, r.label, r.box) for r in scene.rooms] == [(r.id, r.label, r.box) for r in house.scene.rooms]
    assert [(o.id, o.room_id, o.nyu_class, o.mpcat40) for o in scene.objects] == \
        [(o.id, o.room_id, o.nyu_class, o.mpcat40) for o in house.scene.objects]
    assert scene.metadata["reassigned_objects"] == 0
    mesh = load_mesh(scene)
    ids = mesh.merged()[2]
    assert set(np.unique(ids)) == {o.id for o in scene.objects}   # every object has faces


def test_every_room_reaches_every_other_through_doors(houses):
    for house in houses:
        scene = house.scene
        graph = collections.defaultdict(set)
        for portal in scene.portals:
            graph[portal.room0].add(portal.room1)
            graph[portal.room1].add(portal.room0)
        seen, todo = {0}, [0]
        while todo:
            for nxt in graph[todo.pop()] - seen:
                seen.add(nxt)
                todo.append(nxt)
        assert seen == {r.id for r in scene.rooms}, scene.id
        for room in scene.rooms:
            assert "door" in scene.room_object_labels(room.id, "nyuClass")


def _footprint(obj):
    corners = obj.obb.corners()
    return corners[:, 0].min(), corners[:, 1].min(), corners[:, 0].max(), corners[:, 1].max()


def test_no_furniture_interpenetrates_furniture_or_walls(houses):
    for house in houses:
        scene = house.scene
        for room in scene.rooms:
            standing = []
            for obj in scene.objects_in(room.id):
                if obj.nyu_class is None or obj.nyu_class in STRUCTURAL:
                    continue
                x0, y0, x1, y1 = _footprint(obj)
                assert x0 >= room.box.lo[0] + WALL - 1e-3 and x1 <= room.box.hi[0] - WALL + 1e-3, obj
                assert y0 >= room.box.lo[1] + WALL - 1e-3 and y1 <= room.box.hi[1] - WALL + 1e-3, obj
                bottom = obj.obb.center[2] - obj.obb.radii[2] - room.floor_z
                if bottom < 0.01 and obj.obb.radii[1] > 0.05 and obj.nyu_class != "curtain":
                    standing.append(((x0, y0, x1, y1), obj))
            for i, (a, oa) in enumerate(standing):
                for b, ob in standing[i + 1:]:
                    overlap = (min(a[2], b[2]) - max(a[0], b[0])) * (min(a[3], b[3]) - max(a[1], b[1]))
                    separated = a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]
                    assert separated or overlap < 1e-6, (scene.id, oa.nyu_class, ob.nyu_class)


def test_every_room_keeps_standing_room(houses):
    """At least 0.3 m^2 (room to stand) of each room's floor (0.1 m cells, 0.1 m dilation) is covered by nothing."""
    for house in houses:
        scene = house.scene
        for room in scene.rooms:
            lo, hi = room.box.lo[:2] + WALL + 0.1, room.box.hi[:2] - WALL - 0.1
            xs, ys = np.meshgrid(np.arange(lo[0], hi[0], 0.1), np.arange(lo[1], hi[1], 0.1))
            free = np.ones(xs.shape, bool)
            for obj in scene.objects_in(room.id):
                if obj.nyu_class in (None, "window") or obj.obb.center[2] - obj.obb.radii[2] - room.floor_z > 1.5:
                    continue
                x0, y0, x1, y1 = _footprint(obj)
                free &= ~((xs >= x0 - 0.1) & (xs <= x1 + 0.1) & (ys >= y0 - 0.1) & (ys <= y1 + 0.1))
            assert free.sum() * 0.01 >= 0.3, (scene.id, room.label)


def test_room_statistics_match_matterport(houses):
    real = room_statistics()
    generated = collections.defaultdict(collections.Counter)
    n_rooms = collections.Counter()
    for house in houses:
        for room in house.scene.rooms:
            n_rooms[room.label] += 1
            generated[room.label].update(house.scene.room_object_labels(room.id, "nyuClass"))
    checked = 0
    for label, count in n_rooms.items():
        if count < 8 or real.get(label, {}).get("rooms", 0) < 20 or label == "hallway":
            continue
        real_top = list(real[label]["presence"])[:5]
        ours = [lab for lab, _ in generated[label].most_common(5)]
        assert len(set(real_top) & set(ours)) >= 3, (label, real_top, ours)
        checked += 1
    assert checked >= 3


def test_room_types_follow_matterport_frequencies(houses):
    counts = collections.Counter(r.label for h in houses for r in h.scene.rooms if r.label != "hallway")
    assert counts["bathroom"] + counts["bedroom"] >= 0.25 * sum(counts.values())
    assert all(label in labels.ROOM_LABELS for label in counts)


def test_attributions_name_creator_and_license(houses):
    used = houses[0].scene.metadata
    assert used["furniture"] == "sweethome3d-furniture"
    assert used["attributions"]
    allowed = set(furniture.COLLECTIONS)
    for line in used["attributions"]:
        assert " by " in line and any(c in line for c in allowed), line
        assert "Reallusion" not in line


def test_primitives_when_the_furniture_package_is_absent(tmp_path):
    with pytest.warns(UserWarning, match="apt-get install sweethome3d-furniture"):
        library = furniture.FurnitureLibrary(tmp_path / "nothing")
    house = generate_house(2, library=library)
    assert house.scene.metadata["furniture"] == "primitives"
    assert house.scene.metadata["attributions"] == []
    assert len(house.scene.objects) > 20


def test_catalogue_uses_only_free_collections():
    library = furniture.FurnitureLibrary()
    collections_used = {e.collection for entries in library.entries.values() for e in entries}
    assert collections_used <= set(furniture.COLLECTIONS)
    bed = library.mesh(library.candidates("bed")[0])
    w, d, h = library.candidates("bed")[0].size
    np.testing.assert_allclose(bed.extents, (w, d, h), rtol=1e-3)
    assert len(bed.faces) <= 3 * furniture.MAX_FACES
