import math

import numpy as np
import pytest
from scipy import ndimage

from roomenv.scene.mp3d import load_mesh, load_scene
from roomenv.sim.camera import Camera
from roomenv.sim.freespace import agent_disk, compute_free_space, sample_camera_poses
from roomenv.sim.raycast import RayCaster
from roomenv.sim.simulator import Simulator

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def scene(small_dataset):
    return load_scene(small_dataset / "procedural_000003")


@pytest.fixture(scope="module")
def simulator(scene):
    sim = Simulator(scene, 128, 128)
    yield sim
    sim.close()
    sim.close()


def test_renderer_agrees_with_raycaster(scene, simulator):
    agreements, depth_errors = [], []
    for room in scene.rooms:
        for pose in simulator.sample_poses(room.id, np.random.default_rng(room.id), 3):
            camera = simulator.camera(pose)
            raster = simulator.renderer.render(camera)
            rays = simulator.raycaster.render(camera)
            agreements.append((raster["semantic"] == rays["semantic"]).mean())
            both = (raster["semantic"] >= 0) & (rays["semantic"] >= 0) & (raster["semantic"] == rays["semantic"])
            depth_errors.append(np.mean(np.abs(raster["depth"] - rays["depth"])[both] <= 0.01))
            assert raster["rgb"].shape == (128, 128, 3) and raster["rgb"].dtype == np.uint8
            assert raster["depth"].dtype == np.float32 and raster["semantic"].dtype == np.int32
    assert np.mean(agreements) >= 0.99 and min(agreements) >= 0.9
    assert min(depth_errors) >= 0.99   # within 1 cm on 99% of pixels both hit (edges differ)


def test_occlusion_culling_changes_no_pixel(scene, simulator):
    renderer = simulator.renderer
    drawn = {True: [], False: []}
    try:
        for room in scene.rooms:
            for pose in simulator.sample_poses(room.id, np.random.default_rng(room.id), 3):
                camera = simulator.camera(pose)
                images = {}
                for culling in (False, True):
                    renderer.occlusion_culling = culling
                    images[culling] = renderer.render(camera)
                    drawn[culling].append(renderer.last_drawn)
                for key in ("rgb", "depth", "semantic"):
                    np.testing.assert_array_equal(images[True][key], images[False][key])
    finally:
        renderer.occlusion_culling = True
    # furniture behind walls is skipped: well under the frustum-culled triangle count
    assert np.mean(drawn[True]) < 0.8 * np.mean(drawn[False])


def test_walls_of_rooms_behind_walls_are_culled_too(scene, simulator, monkeypatch):
    """The textured architecture is occlusion-culled like furniture: chunks are drawn nearest first,
    ring by ring, and a far wall hidden behind the room's own walls is skipped."""
    from roomenv.sim import renderer as renderer_module

    renderer = simulator.renderer
    drawn_chunks = []
    draw = renderer_module.Renderer._draw
    monkeypatch.setattr(renderer_module.Renderer, "_draw",
                        lambda self, chunks: drawn_chunks.append(chunks.copy()) or draw(self, chunks))
    textured_drawn, textured_in_view = 0, 0
    for room in scene.rooms:
        for pose in simulator.sample_poses(room.id, np.random.default_rng(room.id), 3):
            camera = simulator.camera(pose)
            drawn_chunks.clear()
            renderer.render(camera)
            drawn = np.any(drawn_chunks, axis=0)
            in_view = renderer_module._in_frustum(renderer.chunk_corners @ (
                camera.projection_matrix() @ camera.view_matrix()).T)
            textured_drawn += int(np.count_nonzero(drawn & renderer.chunk_textured))
            textured_in_view += int(np.count_nonzero(in_view & renderer.chunk_textured))
    assert textured_drawn < 0.8 * textured_in_view


