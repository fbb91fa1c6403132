"""Where an imported Sweet Home 3D piece's geometry lands, worked out by hand from Sweet Home 3D's
conventions rather than read back from the importer.

Sweet Home 3D: plan units are centimetres, plan y points down (south); a piece's ``x``, ``y`` is the
centre of its footprint, ``width`` runs along the model's x, ``depth`` along the model's z (its
front, +z, faces south at angle 0) and ``height`` along the model's y (up). ``angle`` turns the
piece clockwise on the plan (radians): east turns to south. ``modelMirrored`` mirrors the model
along its width. roomenv's world: x = plan x, y = -plan y, z up, in metres.

The model: a 2 x 1 x 1 block with a post on its right-front corner, 1 unit taller, so the post's
place says how the piece was turned. Fitted to width 200 cm, depth 100 cm, height 200 cm (scale 1 m
per unit), the post's centre is 0.9 m right of the footprint's centre and 0.4 m in front of it.
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from roomenv.scene.sh3d import import_home


def box(lo, hi, first: int) -> tuple[list[str], list[str]]:
    """OBJ vertex and face lines of an axis-aligned box, its vertices numbered from ``first``."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    corners = [(x, y, z) for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [f"f {first + a} {first + b} {first + c}" for q in quads for a, b, c in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]
    return [f"v {x} {y} {z}" for x, y, z in corners], faces


def post_model() -> str:
    block_v, block_f = box((0, 0, 0), (2, 1, 1), 1)
    post_v, post_f = box((1.8, 1, 0.8), (2, 2, 1), 9)
    return "\n".join(["mtllib post.mtl", "usemtl grey", *block_v, *post_v, *block_f, *post_f]) + "\n"


ROOM = "<room level='{level}' name='Bedroom'><point x='0' y='0'/><point x='600' y='0'/><point x='600' y='500'/><point x='0' y='500'/></room>"


def home_with(piece: str, levels: str = "", rooms: str | None = None) -> str:
    levels = levels or "<level id='level0' name='Ground' elevation='0.0' floorThickness='12.0' height='250.0'/>"
    rooms = rooms if rooms is not None else ROOM.format(level="level0")
    return (f"<?xml version='1.0'?>\n<home version='5500' wallHeight='250.0'>\n  {levels}\n  {rooms}\n"
            f"  {piece}\n</home>\n")


def import_piece(tmp_path, piece: str, **home):
    path = tmp_path / "Posts.sh3d"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("Home.xml", home_with(piece, **home))
        archive.writestr("0/post.obj", post_model())
        archive.writestr("0/post.mtl", "newmtl grey\nKd 0.5 0.5 0.5\n")
    return import_home(path, embedding=False)


def post_centre(imported) -> np.ndarray:
    """The xy centre of the post: the furniture vertices more than 1 m above the piece's foot."""
    mesh, _ = imported.meshes["sh3d_furniture"]
    vertices = np.asarray(mesh.vertices)
    top = vertices[vertices[:, 2] > vertices[:, 2].min() + 1.0 + 1e-6]
    return (top[:, :2].min(0) + top[:, :2].max(0)) / 2


PIECE = ("<pieceOfFurniture level='level0' name='Bed' model='0/post.obj' x='300' y='200' width='200' depth='100' "
         "height='200' {extra}/>")


@pytest.mark.parametrize("extra, expected", [
    ("", (3.0 + 0.9, -(2.0 + 0.4))),                       # right = east (+x), front = south (-y in the world)
    (f"angle='{np.pi / 2}'", (3.0 - 0.4, -(2.0 + 0.9))),   # turned clockwise: right = south, front = west
    (f"angle='{np.pi}'", (3.0 - 0.9, -(2.0 - 0.4))),       # half a turn: right = west, front = north
    ("modelMirrored='true'", (3.0 - 0.9, -(2.0 + 0.4))),   # mirrored along its width: the post on the left
    (f"angle='{np.pi / 2}' modelMirrored='true'", (3.0 - 0.4, -(2.0 - 0.9))),   # mirrored, then turned
])
def test_a_turned_or_mirrored_piece_lands_where_sweet_home_3d_draws_it(tmp_path, extra, expected):
    imported = import_piece(tmp_path, PIECE.format(extra=extra))
    np.testing.assert_allclose(post_centre(imported), expected, atol=1e-6)
    mesh, _ = imported.meshes["sh3d_furniture"]
    lo, hi = mesh.bounds
    assert hi[2] - lo[2] == pytest.approx(2.0) and lo[2] == pytest.approx(0.0)   # height, on the floor


def test_a_piece_on_the_upper_of_two_levels_with_one_polygon_is_in_the_upper_room(tmp_path):
    levels = ("<level id='level0' name='Ground' elevation='0.0' floorThickness='12.0' height='250.0'/>"
              "<level id='level1' name='Upper' elevation='300.0' floorThickness='12.0' height='250.0'/>")
    rooms = ROOM.format(level="level0") + ROOM.format(level="level1")
    imported = import_piece(tmp_path, PIECE.format(extra="").replace("level='level0'", "level='level1'"),
                            levels=levels, rooms=rooms)
    upper = [room for room in imported.scene.rooms if room.level_id == 1]
    assert len(upper) == 1 and len(imported.scene.rooms) == 2
    (piece,) = imported.scene.objects
    assert piece.room_id == upper[0].id
    mesh, _ = imported.meshes["sh3d_furniture"]
    assert mesh.bounds[0][2] == pytest.approx(3.0)   # at the upper level's elevation
    np.testing.assert_allclose(post_centre(imported), (3.9, -2.4), atol=1e-6)
