"""Sweet Home 3D homes in the habitat layout (roomenv/scene/sh3d.py): the Debian examples round
trip, render, and have free space in the right rooms; malformed homes give clear errors."""

import xml.etree.ElementTree as ET
import warnings
import zipfile

import numpy as np
import pytest

from eval.cli import main
from roomenv.errors import MissingFileError
from roomenv.scene.mp3d import load_mesh, load_scene, write_generated
from roomenv.scene.sh3d import EXAMPLES, HomeFormatError, debian_jar, import_home, summary_lines

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def jar():
    path = debian_jar()
    if path is None:
        pytest.skip("Debian's sweethome3d.jar is absent (scripts/setup.sh fetches it with apt-get download)")
    return path


@pytest.fixture(scope="module")
def studio(jar, tmp_path_factory):
    """The Studio example, imported and written in the habitat layout."""
    tmp = tmp_path_factory.mktemp("studio")
    with zipfile.ZipFile(jar) as archive:
        (tmp / "Studio.xml").write_bytes(archive.read(f"{EXAMPLES}Studio.xml"))
    home = import_home(tmp / "Studio.xml", jar, embedding=False)
    return tmp / "Studio.xml", home, write_generated(home, tmp / "out")


def test_studio_round_trip_rooms_names_objects_and_bounds(studio):
    xml, home, directory = studio
    scene = load_scene(directory)
    root = ET.parse(xml).getroot()
    rooms = root.findall("room")
    assert [r.get("name") for r in rooms] == ["Bathroom", "Hall", "Bedroom", "Kitchen", "Balcony"]
    assert [r.label for r in scene.rooms] == ["bathroom", "hallway", "bedroom", "kitchen", None]   # balcony: outdoor
    for element, room in zip(rooms, scene.rooms):   # bounds within 1 cm of the XML's polygon
        points = np.array([[float(p.get("x")), float(p.get("y"))] for p in element.findall("point")]) / 100
        np.testing.assert_allclose(room.box.lo[:2], [points[:, 0].min(), -points[:, 1].max()], atol=0.01)
        np.testing.assert_allclose(room.box.hi[:2], [points[:, 0].max(), -points[:, 1].min()], atol=0.01)
        assert room.box.size[2] == pytest.approx(2.5, abs=0.01)   # the home's wallHeight, 250 cm
    assert [len(scene.objects_in(r.id)) for r in scene.rooms] == [len(home.scene.objects_in(r.id)) for r in home.scene.rooms]
    assert len(scene.objects) == len(home.scene.objects) > 30
    kitchen = scene.room_object_labels(3, "nyuClass")
    assert {"refrigerator", "stove", "cabinet"} <= set(kitchen)
    assert {"toilet", "sink"} <= set(scene.room_object_labels(0, "nyuClass"))
    assert scene.metadata["source"] == "sweethome3d" and "CC-BY" in scene.metadata["License"]


def test_studio_renders_agree_with_the_raycaster_and_poses_fall_in_the_right_room(studio):
    import shapely

    from roomenv.sim.simulator import Simulator

    _, _, directory = studio
    simulator = Simulator(load_scene(directory), 96, 96)
    try:
        for room in simulator.scene.labelled_rooms():
            polygon = shapely.Polygon(room.floor_polygon)
            poses = simulator.sample_poses(room.id, np.random.default_rng(room.id), 20)
            assert len(poses) >= 3
            assert all(polygon.buffer(0.01).covers(shapely.Point(p.x, p.y)) for p in poses)
            for pose in poses[:2]:
                camera = simulator.camera(pose)
                raster, rays = simulator.renderer.render(camera), simulator.raycaster.render(camera)
                # non-blank (or one plain surface filling the view), a closed room
                assert raster["rgb"].std() > 10 or len(np.unique(raster["semantic"])) == 1
                assert (raster["depth"] > 0).mean() > 0.99
                # (surfaces nearer than the renderer's 1 cm near plane are clipped: a camera in a doorway)
                both = (raster["semantic"] == rays["semantic"]) & (rays["depth"] > 0.02)
                assert (raster["semantic"] == rays["semantic"]).mean() > 0.95
                assert np.mean(np.abs(raster["depth"] - rays["depth"])[both] <= 0.01) >= 0.97
    finally:
        simulator.close()


HOME = """<?xml version='1.0'?>
<home version='5500' wallHeight='250.0'>
  <level id='level0' name='Ground' elevation='0.0' floorThickness='12.0' height='250.0'/>
  {extra}
  <room level='level0' name='Kitchen'><point x='0' y='0'/><point x='400' y='0'/><point x='400' y='300'/><point x='0' y='300'/></room>
  <wall level='level0' xStart='0' yStart='0' xEnd='400' yEnd='0' height='250' thickness='10'/>
  <pieceOfFurniture level='level0' name='Fridge' model='missing/fridge.obj' x='100' y='100' width='60' depth='60' height='180'/>
</home>
"""


def write_home(tmp_path, extra=""):
    path = tmp_path / "Home.xml"
    path.write_text(HOME.format(extra=extra))
    return path