def test_occlusion_test_hides_only_boxes_wholly_behind_the_depth():
    from roomenv.sim.renderer import _CORNER_SIGNS, _behind

    camera = Camera((0.0, 0.0, 1.5), yaw=0.0, width=64, height=64)   # looks along +x
    mvp = camera.projection_matrix() @ camera.view_matrix()

    def clip(lo, hi):
        corners = np.where(_CORNER_SIGNS == 1, np.array(hi, float), np.array(lo, float))
        return (np.c_[corners, np.ones(8)] @ mvp.T)[None]

    wall = np.full((64, 64), 2.0, dtype=np.float32)          # a wall 2 m ahead fills the view
    far_box, near_box = clip((4, -0.5, 1), (5, 0.5, 2)), clip((1, -0.5, 1), (1.5, 0.5, 2))
    straddling = clip((-1, -0.5, 1), (5, 0.5, 2))            # reaches behind the camera
    across_wall = clip((1.9, -0.5, 1), (5, 0.5, 2))          # starts in front of the wall
    assert _behind(far_box, wall).tolist() == [True]
    assert _behind(near_box, wall).tolist() == [False]
    assert _behind(straddling, wall).tolist() == [False]
    assert _behind(across_wall, wall).tolist() == [False]
    doorway = wall.copy()
    doorway[30:34, 31:33] = 0.0                               # nothing drawn there: a hole
    assert _behind(far_box, doorway).tolist() == [False]
    off_centre = wall.copy()
    off_centre[:, :4] = 0.0                                   # a hole the far box does not cover
    assert _behind(far_box, off_centre).tolist() == [True]


def test_range_max_matches_brute_force():
    from roomenv.sim.renderer import _range_max, _range_max_table

    rng = np.random.default_rng(0)
    values = rng.random((13, 22)).astype(np.float32)
    table = _range_max_table(values)
    y0, x0 = rng.integers(0, 13, 200), rng.integers(0, 22, 200)
    y1, x1 = np.maximum(y0, rng.integers(0, 13, 200)), np.maximum(x0, rng.integers(0, 22, 200))
    expected = [values[a:b + 1, c:d + 1].max() for a, b, c, d in zip(y0, y1, x0, x1)]
    np.testing.assert_array_equal(_range_max(table, y0, y1, x0, x1), expected)


def test_depth_is_linear_distance_along_the_optical_axis(scene, simulator):
    room = scene.rooms[1]
    pose = simulator.sample_poses(room.id, np.random.default_rng(0), 1)[0]
    camera = Camera(pose.position, yaw=0.0, width=128, height=128)
    depth = simulator.renderer.render(camera)["depth"]
    centre = depth[63:65, 63:65].mean()
    hits, distance = simulator.raycaster.cast(np.array([pose.position]), np.array([[1.0, 0, 0]]))
    assert centre == pytest.approx(distance[0], abs=0.05)


def test_free_space_protocol(scene, simulator):
    raycaster = RayCaster(load_mesh(scene))
    for room in scene.rooms:
        grid = compute_free_space(raycaster, room, objects=scene.objects_in(room.id))
        rows = int(math.ceil(room.box.size[1] / 0.1 - 1e-6))
        cols = int(math.ceil(room.box.size[0] / 0.1 - 1e-6))
        assert grid.shape == (rows, cols) and grid.cell == 0.1
        assert grid.free.any(), room.label
        # free cells: floor, not occupied, and no occupied neighbour (3x3 dilation)
        r, c = np.nonzero(grid.free)
        padded = np.pad(grid.occupied | ~grid.floor, 1, constant_values=False)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                assert not padded[r + 1 + dr, c + 1 + dc].any()
        poses = sample_camera_poses(grid, np.random.default_rng(0), 100, camera_height=1.5)
        assert len(poses) == min(100, int(grid.free.sum()))
        cells = {grid.cell_of(p.x, p.y) for p in poses}
        assert len(cells) == len(poses)                       # without replacement
        assert all(grid.free[cell] for cell in cells)
        assert all(room.box.contains([p.x, p.y, room.floor_z]) for p in poses)
        assert all(p.z == pytest.approx(room.floor_z + 1.5) for p in poses)
        assert all(0 <= p.yaw < 2 * math.pi for p in poses)
    yaws = [p.yaw for p in sample_camera_poses(grid, np.random.default_rng(1), 100)]
    assert np.std(yaws) > 1.0   # spread over the circle


