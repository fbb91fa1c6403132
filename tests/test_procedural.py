import collections
import math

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


def test_decimation_keeps_each_vertex_s_texture_coordinates_with_its_surface():
    """A flat 41 x 41 grid whose texture coordinates are its x and y: decimated to a tenth, every
    kept vertex still lies on the plane and carries the coordinates of where it is, to within the
    grid's spacing (its coordinates are an original vertex's near it)."""
    n = 41
    y, x = np.mgrid[0:n, 0:n] / (n - 1)
    vertices = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
    index = np.arange(n * n).reshape(n, n)
    a, b, c, d = index[:-1, :-1].ravel(), index[:-1, 1:].ravel(), index[1:, 1:].ravel(), index[1:, :-1].ravel()
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    uv = vertices[:, :2].copy()
    kept, kept_faces, kept_uv = furniture._decimate(vertices, faces, len(faces) // 10, uv)
    assert len(kept_faces) <= len(faces) // 10 + 4 and len(kept) < len(vertices) // 5
    assert kept_uv.shape == (len(kept), 2)
    np.testing.assert_allclose(kept[:, 2], 0.0, atol=1e-6)
    assert np.abs(kept_uv - kept[:, :2]).max() <= 1.5 / (n - 1)
    # within the budget nothing changes but that a vertex no face uses is dropped
    loose = np.vstack([[5.0, 5.0, 5.0], vertices])
    same, same_faces, same_uv = furniture._decimate(loose, faces + 1, len(faces), np.vstack([[9, 9], uv]))
    np.testing.assert_array_equal(same, vertices)
    np.testing.assert_array_equal(same_faces, faces)
    np.testing.assert_array_equal(same_uv, uv)
    assert furniture._decimate(vertices, faces, 100)[2] is None


def test_a_catalogue_model_keeps_its_own_texture():
    """'Table with tablecloth' (BlendSwap CC-0) draws its cloth with a red-checked image: the model
    keeps it, downsized to TEXTURE_PIXELS, mapped by coordinates for each of its vertices, and the
    model, textured faces included, fills the catalogue's size."""
    library = furniture.FurnitureLibrary()
    entry = next(e for e in library.candidates("table") if e.name == "Table with tablecloth")
    model = library.model(entry)
    key = f"{entry.collection}/{entry.model.rsplit('/', 1)[0]}/red_checked.jpg"
    assert key in model.textured
    cloth = model.textured[key]
    image = cloth.visual.material.image
    assert max(image.size) <= furniture.TEXTURE_PIXELS and image.mode == "RGB"
    pixels = np.asarray(image, dtype=np.float64)
    assert pixels[..., 0].mean() > pixels[..., 2].mean() + 30 and pixels.std(axis=(0, 1)).max() > 30   # red checks
    assert len(cloth.visual.uv) == len(cloth.vertices)
    np.testing.assert_allclose(model.extents, entry.size, rtol=1e-3)
    assert furniture.texture_source(key) == {"texture": key, "package": "sweethome3d-furniture", "license": "CC0-1.0"}
    # one mesh with every face in colours, the cloth's in its image's mean colour
    merged = library.mesh(entry)
    assert len(merged.faces) == sum(len(m.faces) for m in model.meshes())


def test_every_model_s_faces_fill_its_catalogue_size_with_no_loose_vertices():
    """The faces of each plant and cabinet model (some lose vertices to decimation, some texture
    their parts) span the catalogue's width, depth and height, from z = 0 up; no vertex is left
    that no face uses."""
    library = furniture.FurnitureLibrary()
    for entry in library.candidates("plant") + library.candidates("cabinet"):
        meshes = library.model(entry).meshes()
        for mesh in meshes:
            assert len(np.unique(mesh.faces)) == len(mesh.vertices), entry.name
        used = np.concatenate([np.asarray(m.vertices)[np.asarray(m.faces).ravel()] for m in meshes])
        np.testing.assert_allclose(used.max(axis=0) - used.min(axis=0), entry.size, rtol=1e-3, err_msg=entry.name)
        assert abs(used[:, 2].min()) < 1e-6


def test_a_texture_s_transparent_pixels_take_its_opaque_pixels_mean_colour():
    from PIL import Image

    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[0] = (200, 100, 0, 255)     # the top row opaque orange
    rgba[1] = (0, 0, 0, 0)           # the bottom row transparent (black underneath)
    rgba[1, 1] = (100, 0, 200, 255)  # but for one opaque purple pixel
    opaque = np.asarray(furniture._opaque(Image.fromarray(rgba, "RGBA")))
    np.testing.assert_array_equal(opaque[0], [[200, 100, 0]] * 2)
    np.testing.assert_array_equal(opaque[1], [[167, 67, 67], [100, 0, 200]])
    plain = Image.new("RGB", (2, 2), (5, 6, 7))
    np.testing.assert_array_equal(np.asarray(furniture._opaque(plain)), np.asarray(plain))


# --- the layout rules, read from the generated scene's object boxes (not from the layout code) ---
SHELL = {"wall", "floor", "ceiling"}
TABLES = {"table", "desk", "coffee table", "pool table", "kitchen island", "counter"}


def _furnishings(scene, room):
    """(object, AABB lo, AABB hi) of the room's furniture and hung things: not its walls, floor,
    ceiling, doors or windows."""
    out = []
    for obj in scene.objects_in(room.id):
        if obj.nyu_class is None or obj.nyu_class in SHELL | STRUCTURAL or obj.raw_category in SHELL:
            continue
        box = obj.obb.aabb()
        out.append((obj, box.lo, box.hi))
    return out


def _front(obj):
    """The way a piece faces: away from its back (its model's +y, the box's second axis)."""
    return -np.asarray(obj.obb.axis1[:2], dtype=float)


def test_nothing_interpenetrates_anything_in_its_room(houses):
    """No two pieces share volume: not a mirror hung over a picture on the same wall, not a lamp
    through a chandelier, not a vase inside a mirror (set v4 had all three)."""
    for house in houses:
        scene = house.scene
        for room in scene.rooms:
            items = _furnishings(scene, room)
            for i, (a, alo, ahi) in enumerate(items):
                for b, blo, bhi in items[i + 1:]:
                    depth = np.minimum(ahi, bhi) - np.maximum(alo, blo)
                    assert not (depth > 2e-3).all(), (scene.id, room.id, a.nyu_class, a.id, b.nyu_class, b.id)


def test_beds_stand_with_their_head_against_a_wall(houses):
    beds = 0
    for house in houses:
        scene = house.scene
        for room in scene.rooms:
            for obj, lo, hi in _furnishings(scene, room):
                if obj.nyu_class != "bed":
                    continue
                back = -_front(obj)
                head = obj.obb.center[:2] + back * obj.obb.radii[1]   # the middle of its head end
                axis = int(np.argmax(np.abs(back)))
                wall = room.box.hi[axis] if back[axis] > 0 else room.box.lo[axis]
                assert abs(wall - head[axis]) < WALL + 0.05, (scene.id, room.label, head, wall)
                beds += 1
    assert beds >= 20


def test_chairs_at_a_table_face_it(houses):
    """A chair standing at a table's edge (within 0.15 m of it, alongside it) faces the table."""
    at_table = facing = 0
    for house in houses:
        scene = house.scene
        for room in scene.rooms:
            items = _furnishings(scene, room)
            tables = [(t, lo, hi) for t, lo, hi in items if t.nyu_class in TABLES]
            for chair, clo, chi in items:
                if chair.nyu_class != "chair":
                    continue
                for table, tlo, thi in tables:
                    gap = np.maximum(tlo[:2] - chi[:2], clo[:2] - thi[:2])   # > 0: apart along that axis
                    if gap.max() < 0.15 and gap.min() < 0:
                        at_table += 1
                        facing += _front(chair) @ (table.obb.center[:2] - chair.obb.center[:2]) > 0
                        break
    assert at_table >= 100
    assert facing >= 0.9 * at_table, (facing, at_table)


def test_the_floor_before_every_door_is_kept_free(houses):
    """Nothing stands on the floor within 0.9 m (a door leaf's swing) before any door, across its width."""
    for house in houses:
        scene = house.scene
        for room in scene.rooms:
            items = _furnishings(scene, room)
            for door in scene.objects_in(room.id):
                if door.nyu_class != "door":
                    continue
                box = door.obb.aabb()
                thin = int(np.argmin(box.hi[:2] - box.lo[:2]))
                inward = 1.0 if box.lo[thin] - room.box.lo[thin] < room.box.hi[thin] - box.hi[thin] else -1.0
                zone_lo, zone_hi = box.lo[:2].copy(), box.hi[:2].copy()
                if inward > 0:
                    zone_hi[thin] = room.box.lo[thin] + 0.9
                else:
                    zone_lo[thin] = room.box.hi[thin] - 0.9
                for obj, lo, hi in items:
                    if lo[2] - room.floor_z > 0.05 or obj.nyu_class in ("curtain", "rug", "mat"):
                        continue
                    apart = (hi[:2] <= zone_lo + 1e-3) | (lo[:2] >= zone_hi - 1e-3)
                    assert apart.any(), (scene.id, room.label, obj.nyu_class)


def test_curtains_hang_beside_a_window_of_their_room(houses):
    curtains = 0
    for house in houses:
        scene = house.scene
        for room in scene.rooms:
            windows = [w.obb.aabb() for w in scene.objects_in(room.id) if w.nyu_class == "window"]
            for obj, lo, hi in _furnishings(scene, room):
                if obj.nyu_class != "curtain":
                    continue
                curtains += 1
                gaps = [np.maximum(w.lo[:2] - hi[:2], lo[:2] - w.hi[:2]).max() for w in windows]
                assert gaps and min(gaps) < 0.1, (scene.id, room.label)
    assert curtains >= 20


def _picture(center, yaw, size=(0.5, 0.05, 0.6), z=1.2):
    from roomenv.scene.floor_plan import Placement

    return Placement("picture", 0, center, size, yaw, z)


def _room_occupancy():
    from roomenv.scene.floor_plan import PlanRoom, RoomOccupancy

    room = PlanRoom(0, "living room", (0.0, 0.0, 4.0, 3.0), 0, 0.0, 2.6)
    return RoomOccupancy(room, (0.08, 0.08, 3.92, 2.92))


def test_a_piece_hung_in_a_corner_is_on_the_wall_behind_it():
    """Set v4's bug: a picture on the west wall (x = 0, facing +x: yaw pi/2) near the south corner
    was recorded against the south wall, so a mirror beside it on the west wall, overlapping it, was
    accepted. Hung on the same wall, the second is refused; a third clear of it is taken."""
    occupancy = _room_occupancy()
    assert occupancy.accept(_picture((0.105, 0.35), math.pi / 2), "mounted")       # y 0.10-0.60
    assert not occupancy.accept(_picture((0.105, 0.75), math.pi / 2, z=1.0), "mounted")   # y 0.50-1.00
    assert occupancy.accept(_picture((0.105, 1.5), math.pi / 2), "mounted")
    # facing along the wall it touches (its back to open floor) it hangs on nothing
    assert not _room_occupancy().accept(_picture((0.5, 0.105), math.pi / 2, size=(0.05, 0.5, 0.6)), "mounted")


def test_furniture_never_walls_off_a_pocket_of_standing_room(houses):
    """The floor 0.25 m (the agent's radius) clear of the walls and of everything standing or hung
    lower than 1.5 m is one region (8-connected 0.1 m cells) in every room: every pose can be walked
    to from every other."""
    from scipy import ndimage

    for house in houses:
        scene = house.scene
        for room in scene.rooms:
            lo, hi = room.box.lo[:2] + WALL + 0.02 + 0.25, room.box.hi[:2] - WALL - 0.02 - 0.25
            xs, ys = np.meshgrid(np.arange(lo[0], hi[0], 0.1) + 0.05, np.arange(lo[1], hi[1], 0.1) + 0.05)
            free = np.ones(xs.shape, bool)
            for obj in scene.objects_in(room.id):
                box = obj.obb.aabb()
                if obj.nyu_class in (None, "door", "window") or obj.raw_category in SHELL \
                        or box.lo[2] - room.floor_z >= 1.5:
                    continue
                free &= ~((xs > box.lo[0] - 0.25) & (xs < box.hi[0] + 0.25)
                          & (ys > box.lo[1] - 0.25) & (ys < box.hi[1] + 0.25))
            assert ndimage.label(free, structure=np.ones((3, 3)))[1] <= 1, (scene.id, room.label)
