"""The generated houses' surface materials (roomenv/scene/materials.py): miniworld's photographs at
their real size, paints tinted from them, wainscots to their height, and the textures' licences in
each scene's metadata."""

import importlib.util
import json

import numpy as np
import pytest
from PIL import Image

from roomenv.errors import RoomenvError
from roomenv.scene import materials
from roomenv.scene.mp3d import write_generated
from roomenv.scene.procedural import generate_house

if importlib.util.find_spec("miniworld") is None:   # found, never imported (it opens a display)
    pytest.skip("the surface textures come from miniworld", allow_module_level=True)


@pytest.fixture(scope="module")
def houses():
    return [generate_house(seed) for seed in range(6)]


def _photograph(stem: str) -> np.ndarray:
    with Image.open(materials.miniworld_textures() / f"{stem}.png") as image:
        return np.asarray(image.convert("RGB").resize((materials.TEXTURE_PIXELS,) * 2, Image.LANCZOS), dtype=np.float64)


def test_an_untinted_material_is_miniworld_s_photograph_itself():
    np.testing.assert_array_equal(np.asarray(materials.texture("tiles_checker")), _photograph("floor_tiles_bw_1"))
    np.testing.assert_array_equal(np.asarray(materials.texture("wood_planks")), _photograph("wood_planks_1"))


def test_a_paint_is_its_colour_with_the_photograph_s_variation():
    paint = np.asarray(materials.texture("paint_sage"), dtype=np.float64)
    np.testing.assert_allclose(paint.reshape(-1, 3).mean(axis=0), (190, 205, 180), atol=1.5)
    brightness = _photograph("drywall_1").mean(axis=2).ravel()
    assert np.corrcoef(paint[..., 1].ravel(), brightness)[0, 1] > 0.99
    assert paint[..., 1].std() > 1.0   # the wall is not one flat colour


def test_every_material_s_image_is_there_and_square():
    for name, material in materials.MATERIALS.items():
        image = materials.texture(name)
        assert image.size == (materials.TEXTURE_PIXELS,) * 2 and image.mode == "RGB", name
        assert material.scale > 0.2, name
        if material.image not in materials.DRAWN:
            assert (materials.miniworld_textures() / f"{material.image}.png").is_file(), name