def test_free_space_marks_furniture_occupied(scene, simulator):
    for room in scene.rooms:
        grid = simulator.free_space(room.id)
        for obj in scene.objects_in(room.id):
            bottom = obj.obb.center[2] - obj.obb.radii[2] - room.floor_z
            top = obj.obb.center[2] + obj.obb.radii[2] - room.floor_z
            if obj.nyu_class in ("bed", "sofa", "table", "refrigerator") and bottom < 0.05 and top > 0.3:
                cell = grid.cell_of(*obj.position[:2])
                assert cell is not None and not grid.free[cell], obj.nyu_class


def test_pose_sampling_is_seeded(simulator, scene):
    a = simulator.sample_poses(scene.rooms[2].id, np.random.default_rng(9), 10)
    b = simulator.sample_poses(scene.rooms[2].id, np.random.default_rng(9), 10)
    c = simulator.sample_poses(scene.rooms[2].id, np.random.default_rng(10), 10)
    assert a == b and a != c


def test_egl_failure_names_the_debian_packages(monkeypatch):
    import moderngl

    from roomenv.sim import renderer

    def broken(**kwargs):
        raise RuntimeError("eglGetDisplay failed")

    monkeypatch.setattr(moderngl, "create_context", broken)
    with pytest.raises(renderer.RendererError, match="apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1"):
        renderer.create_egl_context()


def test_camera_validates_its_parameters():
    with pytest.raises(ValueError, match="resolution"):
        Camera((0, 0, 0), width=0)
    with pytest.raises(ValueError, match="hfov_deg"):
        Camera((0, 0, 0), hfov_deg=200)
    with pytest.raises(ValueError, match="unknown render backend"):
        Simulator.__init__(object.__new__(Simulator), "x", backend="vulkan")


@pytest.mark.parametrize("seed", [3, 12, 21, 36])
def test_free_paths_join_the_doors_of_every_room(seed):
    """In each room, the free cells in front of its doors lie in one connected free region."""
    from roomenv.scene.builtin import ensure_house

    scene = load_scene(ensure_house(seed))
    simulator = Simulator(scene, 32, 32, backend="raycast")
    for room in scene.rooms:
        grid = simulator.free_space(room.id)
        regions, _ = ndimage.label(grid.free)
        reached = set()
        for portal in scene.portals:
            if room.id not in (portal.room0, portal.room1) or portal.label != "door":
                continue
            # free cells within 0.6 m of the doorway's centre, inside this room
            cx, cy = portal.box.center[:2]
            rows, cols = np.nonzero(grid.free)
            centres = grid.cell_center(rows, cols)
            near = np.hypot(centres[:, 0] - cx, centres[:, 1] - cy) <= 0.6
            assert near.any(), (room.label, "no free cell in front of a door")
            reached.add(frozenset(regions[rows[near], cols[near]].tolist()))
        if len(reached) > 1:
            common = frozenset.intersection(*reached)
            assert common, (room.label, "doors not joined by free space")


def test_renderer_refuses_a_non_positive_chunk_size():
    from roomenv.scene.mesh import SceneMesh
    from roomenv.sim.renderer import Renderer

    with pytest.raises(ValueError, match="chunk_size must be positive \\(metres\\), got 0"):
        Renderer(SceneMesh([]), chunk_size=0)


def _box(lo, hi):
    """The 12 triangles of an axis-aligned box, faces pointing out."""
    import trimesh

    box = trimesh.creation.box(extents=np.subtract(hi, lo))
    box.apply_translation(np.add(lo, hi) / 2)
    return np.asarray(box.vertices, np.float32), np.asarray(box.faces, np.int32)


