"""The light bake (roomenv/scene/light_bake.py) is deterministic and physically sane, on tiny
hand-built scenes whose answers are known: shadow under a table, a darker room with its lamp
off, no light through a closed box, the inverse-square fall-off."""

import warnings

import numpy as np
import pytest
import trimesh

from roomenv.scene.light_bake import Light, bake_light, open_sides, read_light, write_light

pytest.importorskip("embreex")


def _mesh(*parts: trimesh.Trimesh, cell: float = 0.25):
    """Unshared corners (as generated houses are written), faces split to ``cell``."""
    vertices, faces, offset = [], [], 0
    for part in parts:
        v, f = trimesh.remesh.subdivide_to_size(part.vertices, part.faces, cell)
        corners = v[f].reshape(-1, 3)
        vertices.append(corners)
        faces.append(np.arange(len(corners)).reshape(-1, 3) + offset)
        offset += len(corners)
    vertices = np.concatenate(vertices)
    return vertices, np.concatenate(faces), np.full((len(vertices), 3), 0.5)


def _box(lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    box = trimesh.creation.box(extents=hi - lo)
    box.apply_translation((lo + hi) / 2)
    return box


def _near(vertices, point):
    """The index of the vertex nearest ``point``."""
    return int(np.argmin(np.linalg.norm(vertices - np.asarray(point), axis=1)))


LAMP = Light((0.0, 0.0, 2.5), (1.0, 1.0, 1.0), 2.0, 0.05)


def test_the_floor_under_a_table_is_darker_than_the_open_floor_beside_it():
    floor = _box([-3, -3, -0.02], [3, 3, 0.0])
    top = _box([-0.5, -0.5, 0.72], [0.5, 0.5, 0.75])
    vertices, faces, albedo = _mesh(floor, top)
    light = bake_light(vertices, faces, albedo, [LAMP], seed=0).sum(axis=1)
    under = light[_near(vertices, (0.0, 0.0, 0.0))]
    beside = light[_near(vertices, (1.2, 0.0, 0.0))]
    assert beside > 0.2 and under < 0.35 * beside
    # the table top itself, nearer the lamp, is brighter than the floor beside
    assert light[_near(vertices, (0.0, 0.0, 0.75))] > beside


def test_light_falls_off_with_the_square_of_the_distance():
    floor = _box([-6, -1, -0.02], [6, 1, 0.0])
    vertices, faces, albedo = _mesh(floor)
    lamp = Light((0.0, 0.0, 1.0), (1.0, 1.0, 1.0), 1.0, 0.0)
    light = bake_light(vertices, faces, albedo, [lamp], seed=0, bounce_rays=1)[:, 0]
    # a point light (radius 0): more shadow points on it give the same light
    np.testing.assert_allclose(bake_light(vertices, faces, albedo, [lamp], seed=0, bounce_rays=1, shadow_rays=8)[:, 0],
                               light, rtol=1e-5)
    for x in (1.0, 2.0, 3.0):
        index = _near(vertices, (x, 0.0, 0.0))
        offset = np.array([0.0, 0.0, 1.0]) - vertices[index]
        d2 = float(offset @ offset)
        expected = (offset[2] / np.sqrt(d2)) / d2   # cos at the floor / distance squared
        assert light[index] == pytest.approx(expected, rel=0.02)


def test_a_room_with_its_lamp_off_is_darker():
    room = _box([-2, -2, 0], [2, 2, 2.6])
    room.invert()   # seen from inside
    vertices, faces, albedo = _mesh(room, cell=0.4)
    lamp = Light((1.0, 1.0, 1.0), (1.0, 0.8, 0.6), 0.7, 0.05)
    both = bake_light(vertices, faces, albedo, [LAMP, lamp], seed=0)
    one = bake_light(vertices, faces, albedo, [LAMP], seed=0)
    assert one.mean() < 0.9 * both.mean()
    near_lamp = np.linalg.norm(vertices - [1.0, 1.0, 1.0], axis=1) < 1.2   # the corner by the lamp
    assert one[near_lamp].mean() < 0.7 * both[near_lamp].mean()


def test_no_light_leaks_into_a_sealed_box():
    """A box with 0.1 m thick walls (an outer and an inner surface, the inner one wound facing into
    the wall, as a careless model is) and a lamp outside: black inside, its outside lit."""
    outer = _box([-1, -1, 0], [1, 1, 2])
    inner = _box([-0.9, -0.9, 0.1], [0.9, 0.9, 1.9])
    piece = _box([-0.3, -0.3, 0.5], [0.3, 0.3, 1.1])   # a piece inside the sealed box
    vertices, faces, albedo = _mesh(outer, inner, piece)
    outside = Light((3.0, 0.0, 1.0), (1.0, 1.0, 1.0), 5.0, 0.2)
    light = bake_light(vertices, faces, albedo, [outside], seed=0).sum(axis=1)
    n_outer = len(_mesh(outer)[0])
    assert (light[n_outer:] == 0).all()   # black inside
    facing = vertices[:n_outer, 0] > 0.99
    assert light[:n_outer][facing].min() > 0.1   # while the box's side facing the lamp is lit


def test_a_floor_with_open_sky_below_is_lit_from_its_room_side():
    """An imported home's floor is one surface with nothing below it: rays down leave the scene,
    rays up meet the walls and the ceiling. It is lit from above, corners too (away from the walls,
    which it touches)."""
    floor = trimesh.Trimesh([[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]], [[0, 1, 2], [0, 2, 3]])   # faces +z
    walls = [_box([-2.1, -2.1, 0], [-2.0, 2.1, 2.5]), _box([2.0, -2.1, 0], [2.1, 2.1, 2.5]),
             _box([-2.0, -2.1, 0], [2.0, -2.0, 2.5]), _box([-2.0, 2.0, 0], [2.0, 2.1, 2.5]),
             _box([-2.0, -2.0, 2.5], [2.0, 2.0, 2.6])]
    vertices, faces, albedo = _mesh(floor, *walls)
    n_floor = len(_mesh(floor)[0])
    light = bake_light(vertices, faces, albedo, [Light((0.0, 0.0, 2.2), (1, 1, 1), 2.0, 0.1)], seed=0).sum(axis=1)
    away = np.abs(vertices[:n_floor, :2]).max(axis=1) < 1.95
    assert light[:n_floor][away].min() > 0.05
    assert light[_near(vertices[:n_floor], (0, 0, 0))] > light[_near(vertices[:n_floor], (1.9, 1.9, 0))]


def test_a_surface_modelled_twice_is_lit_the_same_on_both_copies():
    """Some furniture models carry a surface twice, millimetres apart and wound oppositely (a bed's
    top: the box's own face up, and a copy 3 mm above it facing down). Both copies are drawn, so
    both must take the outer side's light; judging each side at its twin gave the box's own top the
    bed's inside (black), which z-fought with the lit copy."""
    bed = _box([-0.5, -1.0, 0.0], [0.5, 1.0, 0.5])
    twin = trimesh.Trimesh([[-0.5, -1.0, 0.503], [0.5, -1.0, 0.503], [0.5, 1.0, 0.503], [-0.5, 1.0, 0.503]],
                           [[0, 2, 1], [0, 3, 2]])   # faces -z
    assert twin.face_normals[0][2] < -0.99
    vertices, faces, albedo = _mesh(bed, twin)
    alone = _mesh(bed)[0]
    light = bake_light(vertices, faces, albedo, [LAMP], seed=0).sum(axis=1)
    reference = bake_light(*_mesh(bed), [LAMP], seed=0).sum(axis=1)
    top = np.flatnonzero(alone[:, 2] > 0.499)
    inner = np.abs(alone[top, :2]).max(axis=1) < 0.45   # away from the twin's open edges
    assert reference[top][inner].min() > 0.3
    np.testing.assert_allclose(light[top][inner], reference[top][inner], rtol=0.15)
    copy = light[len(alone):]
    copy_inner = np.abs(vertices[len(alone):, :2]).max(axis=1) < 0.45
    np.testing.assert_allclose(copy[copy_inner], reference[top][inner].mean(), rtol=0.2)


def test_open_sides_are_the_sides_the_bake_lights():
    """A small box wound inside out (a careless model: its normals point in, and rays from its
    inside stop within CLOSED) hung in the open is lit on its outside, and open_sides says so,
    for the path tracers of benchmarks/bench_baker.py; a floor with open sky below keeps its room
    side."""
    box = _box([-0.1, -0.1, 0.4], [0.1, 0.1, 0.6])
    box.invert()
    floor = trimesh.Trimesh([[-3, -3, -0.01], [3, -3, -0.01], [3, 3, -0.01], [-3, 3, -0.01]], [[0, 1, 2], [0, 2, 3]])
    vertices, faces, albedo = _mesh(box, floor)
    n_box = len(_mesh(box)[0])
    sides = open_sides(vertices, faces, seed=3)
    np.testing.assert_allclose(np.linalg.norm(sides, axis=1), 1.0, atol=1e-9)
    outward = vertices[:n_box] - [0.0, 0.0, 0.5]
    assert (np.einsum("ij,ij->i", sides[:n_box], outward) > 0).all()
    assert (sides[n_box:, 2] > 0.99).all()
    # the bake lights those sides: the box's outside facing the lamp is lit
    light = bake_light(vertices, faces, albedo, [Light((2.0, 0.0, 0.5), (1, 1, 1), 2.0, 0.05)], seed=3).sum(axis=1)
    assert light[:n_box][sides[:n_box, 0] > 0.99].min() > 0.3


def test_the_bake_is_deterministic_and_its_file_checked(tmp_path):
    vertices, faces, albedo = _mesh(_box([-2, -2, -0.02], [2, 2, 0]), _box([-0.4, -0.4, 0.7], [0.4, 0.4, 0.75]))
    first = bake_light(vertices, faces, albedo, [LAMP], seed=3)
    write_light(tmp_path / "a_light.npy", first)
    write_light(tmp_path / "b_light.npy", bake_light(vertices, faces, albedo, [LAMP], seed=3))
    assert (tmp_path / "a_light.npy").read_bytes() == (tmp_path / "b_light.npy").read_bytes()
    assert read_light(tmp_path / "a_light.npy", len(vertices)).shape == (len(vertices), 3)
    assert read_light(tmp_path / "absent.npy", len(vertices)) is None
    with pytest.warns(UserWarning, match=r"a_light.npy: baked light of shape .* does not fit the mesh's 5 vertices"):
        assert read_light(tmp_path / "a_light.npy", 5) is None


def test_a_generated_house_is_baked_and_renders_lit_with_exact_ids(tmp_path, monkeypatch):
    from roomenv.scene.mp3d import load_mesh, load_scene, write_generated
    from roomenv.scene.procedural import generate_house
    from roomenv.sim.camera import Camera
    from roomenv.sim.raycast import RayCaster
    from roomenv.sim.renderer import Renderer

    monkeypatch.setenv("ROOMENV_BAKE_LIGHT", "1")   # (scripts/test.sh turns it off for the other tests' houses)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        house = generate_house(5)
    directory = write_generated(house, tmp_path)
    monkeypatch.setenv("ROOMENV_BAKE_LIGHT", "0")
    assert generate_house(5).lights is None   # off: the house is drawn unlit
    assert (directory / f"{house.scene.id}_light.npy").is_file()
    scene = load_scene(directory)
    mesh = load_mesh(scene)
    assert all(part.light is not None for part in mesh.parts)
    room = scene.labelled_rooms()[0]
    camera = Camera(tuple(room.box.center[:2]) + (room.box.lo[2] + 1.5,), 0.5, 0.0, 90.0, 64, 64)
    renderer = Renderer(mesh, 64, 64, cull_textured=True)
    lit = renderer.render(camera)
    for part in mesh.parts:
        part.light = None
    unlit_renderer = Renderer(mesh, 64, 64, cull_textured=True)
    unlit = unlit_renderer.render(camera)
    renderer.close(), unlit_renderer.close()
    assert not np.array_equal(lit["rgb"], unlit["rgb"])   # the bake is what it draws
    assert np.array_equal(lit["semantic"], unlit["semantic"]) and np.array_equal(lit["depth"], unlit["depth"])
    reference = RayCaster(mesh).render(camera)
    assert np.mean(lit["semantic"] == reference["semantic"]) > 0.98


def test_long_triangles_are_split_with_their_texture_coordinates_colours_and_ids():
    """A 2 x 1 m quad of two triangles (ids 7 and 9) whose texture coordinate is (x / 2, y) and whose
    red channel is 100 x + 20: split to 0.4 m, every edge is at most 0.4 m, every new vertex keeps
    the same linear maps, the area is kept and each small face has the id of the triangle it came from."""
    from roomenv.scene.light_bake import split_long_triangles

    vertices = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]], float)
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    quad = trimesh.Trimesh(vertices, faces, process=False)
    quad.visual = trimesh.visual.TextureVisuals(uv=vertices[:, :2] / [2, 1])
    split, ids = split_long_triangles(quad, np.array([7, 9]), 0.4)
    corners = split.vertices[split.faces]
    assert np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max() <= 0.4
    np.testing.assert_allclose(split.visual.uv, split.vertices[:, :2] / [2, 1], atol=1e-12)
    assert split.area == pytest.approx(2.0)
    centroid = corners.mean(axis=1)
    np.testing.assert_array_equal(ids, np.where(centroid[:, 1] < centroid[:, 0] / 2, 7, 9))   # below the diagonal: 7

    coloured = trimesh.Trimesh(vertices, faces, process=False)
    red = 100 * vertices[:, 0] + 20
    coloured.visual = trimesh.visual.ColorVisuals(coloured, vertex_colors=np.column_stack(
        [red, np.full(4, 50), np.full(4, 60), np.full(4, 255)]).astype(np.uint8))
    split, ids = split_long_triangles(coloured, np.array([7, 9]), 0.4)
    colours = np.asarray(split.visual.vertex_colors, float)
    np.testing.assert_allclose(colours[:, 0], 100 * split.vertices[:, 0] + 20, atol=0.5)
    assert (colours[:, 1:] == [50, 60, 255]).all()


def test_a_huge_floor_is_split_only_to_the_triangle_budget(monkeypatch):
    from roomenv.scene import light_bake

    monkeypatch.setattr(light_bake, "MAX_SPLIT_TRIANGLES", 1000)
    floor = trimesh.Trimesh([[0, 0, 0], [5000, 0, 0], [5000, 5000, 0], [0, 5000, 0]], [[0, 1, 2], [0, 2, 3]],
                            process=False)
    floor.visual = trimesh.visual.TextureVisuals(uv=np.zeros((4, 2)))
    with pytest.warns(UserWarning, match=r"a mesh of 512 triangles would pass 1,000 split to 0.4 m edges"):
        split, ids = light_bake.split_long_triangles(floor, np.array([1, 2]))
    assert len(split.faces) == len(ids) == 512 and split.area == pytest.approx(5000.0 ** 2)