def test_the_drawn_wallpaper_repeats_with_its_stripes():
    stripes = np.asarray(materials.texture("wallpaper_stripes"), dtype=np.float64)[..., 0]
    n = materials.TEXTURE_PIXELS
    columns = stripes.mean(axis=0)
    assert np.allclose(stripes, columns[None, :])                 # stripes run up the wall
    assert abs(columns[n // 8] - columns[3 * n // 8]) > 5         # two shades a repeat
    assert columns[0] < columns[n // 8] - 15                      # a thin dark line between


def test_floors_are_textured_at_their_real_size(houses):
    """One repeat of a floor's texture per its scale in metres, in both directions: a room's 30 cm
    white tiles repeat every 1.2 m (four tiles an image)."""
    checked = 0
    for house in houses:
        for name, (mesh, ids) in house.meshes.items():
            if name not in materials.FLOORS:
                continue
            v, uv = np.asarray(mesh.vertices), np.asarray(mesh.visual.uv)
            horizontal = np.abs(np.asarray(mesh.face_normals)[:, 2]) > 0.99
            corners = np.asarray(mesh.faces)[horizontal].ravel()
            scale = materials.texture_scale(name)
            np.testing.assert_allclose(uv[corners], v[corners][:, :2] / scale, atol=1e-4)
            checked += 1
    assert checked >= 6
    assert materials.texture_scale("tiles_white") == pytest.approx(4 * 0.3)


def test_a_wainscot_covers_its_room_s_walls_to_its_height(houses):
    """A wall with a wainscot is one object drawn in two materials: below WAINSCOT_HEIGHT the
    wainscot's, above it the wall's."""
    seen = 0
    for house in houses:
        scene = house.scene
        for room in scene.rooms:
            wall = next(o for o in scene.objects if o.room_id == room.id and o.raw_category == "wall")
            parts = {name: np.asarray(mesh.vertices)[np.asarray(mesh.faces)[ids == wall.id]]
                     for name, (mesh, ids) in house.meshes.items() if (ids == wall.id).any()}
            if len(parts) == 1:
                continue
            assert len(parts) == 2, parts.keys()
            (low_name, low), (high_name, high) = sorted(parts.items(), key=lambda kv: kv[1][..., 2].min())
            assert low_name in materials.WAINSCOTS
            top = room.box.lo[2] + materials.WAINSCOT_HEIGHT
            assert low[..., 2].max() == pytest.approx(top, abs=1e-4)
            assert high[..., 2].min() == pytest.approx(top, abs=1e-4)
            assert low[..., 2].min() < room.box.lo[2]        # from the floor (through its slab)
            seen += 1
    assert seen >= 1


def test_textures_and_their_licences_travel_into_the_metadata(houses, tmp_path):
    for house in houses:
        used = {materials.MATERIALS[name].image for name in house.meshes if name in materials.MATERIALS}
        photographs = sorted([f"{stem}.png" for stem in used if stem not in materials.DRAWN]
                             + list({f"portraits/{mesh.metadata['painting']}" for name, (mesh, _) in house.meshes.items()
                                     if name.startswith("picture_")}))
        models = sorted(mesh.metadata["texture"] for name, (mesh, _) in house.meshes.items()
                        if name.startswith("model_texture_"))
        assert models, "every test house has furniture drawn with its own textures"
        listed = house.scene.metadata["textures"]
        assert [entry["texture"] for entry in listed] == sorted(photographs + models)
        for entry in listed:
            if entry["texture"] in models:   # a furniture model's image: its catalogue's licence
                collection = entry["texture"].split("/")[0]
                licence = {"BlendSwap-CC-0": "CC0-1.0", "BlendSwap-CC-BY": "CC-BY-3.0", "KatorLegaz": "CC-BY-3.0-US",
                           "Scopia": "CC-BY-3.0"}[collection]
                assert (entry["package"], entry["license"]) == ("sweethome3d-furniture", licence)
            else:
                assert (entry["package"], entry["license"]) == ("miniworld", "Apache-2.0")
    written = write_generated(houses[0], tmp_path)
    metadata = json.loads((written / f"{written.name}_roomenv.json").read_text())
    assert metadata["textures"] == houses[0].scene.metadata["textures"] and metadata["textures"]


def test_without_miniworld_the_error_says_what_to_install(monkeypatch):
    monkeypatch.setattr(materials.importlib.util, "find_spec", lambda name: None)
    materials.texture.cache_clear()
    try:
        with pytest.raises(RoomenvError, match="pip install miniworld"):
            materials.texture("marble")
    finally:
        monkeypatch.undo()
        materials.texture.cache_clear()


def test_every_picture_shows_a_painting_upright_over_its_front(houses):
    """A generated picture is its own textured part: one of miniworld's paintings, cropped to the
    frame's shape, its top row at the frame's top edge and its left column at the left as one faces
    the picture (the front faces the room, local -y)."""
    seen = 0
    for house in houses:
        scene = house.scene
        for name, (mesh, ids) in house.meshes.items():
            if not name.startswith("picture_"):
                continue
            obj = scene.objects[int(ids[0])]
            assert obj.nyu_class == "picture" and (ids == obj.id).all()
            image = mesh.visual.material.image
            painting = mesh.metadata["painting"]
            assert painting in materials.paintings()
            v, uv = np.asarray(mesh.vertices), np.asarray(mesh.visual.uv)
            top = v[:, 2] > v[:, 2].max() - 1e-6
            assert np.allclose(uv[top, 1], 0.0) and np.allclose(uv[~top, 1], 1.0)
            # facing the picture (looking along -front), the viewer's right is front x up
            front = -np.asarray(obj.obb.axis1)        # the local -y axis, in the world
            right = np.cross(-front, [0.0, 0.0, 1.0])
            along = v @ right
            np.testing.assert_allclose(uv[:, 0], (along - along.min()) / np.ptp(along), atol=1e-6)
            assert image.size == (materials.TEXTURE_PIXELS,) * 2
            seen += 1
    assert seen >= 6
    listed = {e["texture"] for h in houses for e in h.scene.metadata["textures"]}
    shown = {f"portraits/{m.metadata['painting']}" for h in houses for n, (m, _) in h.meshes.items()
             if n.startswith("picture_")}
    assert shown <= listed


def test_a_painting_is_cropped_to_its_frame_about_its_middle(tmp_path, monkeypatch):
    folder = tmp_path / "textures" / materials.PAINTINGS
    folder.mkdir(parents=True)
    pixels = np.zeros((100, 200, 3), np.uint8)
    pixels[:, :50] = (255, 0, 0)      # a red left quarter, a blue right quarter: cropped away
    pixels[:, 150:] = (0, 0, 255)
    pixels[:, 50:150] = (0, 255, 0)
    Image.fromarray(pixels).save(folder / "wide.png")
    monkeypatch.setattr(materials, "miniworld_textures", lambda: tmp_path / "textures")
    materials.painting.cache_clear()
    try:
        square = np.asarray(materials.painting("wide.png", 1.0), dtype=np.int64)
    finally:
        materials.painting.cache_clear()
    assert square[..., 1].min() > 200 and square[..., 0].max() < 40 and square[..., 2].max() < 40


def test_a_texture_is_written_losslessly_into_the_glb(tmp_path):
    """write_glb encodes textures as PNG at a fast zlib level: the pixels read back are the same."""
    from roomenv.scene.mesh import MeshPart, read_glb, write_glb

    image = materials.texture("marble")
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
    part = MeshPart(square, np.array([[0, 1, 2], [0, 2, 3]], np.int32), np.zeros(2, np.int32), name="marble",
                    uv=square[:, :2].copy(), texture=image)
    write_glb(tmp_path / "a.glb", [part])
    (back,) = read_glb(tmp_path / "a.glb")
    np.testing.assert_array_equal(np.asarray(back.texture), np.asarray(image))