def _hand_built_room(extra=()):
    """A 4 x 4 m floor with a table-like block 0.5-1.0 m above it over x, y in [1.0, 1.5], a shelf at
    1.8-1.9 m (above the band) and a 1 cm rug (below it); ``extra``: more (lo, hi) boxes."""
    from roomenv.scene.mesh import MeshPart, SceneMesh
    from roomenv.scene.model import Box, Room

    pieces = [_box([0, 0, -0.1], [4, 4, 0]), _box([1.0, 1.0, 0.5], [1.5, 1.5, 1.0]),
              _box([2.5, 2.5, 1.8], [3.0, 3.0, 1.9]), _box([3.0, 0.5, 0.0], [3.5, 1.0, 0.01]),
              *(_box(lo, hi) for lo, hi in extra)]
    vertices, faces, offset = [], [], 0
    for v, f in pieces:
        vertices.append(v)
        faces.append(f + offset)
        offset += len(v)
    faces = np.concatenate(faces)
    mesh = SceneMesh([MeshPart(np.concatenate(vertices), faces, np.full(len(faces), -1, np.int32))])
    room = Room(0, 0, "l", "living room", Box([0, 0, 0], [4, 4, 2.5]), np.array([2, 2, 1.25]), 2.5)
    return RayCaster(mesh), room


def test_free_space_of_a_hand_built_room():
    raycaster, room = _hand_built_room()
    grid = compute_free_space(raycaster, room)
    expected_occupied = np.zeros((40, 40), bool)
    expected_occupied[10:15, 10:15] = True          # only the block: not the shelf, not the rug
    assert grid.shape == (40, 40)
    np.testing.assert_array_equal(grid.floor, ~expected_occupied)   # seen from above: the block's top
    np.testing.assert_array_equal(grid.occupied, expected_occupied)
    expected_free = np.ones((40, 40), bool)
    # the block (cells 10..14) grown by the agent's 0.25 m: every cell whose centre is within 0.25 m
    # (2.5 cells) of a block cell's centre, so two cells out along the sides, the corners cut
    expected_free[8:17, 8:17] = False
    for row, col in ((8, 8), (8, 16), (16, 8), (16, 16)):   # 2 cells out both ways: 0.28 m away
        expected_free[row, col] = True
    np.testing.assert_array_equal(grid.free, expected_free)


def test_a_pocket_walled_off_by_furniture_is_not_free_space():
    """A 0.4 m deep cupboard from wall to wall at y 3.0-3.4 leaves a 0.6 m strip behind it: floor the
    agent fits on (0.1 m after its radius), but cannot walk to from the rest of the room."""
    raycaster, room = _hand_built_room(extra=[([0, 3.0, 0], [4, 3.4, 1.2])])
    grid = compute_free_space(raycaster, room)
    strip = grid.floor & ~ndimage.binary_dilation(grid.occupied | ~grid.floor, agent_disk(0.1))
    assert strip[37].all() and strip[36:].sum() >= 4 * 40   # free before the pocket is dropped
    assert not grid.free[30:].any()                        # the strip behind the cupboard is not free
    np.testing.assert_array_equal(grid.free[:28], strip[:28])   # the rest of the room is
    assert grid.free.sum() == strip[:30].sum()


def test_free_space_is_floor_minus_the_agent_radius_in_real_rooms(scene, simulator):
    offsets = np.arange(-2, 3)
    disk = np.hypot(*np.meshgrid(offsets, offsets)) <= 2.5   # cells within 0.25 m, at 0.1 m cells
    for room in scene.rooms:
        grid = simulator.free_space(room.id)
        blocked = ndimage.binary_dilation(grid.occupied | ~grid.floor, disk)
        regions, count = ndimage.label(grid.floor & ~blocked, structure=np.ones((3, 3)))
        largest = np.bincount(regions.ravel())[1:].argmax() + 1 if count else 0
        np.testing.assert_array_equal(grid.free, regions == largest if count else grid.floor & ~blocked)