def test_bad_homes_name_the_file_element_and_attribute(tmp_path):
    with pytest.warns(UserWarning, match=r"model 'missing/fridge.obj' not found in the resources \(piece 'Fridge'\)"):
        home = import_home(write_home(tmp_path), tmp_path, embedding=False)
    assert home.scene.room_object_labels(0, "nyuClass") == ["refrigerator"]   # still there, as a box
    zipped = tmp_path / "empty.sh3d"
    with zipfile.ZipFile(zipped, "w") as archive:
        archive.writestr("Content.digests", "")
    with pytest.raises(HomeFormatError, match=r"empty.sh3d: no Home.xml in this .sh3d file"):
        import_home(zipped)
    with pytest.raises(MissingFileError, match="Sweet Home 3D file not found"):
        import_home(tmp_path / "absent.sh3d")
    bad_level = write_home(tmp_path, "<pieceOfFurniture level='level9' name='Bed' x='1' y='1' width='1' depth='1' height='1'/>")
    with pytest.raises(HomeFormatError, match=r"Home.xml: <pieceOfFurniture> 'Bed' has level='level9', which the home does not define"):
        import_home(bad_level, tmp_path, embedding=False)
    not_number = write_home(tmp_path, "<pieceOfFurniture level='level0' name='Bed' x='one' y='1' width='1' depth='1' height='1'/>")
    with pytest.raises(HomeFormatError, match=r"<pieceOfFurniture> attribute 'x' = 'one' is not a number"):
        import_home(not_number, tmp_path, embedding=False)
    bad_colour = write_home(tmp_path, "<pieceOfFurniture level='level0' name='Bed' x='1' y='1' width='1' depth='1' "
                                      "height='1' color='zz'/>")
    with pytest.raises(HomeFormatError, match=r"<pieceOfFurniture> attribute 'color' = 'zz' is not an ARGB hex colour"):
        import_home(bad_colour, tmp_path, embedding=False)
    rooms = ("<room level='level0' name='Two'><point x='0' y='0'/><point x='1' y='0'/></room>"
             "<room level='level0' name='Bow'><point x='0' y='0'/><point x='100' y='100'/><point x='100' y='0'/>"
             "<point x='0' y='100'/></room>"
             "<pieceOfFurniture level='level0' name='Flat' x='10' y='10' width='0' depth='1' height='1'/>")
    with pytest.warns(UserWarning) as caught:
        home = import_home(write_home(tmp_path, rooms), tmp_path, embedding=False)
    messages = " ".join(str(w.message) for w in caught)
    assert "<room> 'Two' has 2 point(s) (a polygon needs 3): dropped" in messages
    assert "<room> 'Bow': its polygon crosses itself: dropped" in messages
    assert "piece 'Flat' has zero size or less (width 0" in messages
    assert [r.label for r in home.scene.rooms] == ["kitchen"]
    (tmp_path / "broken.xml").write_text("<home><room>")
    with pytest.raises(HomeFormatError, match=r"broken.xml:1: not valid XML"):
        import_home(tmp_path / "broken.xml")
    low = (tmp_path / "low.xml")
    low.write_text(HOME.format(extra="").replace("height='250.0'/>", "height='-400'/>"))
    with pytest.raises(HomeFormatError, match=r"low.xml: <level> 'Ground' attribute 'height' = -400 must be above zero"):
        import_home(low, tmp_path, embedding=False)
    flat_wall = HOME.format(extra="<pieceOfFurniture level='level0' name='Bed' x='200' y='200' width='100' "
                                  "depth='100' height='50'/>").replace("height='250' thickness='10'", "height='-5' thickness='10'")
    (tmp_path / "flat_wall.xml").write_text(flat_wall)
    with pytest.warns(UserWarning) as caught:
        home = import_home(tmp_path / "flat_wall.xml", tmp_path, embedding=False)
    messages = " ".join(str(w.message) for w in caught)
    assert "<wall> 0 has height -5 and thickness 10 cm (both must be above zero): dropped" in messages
    assert "piece 'Bed' names no model: drawn as a box" in messages
    assert home.scene.room_object_labels(0, "nyuClass") == ["bed", "refrigerator"]
    whole = tmp_path / "whole.sh3d"
    with zipfile.ZipFile(whole, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("Home.xml", "<home>" + "<room name='Kitchen'/>" * 200 + "</home>")
    data = whole.read_bytes()
    (tmp_path / "cut.sh3d").write_bytes(data[: len(data) // 2])   # a download cut short: no zip directory
    with pytest.raises(HomeFormatError, match=r"cut.sh3d: a damaged .sh3d archive \(a zip whose directory"):
        import_home(tmp_path / "cut.sh3d")
    start = data.index(b"Home.xml") + len("Home.xml")   # the first local header's name, then the deflated data
    (tmp_path / "flipped.sh3d").write_bytes(data[:start + 4] + bytes(b ^ 0xFF for b in data[start + 4:start + 12])
                                           + data[start + 12:])
    with pytest.raises(HomeFormatError, match=r"flipped.sh3d: a damaged .sh3d archive, its Home.xml cannot be read"):
        import_home(tmp_path / "flipped.sh3d")


def test_cli_imports_a_home_and_the_scene_runs_in_the_env(tmp_path, capsys):
    import gymnasium as gym

    import roomenv  # noqa: F401

    home = write_home(tmp_path)
    code = main(["scene", "import-sh3d", str(home), "--resources", str(tmp_path), "--out", str(tmp_path / "out"),
                 "--no-embedding"])
    assert code == 0
    captured = capsys.readouterr()
    out = captured.out
    assert "warning: " in captured.err and "model 'missing/fridge.obj' not found" in captured.err
    assert "1 room(s) kept ('Kitchen'->kitchen)" in out and "Fridge->refrigerator" in out
    env = gym.make("RoomClassify-v0", source="mp3d", data_path=str(tmp_path / "out"), split="all", resolution=32,
                   views_per_room=2)
    obs, info = env.reset(seed=0)
    assert info["label"] == "kitchen" and obs["rgb"].shape == (32, 32, 3)
    env.close()
    assert main(["scene", "import-sh3d", str(tmp_path / "nope.sh3d"), "--out", str(tmp_path / "o2")]) == 1
    assert "Sweet Home 3D file not found" in capsys.readouterr().err


CUBE_OBJ = """mtllib cube.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
usemtl red
f 1 2 3
f 1 3 4
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
"""


def test_a_sh3d_zip_carries_its_own_models(tmp_path):
    home = HOME.format(extra="").replace("missing/fridge.obj", "0/cube.obj")
    path = tmp_path / "Mine.sh3d"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("Home.xml", home)
        archive.writestr("0/cube.obj", CUBE_OBJ)
        archive.writestr("0/cube.mtl", "newmtl red\nKd 0.9 0.1 0.1\n")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")   # the model resolves: no "not found" warning
        imported = import_home(path, embedding=False)
    mesh, ids = imported.meshes["sh3d_furniture"]
    lo, hi = mesh.bounds
    np.testing.assert_allclose(hi - lo, [0.6, 0.6, 1.8], atol=1e-6)          # scaled to width, depth, height
    np.testing.assert_allclose((lo + hi)[:2] / 2, [1.0, -1.0], atol=1e-6)    # at x, -y (plan y points down)
    assert set(ids) == {0} and imported.scene.objects[0].room_id == 0
    assert tuple(mesh.visual.vertex_colors[0][:3]) == (230, 26, 26)          # the MTL's red
    assert imported.scene.id == "sh3d_Mine"


def three_material_cube(top: str, sides: str, bottom: str) -> str:
    """CUBE_OBJ without its MTL, its faces in three materials: top and bottom (model y, which is up)
    two faces each, the sides eight."""
    lines = [line for line in CUBE_OBJ.splitlines() if line.startswith("v ")]
    faces = [line for line in CUBE_OBJ.splitlines() if line.startswith("f ")]
    sides_faces = faces[:4] + faces[6:8] + faces[10:]
    return "\n".join(lines + [f"usemtl {bottom}", *faces[4:6], f"usemtl {top}", *faces[8:10],
                              f"usemtl {sides}", *sides_faces]) + "\n"


def _truncated_class(jar) -> bytes:
    from roomenv.scene.sh3d import OBJ_LOADER_CLASS

    with zipfile.ZipFile(jar) as archive:
        return archive.read(OBJ_LOADER_CLASS)[:5000]   # cut inside the constant pool


def test_models_without_their_own_materials_get_java3d_defaults(jar, tmp_path):
    """Most catalog models name Java3D's default materials ("flblonde", "white") in usemtl without any
    MTL; a model's own MTL still wins over a default of the same name; a name nothing defines is grey."""
    from roomenv.scene.sh3d import OBJ_LOADER_CLASS, class_strings, default_materials

    with zipfile.ZipFile(jar) as archive:
        defaults = default_materials(archive.read(OBJ_LOADER_CLASS))
    assert b"newmtl flblonde\nKa 0.4449 0.2632 0.0509\nKd 0.5714 0.3283 0.0443\n" in defaults
    assert defaults.count(b"newmtl ") > 50
    assert default_materials(None) == b"" and class_strings(b"not a class") == []
    assert class_strings(jar.read_bytes()[:64]) == []   # a zip, not a class file
    assert class_strings(defaults_class := _truncated_class(jar)) == [] and defaults_class

    home = HOME.format(extra="").replace("missing/fridge.obj", "0/cube.obj")
    path = tmp_path / "Defaults.sh3d"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("Home.xml", home)
        archive.writestr("0/cube.obj", "mtllib cube.mtl\n" + three_material_cube("flblonde", "white", "nosuch"))
        archive.writestr("0/cube.mtl", "newmtl white\nKd 0.9 0.1 0.1\n")      # the model's own "white" is red
    with pytest.warns(UserWarning, match=r"model '0/cube.obj' uses materials no MTL defines \(nosuch\): drawn grey"):
        imported = import_home(path, jar, embedding=False)
    mesh, _ = imported.meshes["sh3d_furniture"]
    z = mesh.triangles_center[:, 2]
    colours = np.asarray(mesh.visual.face_colors)[:, :3]
    top, bottom = z > z.max() - 1e-6, z < z.min() + 1e-6
    assert {tuple(c) for c in colours[top]} == {(146, 84, 11)}                 # Java3D's flblonde
    assert {tuple(c) for c in colours[~top & ~bottom]} == {(230, 26, 26)}     # the model's own white
    assert {tuple(c) for c in colours[bottom]} == {(160, 160, 160)}           # nothing defines it


def png(rgb, size=4) -> bytes:
    import io

    from PIL import Image

    buffer = io.BytesIO()
    pixels = np.zeros((size, size, 3), dtype=np.uint8)
    pixels[:, : size // 2] = rgb[0]   # two halves: the mean colour is their average
    pixels[:, size // 2:] = rgb[1]
    Image.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


def test_textured_surfaces_are_mapped_and_model_textures_get_their_mean_colour(tmp_path):
    """Floors, ceilings and wall sides with a texture image become textured parts, tiled in cm as
    Sweet Home 3D tiles them; model materials are drawn in their image's mean colour (a colour
    attribute still wins); a missing image is noted and the colour falls back."""
    room = ("<room level='level0' name='Kitchen'>"
            "<texture attribute='ceilingTexture' name='Plaster' image='9' width='50' height='50'/>"
            "<texture attribute='floorTexture' name='Oak' image='3' width='100' height='75'/>"
            "<point x='0' y='0'/><point x='400' y='0'/><point x='400' y='300'/><point x='0' y='300'/></room>")
    wall = ("<wall level='level0' xStart='0' yStart='0' xEnd='400' yEnd='0' height='250' thickness='10'>"
            "<texture attribute='rightSideTexture' name='Brick' image='5' width='20' height='40' scale='2'/></wall>"
            "<wall level='level0' xStart='400' yStart='0' xEnd='400' yEnd='300' height='250' thickness='10'>"
            "<texture attribute='leftSideTexture' name='Broken' image='7' width='20' height='20'/></wall>")
    home = HOME.format(extra="").replace("missing/fridge.obj", "0/cube.obj")
    home = home.replace(home[home.index("  <room"):home.index("  <pieceOfFurniture")], room + wall + "\n")
    path = tmp_path / "Textured.sh3d"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("Home.xml", home)
        archive.writestr("3", png([(200, 100, 0), (100, 50, 0)]))        # floor: mean (150, 75, 0)
        archive.writestr("5", png([(10, 20, 30), (30, 40, 50)]))         # wall: mean (20, 30, 40)
        archive.writestr("0/cube.obj", "mtllib cube.mtl\n" + three_material_cube("wood", "red", "lost"))
        archive.writestr("0/cube.mtl", "newmtl wood\nKd 1 1 1\nmap_Kd -s 1 1 1 wood.png\n\n"
                                       "newmtl red\nKd 0.9 0.1 0.1\n\nnewmtl lost\nKd 0 0 1\nmap_Kd gone.png\n")
        archive.writestr("0/wood.png", png([(0, 200, 100), (0, 100, 50)]))   # mean (0, 150, 75)
        archive.writestr("7", b"not an image")
    with pytest.warns(UserWarning) as caught:
        imported = import_home(path, embedding=False)
    messages = " ".join(str(w.message) for w in caught)
    assert "<room> ceilingTexture: texture image '9' not found in the resources: drawn in its colour" in messages
    assert "model '0/cube.obj': texture image '0/gone.png' not found in the resources" in messages
    assert "<wall> leftSideTexture: texture image '7' cannot be read (UnidentifiedImageError): drawn in its colour" \
        in messages

    def colours(kind):
        return {tuple(int(v) for v in c) for c in np.asarray(imported.meshes[kind][0].visual.face_colors)[:, :3]}

    assert "sh3d_floors" not in imported.meshes                 # the one floor is textured
    assert colours("sh3d_ceilings") == {(250, 250, 250)}     # its image is missing: the default ceiling colour
    assert colours("sh3d_walls") == {(235, 232, 225)}        # the broken side and the uncoloured one: the default
    assert imported.summary["textures"] == [{"image": "3", "tile_cm": [100.0, 75.0], "faces": 2},
                                            {"image": "5", "tile_cm": [40.0, 80.0], "faces": 6}]
    assert summary_lines(imported.summary)[-1] == ("    textures mapped: 2 ('3' 100 x 75 cm on 2 faces, "
                                                   "'5' 40 x 80 cm on 6 faces)")
    floor, brick = (imported.meshes[f"sh3d_texture_{n:02d}"][0] for n in range(2))
    assert floor.visual.material.image.getpixel((0, 0)) == (200, 100, 0)
    assert np.allclose(floor.vertices[:, 2], 0) and len(floor.faces) == 2
    # plan cm over the tile: u = x / 100, v = -(plan y) / 75, and world y = -plan y
    assert np.allclose(floor.visual.uv, np.column_stack([floor.vertices[:, 0] / 1.0, -floor.vertices[:, 1] / 0.75]),
                       atol=1e-5)
    # the wall's right side, into the kitchen (world y < 0): along the wall from x = 0, up from its foot,
    # in tiles of 40 x 80 cm (scale 2); image rows run down
    assert brick.visual.material.image.getpixel((3, 0)) == (30, 40, 50)
    into_kitchen = brick.face_normals[:, 1] < -0.9
    assert into_kitchen.sum() == 2 and np.allclose(brick.triangles[into_kitchen][..., 1], -0.05)
    assert (brick.triangles_center[:, 1] < 0).all()            # and only faces of that side
    assert np.allclose(brick.visual.uv, np.column_stack([brick.vertices[:, 0] / 0.4, -brick.vertices[:, 2] / 0.8]),
                       atol=1e-5)
    furniture = imported.meshes["sh3d_furniture"][0]
    z = furniture.triangles_center[:, 2]
    face_colours = np.asarray(furniture.visual.face_colors)[:, :3]
    top, bottom = z > z.max() - 1e-6, z < z.min() + 1e-6
    assert {tuple(c) for c in face_colours[top]} == {(0, 150, 75)}          # the texture, not Kd's white
    assert {tuple(c) for c in face_colours[~top & ~bottom]} == {(230, 26, 26)}
    assert {tuple(c) for c in face_colours[bottom]} == {(0, 0, 255)}        # its image is gone: Kd

    coloured = home.replace("name='Kitchen'>", "name='Kitchen' floorColor='FF102030'>")
    with zipfile.ZipFile(tmp_path / "Coloured.sh3d", "w") as archive:
        archive.writestr("Home.xml", coloured)
        archive.writestr("3", png([(200, 100, 0), (100, 50, 0)]))
    with pytest.warns(UserWarning):
        imported = import_home(tmp_path / "Coloured.sh3d", embedding=False)
    assert colours("sh3d_floors") == {(16, 32, 48)}                           # the colour attribute wins
    assert not any(name.startswith("sh3d_texture") for name in imported.meshes)


def test_a_textured_wall_and_floor_render_their_images(tmp_path):
    """Through the habitat files and the renderer: a wall side whose image is red above blue shows red
    above blue, the other side keeps its colour, and a floor of light and dark stripes 50 cm wide
    shows its stripes."""
    import io
    import math

    from PIL import Image

    from roomenv.sim.camera import Camera
    from roomenv.sim.simulator import Simulator

    def halves(top, bottom):
        pixels = np.zeros((8, 8, 3), np.uint8)
        pixels[:4], pixels[4:] = top, bottom
        buffer = io.BytesIO()
        Image.fromarray(pixels).save(buffer, format="PNG")
        return buffer.getvalue()

    room = ("<room level='level0' name='Kitchen'>"
            "<texture attribute='floorTexture' name='Stripes' image='3' width='100' height='100'/>"
            "<point x='0' y='0'/><point x='400' y='0'/><point x='400' y='300'/><point x='0' y='300'/></room>")
    wall = ("<wall level='level0' xStart='0' yStart='0' xEnd='400' yEnd='0' height='250' thickness='10' "
            "leftSideColor='FFFF00FF'><texture attribute='rightSideTexture' name='Paint' image='5' width='400' "
            "height='250'/></wall>")
    home = HOME.format(extra="")
    home = home.replace(home[home.index("  <room"):home.index("  <pieceOfFurniture")], room + wall + "\n")
    with zipfile.ZipFile(tmp_path / "Painted.sh3d", "w") as archive:
        archive.writestr("Home.xml", home)
        archive.writestr("3", halves((250, 250, 250), (20, 20, 20)))
        archive.writestr("5", halves((255, 0, 0), (0, 0, 255)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # the fridge's model is missing
        directory = write_generated(import_home(tmp_path / "Painted.sh3d", embedding=False), tmp_path / "out")
    simulator = Simulator(load_scene(directory), 96, 96)
    try:
        def view(position, yaw, pitch):
            return simulator.renderer.render(Camera(np.array(position), yaw, pitch, 90.0, 96, 96))["rgb"].astype(int)

        facing_wall = view([2.0, -1.5, 1.5], math.pi / 2, 0.0)   # the wall at y = 0 is 1.5 m away
        high, low = facing_wall[32, 48], facing_wall[80, 48]     # 2.0 m and 0.5 m up the wall
        assert high[0] > 3 * max(high[1], high[2]) and low[2] > 3 * max(low[0], low[1])
        outside = view([2.0, 1.5, 1.5], -math.pi / 2, 0.0)      # its other side, from outside the home
        assert outside[48, 48][0] > 150 and outside[48, 48][2] > 150 and outside[48, 48][1] < 60
        floor = view([2.0, -1.5, 1.5], math.pi / 2, -1.3)[:, 48].mean(axis=1)   # down the middle column
        light = floor > 128
        assert (floor > 180).any() and (floor < 60).any()
        assert 4 <= np.count_nonzero(light[1:] != light[:-1]) <= 8    # stripes every 50 cm of floor in view
    finally:
        simulator.close()


def test_windows_paths_in_a_model_s_mtllib_and_map_kd_are_found(tmp_path):
    """Models exported on Windows name their MTL and textures with backslashes."""
    home = HOME.format(extra="").replace("missing/fridge.obj", "0/cube.obj")
    path = tmp_path / "Windows.sh3d"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("Home.xml", home)
        archive.writestr("0/cube.obj", "mtllib materials\\cube.mtl\n" + three_material_cube("wood", "red", "blue"))
        archive.writestr("0/materials/cube.mtl", "newmtl wood\nKd 1 1 1\nmap_Kd textures\\wood.png\n\n"
                                                 "newmtl red\nKd 0.9 0.1 0.1\n\nnewmtl blue\nKd 0 0 1\n")
        archive.writestr("0/textures/wood.png", png([(0, 200, 100), (0, 100, 50)]))   # mean (0, 150, 75)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        furniture = import_home(path, embedding=False).meshes["sh3d_furniture"][0]
    z = furniture.triangles_center[:, 2]
    face_colours = np.asarray(furniture.visual.face_colors)[:, :3]
    top, bottom = z > z.max() - 1e-6, z < z.min() + 1e-6
    assert {tuple(c) for c in face_colours[top]} == {(0, 150, 75)}
    assert {tuple(c) for c in face_colours[~top & ~bottom]} == {(230, 26, 26)}
    assert {tuple(c) for c in face_colours[bottom]} == {(0, 0, 255)}


def test_a_texture_too_large_to_open_is_noted_not_raised(tmp_path, monkeypatch):
    from PIL import Image

    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 10)   # a 16 x 16 image counts as a decompression bomb
    room = ("<room level='level0' name='Kitchen'><texture attribute='floorTexture' name='Huge' image='3'/>"
            "<point x='0' y='0'/><point x='400' y='0'/><point x='400' y='300'/><point x='0' y='300'/></room>")
    home = HOME.format(extra="")
    home = home.replace(home[home.index("  <room"):home.index("  <wall")], room + "\n")
    with zipfile.ZipFile(tmp_path / "Huge.sh3d", "w") as archive:
        archive.writestr("Home.xml", home)
        archive.writestr("3", png([(200, 100, 0), (100, 50, 0)], size=16))
    with pytest.warns(UserWarning) as caught:
        imported = import_home(tmp_path / "Huge.sh3d", embedding=False)
    assert "<room> floorTexture: texture image '3' cannot be read (DecompressionBombError)" in \
        " ".join(str(w.message) for w in caught)
    floor = np.asarray(imported.meshes["sh3d_floors"][0].visual.face_colors)[:, :3]
    assert {tuple(int(v) for v in c) for c in floor} == {(180, 160, 130)}   # the default floor colour


def test_the_catalogue_s_black_and_white_tiles_render_as_tiles(jar, tmp_path):
    """A floor in Sweet Home 3D's own "Black and white tiles" (its catalogue image in Debian's jar,
    70 x 70 cm, embedded in the .sh3d as a user's home carries it) renders as dark tiles on light
    ones; the same floor in one colour, the image's mean, is all but flat."""
    from roomenv.scene.mesh import mean_colour
    from roomenv.sim.camera import Camera
    from roomenv.sim.simulator import Simulator

    with zipfile.ZipFile(jar) as archive:
        tiles = archive.read("com/eteks/sweethome3d/io/resources/textures/blackAndWhiteTiles.jpg")

    def floor_seen(name, floor):
        room = (f"<room level='level0' name='Kitchen' {floor}<point x='0' y='0'/><point x='400' y='0'/>"
                "<point x='400' y='300'/><point x='0' y='300'/></room>")
        home = HOME.format(extra="")
        with zipfile.ZipFile(tmp_path / f"{name}.sh3d", "w") as archive:
            archive.writestr("Home.xml", home.replace(home[home.index("  <room"):home.index("  <wall")], room + "\n"))
            archive.writestr("1", tiles)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # the fridge's model is missing
            imported = import_home(tmp_path / f"{name}.sh3d", embedding=False)
        simulator = Simulator(load_scene(write_generated(imported, tmp_path / name)), 96, 96)
        try:   # from the room's middle, looking down at the floor ahead
            view = simulator.renderer.render(Camera(np.array([2.5, -1.5, 1.5]), 0.0, -1.2, 90.0, 96, 96))
        finally:
            simulator.close()
        assert (view["depth"][56:] > 0).all()
        return imported, view["rgb"][56:].reshape(-1, 3).mean(axis=1)

    imported, textured = floor_seen("Tiled", ">"
                                    "<texture attribute='floorTexture' name='Black and white tiles' image='1' "
                                    "width='70' height='70'/>")
    image = imported.meshes["sh3d_texture_00"][0].visual.material.image
    assert image.size == (256, 256)
    assert (textured < 80).mean() > 0.05 and (textured > 150).mean() > 0.3 and textured.std() > 25
    red, green, blue, _ = mean_colour(image)
    _, flat = floor_seen("Flat", f"floorColor='FF{red:02X}{green:02X}{blue:02X}'>")
    assert flat.std() < 10 and abs(flat.mean() - textured.mean()) < 25


def test_a_texture_many_surfaces_share_is_read_once(tmp_path, monkeypatch):
    """Walls and floors that use the same image share one decoded image and one textured part; a
    missing image is noted for every surface that names it."""
    from roomenv.scene import sh3d

    brick = "<texture attribute='rightSideTexture' name='Brick' image='5' width='20' height='20'/>"
    gone = "<texture attribute='leftSideTexture' name='Gone' image='9' width='20' height='20'/>"
    walls = "".join(f"<wall level='level0' xStart='{x0}' yStart='0' xEnd='{x1}' yEnd='0' height='250' "
                    f"thickness='10'>{brick}{gone}</wall>" for x0, x1 in ((0, 200), (200, 400)))
    home = HOME.format(extra="")
    home = home.replace(home[home.index("  <wall"):home.index("  <pieceOfFurniture")], walls + "\n")
    with zipfile.ZipFile(tmp_path / "Bricks.sh3d", "w") as archive:
        archive.writestr("Home.xml", home)
        archive.writestr("5", png([(10, 20, 30), (30, 40, 50)]))
    reads = []
    original = sh3d.Resources.read
    monkeypatch.setattr(sh3d.Resources, "read", lambda self, name: reads.append(name) or original(self, name))
    with pytest.warns(UserWarning) as caught:
        imported = import_home(tmp_path / "Bricks.sh3d", embedding=False)
    assert reads.count("5") == 1 and reads.count("9") == 1
    assert "<wall> leftSideTexture: texture image '9' not found in the resources: drawn in its colour (x2)" in \
        " ".join(str(w.message) for w in caught)
    assert imported.summary["textures"] == [{"image": "5", "tile_cm": [20.0, 20.0], "faces": 12}]


def test_a_bad_texture_tile_is_named(tmp_path):
    """A tile of no size is noted and drawn in the image's mean colour; a tile size that is not a
    number is refused, naming the element and attribute."""
    def home(width):
        room = (f"<room level='level0' name='Kitchen'><texture attribute='floorTexture' name='Oak' image='3' "
                f"width='{width}' height='70'/><point x='0' y='0'/><point x='400' y='0'/><point x='400' y='300'/>"
                "<point x='0' y='300'/></room>")
        text = HOME.format(extra="")
        with zipfile.ZipFile(tmp_path / "Tile.sh3d", "w") as archive:
            archive.writestr("Home.xml", text.replace(text[text.index("  <room"):text.index("  <wall")], room + "\n"))
            archive.writestr("3", png([(200, 100, 0), (100, 50, 0)]))
        return tmp_path / "Tile.sh3d"

    with pytest.warns(UserWarning) as caught:
        imported = import_home(home("0"), embedding=False)
    assert "<room> floorTexture '3' has a tile of 0 x 70 cm: drawn in its mean colour" in \
        " ".join(str(w.message) for w in caught)
    floor = np.asarray(imported.meshes["sh3d_floors"][0].visual.face_colors)[:, :3]
    assert {tuple(int(v) for v in c) for c in floor} == {(150, 75, 0)}
    with pytest.raises(HomeFormatError, match=r"<texture> attribute 'width' = 'wide' is not a number"):
        import_home(home("wide"), embedding=False)


def test_a_model_s_texture_is_mapped_where_it_has_texture_coordinates(tmp_path):
    """A model material with a map_Kd image and a part with texture coordinates is drawn textured, its
    faces keeping their object's id: a cube whose image is red on the left and blue on the right
    shows both colours, where its mean colour would be one purple."""
    import math

    from roomenv.sim.camera import Camera
    from roomenv.sim.simulator import Simulator

    corners = [line for line in CUBE_OBJ.splitlines() if line.startswith("v ")]
    faces = [[int(i) for i in line.split()[1:]] for line in CUBE_OBJ.splitlines() if line.startswith("f ")]
    # each side is a quad split as (a, b, c), (a, c, d): the image spans it, corner to corner
    obj = ["mtllib cube.mtl", *corners, "vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1", "usemtl painted"]
    obj += [f"f {a}/1 {b}/{2 + k % 2} {c}/{3 + k % 2}" for k, (a, b, c) in enumerate(faces)]
    home = HOME.format(extra="").replace("model='missing/fridge.obj' x='100' y='100' width='60' depth='60' height='180'",
                                         "model='0/cube.obj' x='200' y='150' width='100' depth='100' height='100'")
    path = tmp_path / "Painted.sh3d"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("Home.xml", home)
        archive.writestr("0/cube.obj", "\n".join(obj) + "\n")
        archive.writestr("0/cube.mtl", "newmtl painted\nKd 1 1 1\nmap_Kd paint.png\n")
        archive.writestr("0/paint.png", png([(255, 0, 0), (0, 0, 255)], size=8))
    imported = import_home(path, embedding=False)
    assert "sh3d_furniture" not in imported.meshes         # its one part is textured
    mesh, ids = imported.meshes["sh3d_texture_00"]
    assert len(mesh.faces) == 12 and set(ids) == {0}
    assert imported.summary["textures"] == [{"image": "0/paint.png", "faces": 12}]
    assert np.allclose(mesh.bounds, [[1.5, -2.0, 0.0], [2.5, -1.0, 1.0]])
    scene = load_scene(write_generated(imported, tmp_path / "out"))
    # the model's textured part is double-sided (a model need not be closed); the walls are not
    sides = [part.double_sided for part in load_mesh(scene).parts if part.texture is not None]
    assert sides == [True]
    assert not imported.meshes["sh3d_walls"][0].metadata.get("double_sided")
    simulator = Simulator(scene, 96, 96)
    try:   # from 1.2 m in front of the cube, looking at it
        view = simulator.renderer.render(Camera(np.array([2.0, -0.2, 1.0]), -math.pi / 2, -0.4, 90.0, 96, 96))
    finally:
        simulator.close()
    cube = view["rgb"][view["semantic"] == 0].astype(int)
    assert len(cube) > 500
    red, blue = cube[:, 0] > 2 * cube[:, 2], cube[:, 2] > 2 * cube[:, 0]
    assert red.mean() > 0.2 and blue.mean() > 0.2


def test_a_catalogue_chair_keeps_its_oak_texture(tmp_path):
    """The CC0 "oakChair" of Debian's sweethome3d-furniture (its OBJ, MTL and oak.jpg, embedded in a
    .sh3d as a home carries its models) is imported textured, every face on its object."""
    import io

    from PIL import Image

    from roomenv.scene.furniture import FURNITURE_DIR

    catalogue = FURNITURE_DIR / "BlendSwap-CC-0.sh3f"
    if not catalogue.is_file():
        pytest.skip(f"{catalogue} is absent (scripts/setup.sh installs Debian's sweethome3d-furniture)")
    home = HOME.format(extra="").replace("model='missing/fridge.obj' x='100' y='100' width='60' depth='60' height='180'",
                                         "model='0/oakChair.obj' x='200' y='150' width='45' depth='50' height='90'")
    home = home.replace("name='Fridge'", "name='Chair'")
    with zipfile.ZipFile(catalogue) as source, zipfile.ZipFile(tmp_path / "Chair.sh3d", "w") as archive:
        archive.writestr("Home.xml", home)
        for name in ("oakChair.obj", "oakChair.mtl", "oak.jpg"):
            archive.writestr(f"0/{name}", source.read(f"blendswap-cc-0/oakChair/{name}"))
        oak = source.read("blendswap-cc-0/oakChair/oak.jpg")
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # nothing is missing
        imported = import_home(tmp_path / "Chair.sh3d", embedding=False)
    textured = [(mesh, ids) for name, (mesh, ids) in imported.meshes.items() if name.startswith("sh3d_texture")]
    assert [entry["image"] for entry in imported.summary["textures"]] == ["0/oak.jpg"]
    (mesh, ids), = textured
    assert set(ids) == {0} and len(mesh.faces) > 20_000 and "sh3d_furniture" not in imported.meshes
    assert mesh.visual.material.image.tobytes() == Image.open(io.BytesIO(oak)).convert("RGB").tobytes()
    assert np.allclose(mesh.bounds[1] - mesh.bounds[0], [0.45, 0.50, 0.90], atol=1e-6)
    assert imported.scene.objects[0].nyu_class == "chair"


def cube_home(tmp_path, piece_xml: str, obj: str = CUBE_OBJ, files=None):
    """A .sh3d holding HOME with its fridge replaced by a 1 m cube model (``piece_xml``: the
    attributes and children after its size), the model and ``files`` (name -> bytes)."""
    home = HOME.format(extra="").replace(
        "model='missing/fridge.obj' x='100' y='100' width='60' depth='60' height='180'/>",
        f"model='0/cube.obj' x='200' y='150' width='100' depth='100' height='100'{piece_xml}")
    path = tmp_path / "Cube.sh3d"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("Home.xml", home)
        archive.writestr("0/cube.obj", obj)
        archive.writestr("0/cube.mtl", "newmtl red\nKd 1 0 0\nnewmtl glass\nKd 0 1 0\n")
        for name, data in (files or {}).items():
            archive.writestr(name, data)
    return path


def halves_png(top, bottom) -> bytes:
    """An 8 x 8 PNG, its upper half ``top`` and its lower half ``bottom``."""
    import io

    from PIL import Image

    pixels = np.zeros((8, 8, 3), np.uint8)
    pixels[:4], pixels[4:] = top, bottom
    buffer = io.BytesIO()
    Image.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


def test_a_piece_s_own_texture_is_laid_on_its_front_and_over_its_top(tmp_path):
    """A texture set on a piece ("Modify furniture > Texture") covers its model as Sweet Home 3D
    lays it: across the piece's width and up its front, running on over its top, in tiles of the
    texture's cm. A cube of 1 m in a 1 m tile whose image is red above blue shows red above blue on
    its front and, seen from above, blue at the front and red at the back; its faces keep its id."""
    import math

    from roomenv.sim.camera import Camera
    from roomenv.sim.simulator import Simulator

    path = cube_home(tmp_path, "><texture name='Paint' image='5' width='100' height='100'/></pieceOfFurniture>",
                     files={"5": halves_png((255, 0, 0), (0, 0, 255))})
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # nothing is noted
        imported = import_home(path, embedding=False)
    assert "sh3d_furniture" not in imported.meshes
    assert imported.summary["textures"] == [{"image": "5", "tile_cm": [100.0, 100.0], "faces": 12}]
    mesh, ids = imported.meshes["sh3d_texture_00"]
    assert set(ids) == {0}
    # the front (plan y 200 cm, world y -2) runs up the tile; the top goes on from there to the back
    uv, vertices = np.asarray(mesh.visual.uv), np.asarray(mesh.vertices)
    np.testing.assert_allclose(uv[:, 0], vertices[:, 0] - 1.5, atol=1e-6)
    np.testing.assert_allclose(-uv[:, 1], vertices[:, 2] + (vertices[:, 1] + 2.0), atol=1e-6)
    simulator = Simulator(load_scene(write_generated(imported, tmp_path / "out")), 96, 96)
    try:
        front = simulator.renderer.render(Camera(np.array([2.0, -2.9, 0.5]), math.pi / 2, 0.0, 90.0, 96, 96))
        above = simulator.renderer.render(Camera(np.array([2.0, -1.5, 2.2]), math.pi / 2, 0.01 - math.pi / 2,
                                                 90.0, 96, 96))
    finally:
        simulator.close()
    column = front["rgb"][:, 48].astype(int)
    cube = np.flatnonzero(front["semantic"][:, 48] == 0)
    sixth = len(cube) // 6   # the quarter and three quarters of the face, away from its edges' filtering
    upper, lower = column[cube[sixth:2 * sixth]], column[cube[4 * sixth:5 * sixth]]
    assert (upper[:, 0] > 3 * upper[:, 2]).all() and (lower[:, 2] > 3 * lower[:, 0]).all()
    column = above["rgb"][:, 48].astype(int)   # image rows run from the back (top) to the front
    cube = np.flatnonzero(above["semantic"][:, 48] == 0)
    sixth = len(cube) // 6
    back, near_front = column[cube[sixth:2 * sixth]], column[cube[4 * sixth:5 * sixth]]
    assert (back[:, 0] > 3 * back[:, 2]).all() and (near_front[:, 2] > 3 * near_front[:, 0]).all()


def test_a_material_s_texture_and_what_a_piece_s_texture_leaves_alone(tmp_path):
    """A <material>'s texture maps its model's texture coordinates turned by its angle (a part without
    them gets generated ones); window panes keep their own material under a piece's texture; the
    piece's colour wins over its texture; a missing image is noted and the model's colours drawn."""
    import math

    corners = [line for line in CUBE_OBJ.splitlines() if line.startswith("v ")]
    faces = [line for line in CUBE_OBJ.splitlines() if line.startswith("f ")]
    with_uv = "\n".join(["mtllib cube.mtl", *corners, "vt 0.25 0", "usemtl red",
                          *[" ".join(f"{i}/1" for i in face.split()[1:]).join(["f ", ""]) for face in faces]]) + "\n"
    tile = {"5": halves_png((255, 0, 0), (0, 0, 255))}
    material = ("><material name='red'><texture name='Paint' image='5' width='50' height='50' angle='{angle}'/>"
                "</material></pieceOfFurniture>")
    turned = import_home(cube_home(tmp_path, material.format(angle=math.pi / 2), with_uv, tile), embedding=False)
    mesh, ids = turned.meshes["sh3d_texture_00"]
    np.testing.assert_allclose(mesh.visual.uv, [[0.0, -0.25]] * len(mesh.vertices), atol=1e-6)   # (0.25, 0) turned
    plain = import_home(cube_home(tmp_path, material.format(angle=0), files=tile), embedding=False)
    mesh, _ = plain.meshes["sh3d_texture_00"]
    assert np.asarray(mesh.visual.uv).max() == pytest.approx(2.0)   # 1 m in 50 cm tiles, no model coordinates

    pane = CUBE_OBJ.replace("usemtl red\nf 1 2 3\nf 1 3 4\n", "g sweethome3d_window_pane_1\nusemtl glass\n"
                            "f 1 2 3\nf 1 3 4\ng body\nusemtl red\n")
    texture = "><texture name='Paint' image='5' width='100' height='100'/></pieceOfFurniture>"
    window = import_home(cube_home(tmp_path, texture, pane, tile), embedding=False)
    mesh, ids = window.meshes["sh3d_texture_00"]
    assert len(mesh.faces) == 10
    glass, glass_ids = window.meshes["sh3d_furniture"]
    assert len(glass.faces) == 2 and set(glass_ids) == {0}
    assert {tuple(c) for c in glass.visual.vertex_colors[:, :3]} == {(0, 255, 0)}

    coloured = import_home(cube_home(tmp_path, " color='FF00FF00'" + texture, files=tile), embedding=False)
    assert "sh3d_texture_00" not in coloured.meshes and coloured.summary["textures"] == []
    with pytest.warns(UserWarning, match=r"piece 'Fridge''s texture: texture image '5' not found in the "
                                         r"resources: drawn in its colour"):
        missing = import_home(cube_home(tmp_path, texture), embedding=False)
    mesh, _ = missing.meshes["sh3d_furniture"]
    assert {tuple(c) for c in mesh.visual.vertex_colors[:, :3]} == {(255, 0, 0)}


def home_with_walls(tmp_path, walls: str):
    """HOME's Home.xml with its one wall replaced by ``walls`` (XML elements)."""
    path = tmp_path / "Home.xml"
    path.write_text(HOME.format(extra="").replace(
        "<wall level='level0' xStart='0' yStart='0' xEnd='400' yEnd='0' height='250' thickness='10'/>", walls))
    return path


def test_each_side_of_a_wall_has_its_own_colour(tmp_path):
    """Sweet Home 3D's left side is on the left walking from (xStart, yStart) to (xEnd, yEnd) in the
    plan, whose y points down: the Kitchen (plan y 0..300) lies to the right of the wall along y = 0."""
    walls = ("<wall level='level0' xStart='0' yStart='0' xEnd='400' yEnd='0' height='250' thickness='10' "
             "leftSideColor='FFFF0000' rightSideColor='FF0000FF'/>"
             "<wall level='level0' xStart='400' yStart='300' xEnd='0' yEnd='300' height='250' thickness='10' "
             "rightSideColor='FF00FF00'/>")
    path = home_with_walls(tmp_path, walls)
    with pytest.warns(UserWarning):   # the fridge's model is missing
        imported = import_home(path, tmp_path, embedding=False)
    mesh, _ = imported.meshes["sh3d_walls"]
    colours = np.asarray(mesh.visual.face_colors)[:, :3]
    normals, centres = mesh.face_normals, mesh.triangles_center
    north = centres[:, 1] > -1.5                      # the first wall, at world y = 0 (plan y = 0)

    def seen(wall, facing_y):
        return {tuple(int(v) for v in c) for c in colours[wall & (normals[:, 1] * facing_y > 0.9)]}

    assert seen(north, -1) == {(0, 0, 255)}          # into the kitchen: its right side
    assert seen(north, +1) == {(255, 0, 0)}          # away from it: its left side
    assert seen(~north, +1) == {(0, 255, 0)}         # the second wall runs the other way: the kitchen is on its right
    assert seen(~north, -1) == {(235, 232, 225)}     # its left side has no colour: the default


def test_baseboards_stand_against_their_side_of_the_wall_and_stop_at_doors(tmp_path):
    """A 7 cm x 1 cm strip against each side with a <baseboard>, in its colour or else the wall
    side's; a door at the floor cuts it, a window above it does not."""
    wall = ("<wall level='level0' xStart='0' yStart='0' xEnd='400' yEnd='0' height='250' thickness='10' "
            "leftSideColor='FFFF0000' rightSideColor='FF0000FF'>"
            "<baseboard attribute='leftSideBaseboard' thickness='1.0' height='7.0' color='FF102030'/>"
            "<baseboard attribute='rightSideBaseboard' thickness='2.0' height='10.0'/></wall>"
            "<doorOrWindow level='level0' name='Door' x='100' y='0' width='80' depth='10' height='200'/>"
            "<doorOrWindow level='level0' name='Window' x='300' y='0' width='60' depth='10' height='100' "
            "elevation='90'/>")
    path = home_with_walls(tmp_path, wall)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # models not found: drawn as boxes
        mesh, _ = import_home(path, tmp_path, embedding=False).meshes["sh3d_walls"]
    colours = np.asarray(mesh.visual.face_colors)[:, :3]
    board = {"left": (colours == (16, 32, 48)).all(axis=1), "right": np.zeros(len(colours), bool)}
    low = mesh.triangles_center[:, 2] < 0.10 + 1e-6
    # the right board has the right side's colour: it is the blue geometry standing out past the wall's face
    board["right"] = (colours == (0, 0, 255)).all(axis=1) & (mesh.triangles_center[:, 1] < -0.05 - 1e-6)
    left_vertices = mesh.triangles[board["left"]].reshape(-1, 3)
    right_vertices = mesh.triangles[board["right"]].reshape(-1, 3)
    # plan y = 0 is world y = 0; the wall's left side (walking +x in the plan, y down) is world +y
    assert left_vertices[:, 1].min() == pytest.approx(0.05) and left_vertices[:, 1].max() == pytest.approx(0.06)
    assert right_vertices[:, 1].max() == pytest.approx(-0.05) and right_vertices[:, 1].min() == pytest.approx(-0.07)
    assert left_vertices[:, 2].max() == pytest.approx(0.07) and right_vertices[:, 2].max() == pytest.approx(0.10)
    assert low[board["left"]].all() and low[board["right"]].all()
    for faces in board.values():
        pieces = mesh.submesh([np.flatnonzero(faces)], append=True).split(only_watertight=False)
        spans = sorted((round(p.bounds[0, 0], 3), round(p.bounds[1, 0], 3)) for p in pieces)
        assert spans == [(0.0, 0.6), (1.4, 4.0)]    # the door (x 0.6 .. 1.4 m) cuts it; under the window it runs on


def test_the_examples_furniture_has_its_materials_colours(studio):
    _, home, _ = studio
    mesh, _ = home.meshes["sh3d_furniture"]
    colours = np.asarray(mesh.visual.face_colors)[:, :3]
    grey = (colours == 160).all(axis=1)
    assert grey.mean() < 0.01                      # 97.7% of the Studio's furniture faces before the defaults
    assert len({tuple(c) for c in colours}) > 20


def test_import_every_debian_example(jar, tmp_path, capsys):
    assert main(["houses", "import-sh3d-examples", "--out", str(tmp_path), "--no-embedding"]) == 0
    out = capsys.readouterr().out
    assert "imported 9 example home(s)" in out
    scenes = sorted(p for p in tmp_path.iterdir() if p.is_dir())
    assert len(scenes) == 9
    labelled = sum(len(load_scene(p).labelled_rooms()) for p in scenes)
    assert labelled >= 50


def lamp_home(tmp_path, power: str):
    """HOME (a 4 x 3 m kitchen, one wall) with its fridge replaced by a 20 cm lamp (a <light>) of
    ``power`` hanging 1.5 m up in the middle of the room."""
    home = HOME.format(extra="").replace(
        "<pieceOfFurniture level='level0' name='Fridge' model='missing/fridge.obj' x='100' y='100' width='60' depth='60' height='180'/>",
        f"<light level='level0' name='Lamp' model='0/cube.obj' x='200' y='150' elevation='150' width='20' depth='20' "
        f"height='20' power='{power}'/>")
    path = tmp_path / f"Lamp{power}.sh3d"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("Home.xml", home)
        archive.writestr("0/cube.obj", CUBE_OBJ)
        archive.writestr("0/cube.mtl", "newmtl red\nKd 1 1 1\n")
    return path


def test_a_home_is_baked_with_its_own_lights_by_their_power(tmp_path, monkeypatch):
    """With the bake on (the default outside the test suite) an imported home gets the generated
    houses' light: its <light> pieces by their power (Sweet Home 3D's 0.5 = a generated lamp), a
    ceiling lamp in its room, every triangle split to 0.4 m; the floor is brighter under a lamp of
    power 1 than of power 0. With the bake off, nothing is baked."""
    from roomenv.scene.light_bake import LIGHT_CELL, POWER, light_path

    monkeypatch.setenv("ROOMENV_BAKE_LIGHT", "1")
    floors = {}
    for power in ("0", "1"):
        home = import_home(lamp_home(tmp_path, power), embedding=False)
        assert sorted(round(light.power, 6) for light in home.lights) == \
            sorted([POWER["ceiling"], round(POWER["lamp"] * float(power) / 0.5, 6)])
        for mesh, _ in home.meshes.values():
            corners = np.asarray(mesh.vertices)[np.asarray(mesh.faces)]
            assert np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max() <= LIGHT_CELL + 1e-9
        directory = write_generated(home, tmp_path / f"out{power}")
        light = np.load(light_path(directory / f"{home.scene.id}.glb"))
        floor = home.meshes["sh3d_floors"][0]
        offset = sum(len(m.vertices) for name, (m, _) in home.meshes.items() if name in ("sh3d_walls",))
        floors[power] = light[offset:offset + len(floor.vertices)].astype(float).sum(axis=1)
        clear_of_the_wall = np.asarray(floor.vertices)[:, 1] < -0.1   # plan y 0 is the wall's; world y = -plan y
        assert clear_of_the_wall.sum() > 20 and floors[power][clear_of_the_wall].min() > 0.05   # lit from above
    assert floors["1"].mean() > floors["0"].mean() * 1.05
    monkeypatch.setenv("ROOMENV_BAKE_LIGHT", "0")
    home = import_home(lamp_home(tmp_path, "1"), embedding=False)
    assert home.lights is None
    assert not light_path(write_generated(home, tmp_path / "unlit") / f"{home.scene.id}.glb").exists()


def test_a_light_s_bad_power_is_named_and_one_out_of_range_taken_to_the_range(tmp_path, monkeypatch):
    monkeypatch.setenv("ROOMENV_BAKE_LIGHT", "1")
    with pytest.raises(HomeFormatError, match=r"<light> attribute 'power' = 'bright' is not a number"):
        import_home(lamp_home(tmp_path, "bright"), embedding=False)
    with pytest.warns(UserWarning, match=r"<light> 'Lamp' has power 3 \(Sweet Home 3D's is 0-1\): taken as 1"):
        home = import_home(lamp_home(tmp_path, "3"), embedding=False)
    assert max(light.power for light in home.lights if light.radius == 0.1) == pytest.approx(1.4)


def test_a_home_s_meshes_are_split_within_one_budget_together(monkeypatch):
    """Two huge floors: the second gets what the first left of the budget, not a budget of its own."""
    import trimesh

    from roomenv.scene.sh3d import home

    monkeypatch.setattr(home, "MAX_SPLIT_TRIANGLES", 1000)
    floors = {}
    for name in ("a", "b"):
        floor = trimesh.Trimesh([[0, 0, 0], [5000, 0, 0], [5000, 5000, 0], [0, 5000, 0]], [[0, 1, 2], [0, 2, 3]],
                                process=False)
        floor.visual = trimesh.visual.TextureVisuals(uv=np.zeros((4, 2)))
        floors[name] = (floor, np.array([1, 2]))
    with pytest.warns(UserWarning, match="would pass"):
        split = home._split_for_bake(floors)
    assert [len(mesh.faces) for mesh, _ in split.values()] == [512, 128]