def test_renderer_agrees_with_raycaster_when_pitched(scene, simulator):
    room = scene.rooms[1]
    for pitch in (-0.6, 0.4):
        for pose in simulator.sample_poses(room.id, np.random.default_rng(7), 2):
            camera = simulator.camera(pose, pitch)
            raster, rays = simulator.renderer.render(camera), simulator.raycaster.render(camera)
            assert (raster["semantic"] == rays["semantic"]).mean() >= 0.97
            both = (raster["semantic"] == rays["semantic"]) & (rays["semantic"] >= 0)
            assert np.mean(np.abs(raster["depth"] - rays["depth"])[both] <= 0.01) >= 0.97


def test_looking_up_sees_the_ceiling_and_down_the_floor(scene):
    """Independent of the camera code: the centre pixel's depth equals the distance along a ray
    cast by hand up (down) at 45 degrees, which meets the ceiling (floor)."""
    sim = Simulator(scene, 33, 33, backend="raycast")
    room = scene.rooms[1]
    pose = sim.sample_poses(room.id, np.random.default_rng(3), 1)[0]
    for pitch, sign in ((math.radians(45), 1), (-math.radians(45), -1)):
        depth = sim.render(pose, pitch)["depth"][16, 16]
        direction = np.array([math.cos(pose.yaw), math.sin(pose.yaw), sign]) / math.sqrt(2)
        _, distance = sim.raycaster.cast(np.array([pose.position]), direction[None])
        assert depth == pytest.approx(distance[0], abs=0.01)      # axial = along the ray for the centre
        hit_z = pose.z + sign * distance[0] / math.sqrt(2)
        if sign > 0:
            assert hit_z > pose.z + 0.3       # the ceiling (or a wall above the camera)
        else:
            assert hit_z < pose.z - 0.3
    sim.close()


def test_depth_off_centre_is_axial_not_euclidean(scene, simulator):
    room = scene.rooms[1]
    pose = simulator.sample_poses(room.id, np.random.default_rng(0), 1)[0]
    camera = Camera(pose.position, yaw=pose.yaw, width=128, height=128)
    depth = simulator.renderer.render(camera)["depth"]
    right, up, forward = camera.axes()
    row, col = 20, 110                           # far from the centre: axial and Euclidean differ
    ray = camera.pixel_rays()[row, col]          # unit forward component
    unit = ray / np.linalg.norm(ray)
    _, distance = simulator.raycaster.cast(np.array([pose.position]), unit[None])
    axial = distance[0] * float(unit @ forward)
    assert distance[0] - axial > 0.05
    assert depth[row, col] == pytest.approx(axial, abs=0.01)


def test_texture_layers_shrink_so_that_hundreds_of_textures_fit():
    """One square layer per textured part: the largest image's side up to 512 pixels, halved while
    the array with its mipmaps would pass 256 MiB (so a home with many textures still renders)."""
    from roomenv.sim.renderer import MAX_TEXTURE_BYTES, texture_size

    assert texture_size([(256, 128)]) == 256
    assert texture_size([(64, 64), (2048, 1024)]) == 512
    assert texture_size([(512, 512)] * 74) == 512        # the textured Studio of benchmarks/bench_sh3d_textures.py
    assert texture_size([(512, 512)] * 500) == 256
    assert texture_size([(512, 512)] * 10_000) == 64
    assert texture_size([(512, 512)] * 10**6) == 16       # never below 16 pixels
    for count in (1, 74, 500, 10_000):
        size = texture_size([(512, 512)] * count)
        assert count * size * size * 4 <= MAX_TEXTURE_BYTES or size == 16


def test_more_textured_parts_than_texture_layers_is_a_clear_error(monkeypatch):
    from PIL import Image

    from roomenv.scene.mesh import MeshPart, SceneMesh
    from roomenv.sim.renderer import Renderer, RendererError, create_egl_context

    context = create_egl_context()
    monkeypatch.setitem(context.info, "GL_MAX_ARRAY_TEXTURE_LAYERS", 2)
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0]], np.float32)
    parts = [MeshPart(square + [k, 0, 0], np.array([[0, 1, 2]], np.int32), np.full(1, -1, np.int32),
                      uv=np.zeros((3, 2), np.float32), texture=Image.new("RGB", (4, 4))) for k in range(3)]
    with pytest.raises(RendererError, match="the mesh has 3 textured parts, but this OpenGL holds at most 2 texture"):
        Renderer(SceneMesh(parts), 32, 32, ctx=context)
    context.release()


def test_free_cells_keep_the_agent_radius_from_every_obstacle(scene, simulator):
    """Worked out apart from the code: a free cell's centre lies more than 0.25 m (the agent's
    radius, as habitat erodes its navmesh) from every cell that is occupied or not floor, and every
    floor cell farther than 0.3 m from all of them is free where it joins the free region (through
    such cells) or is left out as a pocket of its own."""
    for room in scene.labelled_rooms():
        grid = simulator.free_space(room.id)
        blocked = grid.occupied | ~grid.floor
        if not blocked.any() or not grid.free.any():
            continue
        metres = ndimage.distance_transform_edt(~blocked) * grid.cell
        assert metres[grid.free].min() > 0.25
        clear = grid.floor & (metres > 0.3)
        regions, _ = ndimage.label(clear, structure=np.ones((3, 3)))
        joined = np.isin(regions, np.unique(regions[clear & grid.free]))
        assert grid.free[clear & joined].all()


def test_multisampling_blends_colour_at_edges_and_never_depth_or_ids():
    """A white wall 5 m ahead (id 1) and a black triangle 2 m ahead (id 2) with slanted edges, both
    facing the camera (so each has one axial depth): multisampled, edge pixels take colours between
    the two, while every pixel's id and depth stay one surface's, never a blend."""
    from roomenv.scene.mesh import MeshPart, SceneMesh
    from roomenv.sim.renderer import Renderer

    wall = np.array([[5, -9, -9], [5, 9, -9], [5, 9, 9], [5, -9, 9]], np.float32)
    triangle = np.array([[2, -0.3, 0.2], [2, 1.6, 2.9], [2, 1.1, 0.6]], np.float32)   # left of centre
    mesh = SceneMesh([MeshPart(wall, np.array([[0, 1, 2], [0, 2, 3]], np.int32), np.array([1, 1], np.int32),
                               colors=np.full((4, 4), 255, np.uint8)),
                      MeshPart(triangle, np.array([[0, 1, 2]], np.int32), np.array([2], np.int32),
                               colors=np.array([[0, 0, 0, 255]] * 3, np.uint8))])
    camera = Camera((0.0, 0.0, 1.5), 0.0, 0.0, 90.0, 48, 48)
    views = {}
    for samples in (0, 4):
        renderer = Renderer(mesh, 48, 48, samples=samples)
        views[samples] = renderer.render(camera)
        renderer.close()
    plain, smooth = views[0], views[4]
    wall_grey = int(plain["rgb"][plain["semantic"] == 1][0, 0])
    assert set(np.unique(plain["rgb"])) == {0, wall_grey}                    # aliased: two colours only
    for view in (plain, smooth):
        assert set(np.unique(view["semantic"])) == {1, 2}
        np.testing.assert_allclose(view["depth"][view["semantic"] == 1], 5.0, rtol=1e-5)
        np.testing.assert_allclose(view["depth"][view["semantic"] == 2], 2.0, rtol=1e-5)
    between = (smooth["rgb"][..., 0] > 0) & (smooth["rgb"][..., 0] < wall_grey)
    assert between.sum() >= 20                                               # the slanted edges, blended
    edges = plain["semantic"] != np.roll(plain["semantic"], 1, axis=1)
    edges |= plain["semantic"] != np.roll(plain["semantic"], 1, axis=0)
    edges |= np.roll(edges, -1, axis=0) | np.roll(edges, -1, axis=1)
    assert not between[~edges].any()                                         # only along them
    assert (smooth["semantic"] != plain["semantic"]).sum() < edges.sum()     # ids move by a sample at most


def test_renderer_refuses_an_unknown_sample_count():
    from roomenv.scene.mesh import SceneMesh
    from roomenv.sim.renderer import Renderer

    with pytest.raises(ValueError, match=r"samples \(multisampling\) must be 0 \(off\), 2, 4 or 8, got 3"):
        Renderer(SceneMesh([]), samples=3)


def test_unique_records_is_numpys_unique_even_when_hashes_collide(monkeypatch):
    from roomenv.sim import renderer

    rng = np.random.default_rng(0)
    records = np.zeros(500, dtype=[("p", "f4", 3), ("id", "i4")])
    records["p"] = rng.integers(0, 20, (500, 1)) * np.ones(3)
    records["id"] = rng.integers(0, 3, 500)
    void = records.view(np.dtype((np.void, records.dtype.itemsize)))
    _, expected_first, expected_index = np.unique(void, return_index=True, return_inverse=True)
    for multipliers in (renderer._HASH_MULTIPLIERS, np.zeros(64, np.uint64)):   # zeros: every hash collides
        monkeypatch.setattr(renderer, "_HASH_MULTIPLIERS", multipliers)
        unique, first, index = renderer._unique_records(records)
        np.testing.assert_array_equal(unique[index], records)                 # each record's own
        assert len(unique) == len(expected_first) and sorted(first) == sorted(expected_first)
        np.testing.assert_array_equal(records[first], unique)                 # where each first occurs
        assert all(first[i] == min(np.flatnonzero(index == i)) for i in range(len(unique)))


def test_an_antialiased_env_blends_colour_only(small_dataset, tmp_path):
    import gymnasium as gym

    import roomenv  # noqa: F401

    views = {}
    for antialias in (False, True):
        env = gym.make("RoomClassify-v0", source="mp3d", data_path=str(small_dataset), split="all",
                       resolution=64, obs_keys=("rgb", "depth", "semantic"), antialias=antialias,
                       view_cache=str(tmp_path / "views"), progress=False)
        views[antialias] = env.reset(seed=0)[0]
        env.close()
    plain, smooth = views[False], views[True]
    assert (plain["rgb"] != smooth["rgb"]).any(-1).mean() > 0.01            # edges differ: not a cached copy
    assert (plain["semantic"] == smooth["semantic"]).mean() > 0.9   # one sample of four: edges move a little
    assert len(list((tmp_path / "views").iterdir())) == 2                   # cached apart
    with pytest.raises(ValueError, match="antialias must be True or False, got 'yes'"):
        gym.make("RoomClassify-v0", source="mp3d", data_path=str(small_dataset), split="all", antialias="yes")


def _bench_depth_agreement():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_depth_agreement.py"
    spec = importlib.util.spec_from_file_location("bench_depth_agreement", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_depth_benchmark_s_rounding_rule_excuses_only_answers_met_within_a_twentieth_of_a_pixel():
    """The rule by which bench_depth_agreement leaves pixels out: the rasteriser's answer is met by
    a ray through a point within 1/20 of a pixel of the centre. A 4 x 4 camera (90 degrees: pixel
    centres 0.25 and 0.75 either side of the axis, one metre ahead, a pixel 0.5 m wide) sees a plate
    1 m ahead whose right edge passes 0.02 px right of the third column's centres, and a wall 5 m
    ahead behind it."""
    from roomenv.scene.mesh import MeshPart, SceneMesh

    bench = _bench_depth_agreement()
    camera = Camera((0.0, 0.0, 1.5), 0.0, 0.0, 90.0, 4, 4)   # looks along +x; image right is -y
    wall = np.array([[5, -9, -9], [5, 9, -9], [5, 9, 9], [5, -9, 9]], np.float32)
    plate = np.array([[1, 2, -9], [1, -0.26, -9], [1, -0.26, 9], [1, 2, 9]], np.float32)
    square = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    mesh = SceneMesh([MeshPart(wall, square, np.array([1, 1], np.int32)),
                      MeshPart(plate, square, np.array([2, 2], np.int32))])
    caster = RayCaster(mesh)
    rays = caster.render(camera)
    np.testing.assert_array_equal(rays["semantic"], np.tile([2, 2, 2, 1], (4, 1)))
    everywhere = np.ones((4, 4), bool)
    # a rasteriser that drew the wall on the edge column: met 0.03 px right of the centre
    raster = {"semantic": rays["semantic"].copy(), "depth": rays["depth"].copy()}
    raster["semantic"][:, 2], raster["depth"][:, 2] = 1, 5.0
    np.testing.assert_array_equal(bench.met_nearby(caster, camera, raster, everywhere), np.ones((4, 4), bool))
    np.testing.assert_array_equal(bench.disagreeing(raster, rays)[:, [0, 1, 3]], np.zeros((4, 3), bool))
    # ... but not an object nobody sees there, the wall inside the plate, or the right object at a
    # depth 2 cm off
    raster["semantic"][0, 2] = 7
    raster["semantic"][1, 0], raster["depth"][1, 0] = 1, 5.0
    raster["depth"][2, 1] += 0.02
    met = bench.met_nearby(caster, camera, raster, everywhere)
    assert not met[0, 2] and not met[1, 0] and not met[2, 1]
    assert met.sum() == 13
    # pixels outside the mask are never marked; agreement leaves the marked pixels out, and only them
    assert not bench.met_nearby(caster, camera, raster, np.zeros((4, 4), bool)).any()
    wrong = bench.disagreeing(raster, rays)
    assert wrong.sum() == 6
    assert bench.depth_agreement(raster, rays) == pytest.approx(10 / 16)
    assert bench.depth_agreement(raster, rays, ties=False, leave_out=wrong & met) == pytest.approx(10 / 13)


def test_a_double_sided_textured_part_shows_its_back_and_keeps_the_flag_through_a_glb(tmp_path):
    """With back-face culling of textured parts on (roomenv's own houses), a textured square seen
    from behind is culled, unless it is double-sided (a furniture model, which need not be closed);
    glTF's doubleSided flag carries that through a written and read GLB."""
    from PIL import Image

    from roomenv.scene.mesh import MeshPart, SceneMesh, read_glb, write_glb
    from roomenv.sim.renderer import Renderer

    # a square in the plane x = 2 facing +x (counter-clockwise seen from +x), so its back faces a
    # camera at the origin looking along +x
    square = np.array([[2, -1, 0.5], [2, 1, 0.5], [2, 1, 2.5], [2, -1, 2.5]], np.float32)
    faces = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    camera = Camera((0.0, 0.0, 1.5), 0.0, 0.0, 60.0, 16, 16)
    seen = {}
    for double_sided in (False, True):
        part = MeshPart(square, faces, np.array([3, 3], np.int32), uv=np.zeros((4, 2), np.float32),
                        texture=Image.new("RGB", (4, 4), (200, 30, 30)), double_sided=double_sided)
        write_glb(tmp_path / f"{double_sided}.glb", [part])
        read = read_glb(tmp_path / f"{double_sided}.glb")
        assert [p.double_sided for p in read] == [double_sided]
        read[0].face_ids = part.face_ids
        renderer = Renderer(SceneMesh(read), 16, 16, cull_textured=True)
        seen[double_sided] = renderer.render(camera)
        renderer.close()
    assert (seen[False]["semantic"] == -1).all()
    assert (seen[True]["semantic"][4:12, 4:12] == 3).all()
    np.testing.assert_allclose(seen[True]["depth"][4:12, 4:12], 2.0, atol=1e-4)
