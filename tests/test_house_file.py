import numpy as np
import pytest

from roomenv.scene.house_file import HouseFormatError, read_house, write_house

REGIONS = ["bedroom", "bathroom", "bathroom", "bathroom", "television room", "dining room", "lobby",
           "living room", "family room", "kitchen"]

GOOD = """ASCII 1.1
H  -  -  0 0 4 1 0 2 2 2 1 1  0 0 0 0 0  0 0 0  6 3 3  0 0 0 0 0
L  0  2  -  3 1.5 1.5  0 0 0  6 3 3  0 0 0 0 0
R  0 0  0 0  k  1.5 1.5 0  0 0 0  3 3 2.5  2.5  0 0 0 0
R  1 0  0 0  b  4.5 1.5 0  3 0 0  6 3 2.5  2.5  0 0 0 0
P  0 0 1 door  2.9 1 0  3.1 2 2.1  0 0 0 0
S  0 0  0  F  1.5 1.5 0  0 0 1  0 0 0  3 3 0  0 0 0 0 0
V  0 0  F  0 0 0  0 0 1  0 0 0
V  1 0  F  3 0 0  0 0 1  0 0 0
V  2 0  F  3 3 0  0 0 1  0 0 0
V  3 0  F  0 3 0  0 0 1  0 0 0
C  0  87 refrigerator  37 appliances  0 0 0 0 0
C  1  26 bed  11 bed  0 0 0 0 0
O  0 0 0  1 1 0.9  1 0 0  0 1 0  0.4 0.4 0.9  0 0 0 0 0 0 0 0
O  1 1 1  4.5 1.5 0.4  1 0 0  0 1 0  1 0.8 0.4  0 0 0 0 0 0 0 0
"""


def write(tmp_path, text, name="bad.house"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_real_house_regions_and_objects(real_house):
    scene = read_house(real_house)
    assert len(scene.rooms) == 10
    assert len(scene.objects) == 187
    assert [r.label for r in scene.rooms] == REGIONS
    assert [r.region_code for r in scene.rooms] == ["b", "a", "t", "a", "v", "d", "e", "l", "f", "k"]
    assert scene.room_object_labels(9, "mpcat40") == [
        "appliance", "cabinet", "counter", "shelving", "sink", "stool"]
    assert scene.room_object_labels(2, "nyuClass") == ["door", "lamp", "toilet", "toilet paper"]
    assert "bed" in scene.room_object_labels(0, "nyuClass")
    assert all(len(r.floor_polygon) >= 3 for r in scene.rooms)
    walls = [o for o in scene.objects if o.raw_category == "wall"]
    assert walls and all(o.nyu_class is None and o.mpcat40 is None for o in walls)


def test_real_house_round_trip(real_house):
    scene = read_house(real_house)
    text = write_house(scene)
    again = read_house("copy.house", text=text)
    assert write_house(again) == text
    assert [(r.id, r.label, r.box) for r in again.rooms] == [(r.id, r.label, r.box) for r in scene.rooms]
    assert [(o.id, o.room_id, o.nyu_class, o.mpcat40, o.obb) for o in again.objects] == \
        [(o.id, o.room_id, o.nyu_class, o.mpcat40, o.obb) for o in scene.objects]


def test_small_house_parses(tmp_path):
    scene = read_house(write(tmp_path, GOOD, "good.house"))
    assert [r.label for r in scene.rooms] == ["kitchen", "bedroom"]
    assert [(o.nyu_class, o.mpcat40) for o in scene.objects] == [("refrigerator", "appliance"), ("bed", "bed")]
    assert scene.portals[0].room0 == 0 and scene.portals[0].room1 == 1
    np.testing.assert_allclose(scene.rooms[0].floor_polygon, [[0, 0], [3, 0], [3, 3], [0, 3]])


def test_object_outside_its_region_is_reassigned(tmp_path):
    text = GOOD.replace("O  1 1 1  4.5 1.5 0.4", "O  1 0 1  4.5 1.5 0.4")  # bed in region 1's box, says 0
    scene = read_house(write(tmp_path, text, "moved.house"))
    assert scene.objects[1].room_id == 1
    assert scene.metadata["reassigned_objects"] == 1
    assert scene.room_object_labels(1, "nyuClass") == ["bed"]


BAD_CASES = [
    # (description, transform of GOOD, expected message parts)
    ("truncated line", lambda t: t.replace("0.4 0.4 0.9  0 0 0 0 0 0 0 0", "0.4"),
     ["bad.house:14", "O line has 13 fields, expected 23", "truncated"]),
    ("extra field", lambda t: t.replace("C  0  87 refrigerator  37 appliances  0 0 0 0 0",
                                        "C  0  87 fridge unit  37 appliances  0 0 0 0 0"),
     ["bad.house:12", "C line has 11 fields, expected 10"]),
    ("not a number", lambda t: t.replace("R  1 0  0 0  b  4.5", "R  1 0  0 0  b  4,5"),
     ["bad.house:5", "R line", "field 'px' is not a number: '4,5'"]),
    ("not an integer", lambda t: t.replace("O  0 0 0  1 1 0.9", "O  0 x 0  1 1 0.9"),
     ["bad.house:14", "field 'region_index' is not an integer: 'x'"]),
    ("object region nowhere", lambda t: t.replace("O  0 0 0  1 1 0.9", "O  0 7 0  1 1 0.9"),
     ["bad.house:14", "field 'region_index' = 7 points nowhere"]),
    ("object category nowhere", lambda t: t.replace("O  1 1 1  4.5", "O  1 1 5  4.5"),
     ["bad.house:15", "field 'category_index' = 5 points nowhere"]),
    ("region level nowhere", lambda t: t.replace("R  1 0  0 0  b", "R  1 3  0 0  b"),
     ["bad.house:5", "field 'level_index' = 3 points nowhere"]),
    ("category mapping nowhere", lambda t: t.replace("C  1  26 bed", "C  1  99999 bed"),
     ["bad.house:13", "field 'label_id' = 99999 points nowhere"]),
    ("vertex surface nowhere", lambda t: t.replace("V  3 0  F", "V  3 4  F"),
     ["bad.house:11", "field 'surface_index' = 4 points nowhere"]),
    ("portal region nowhere", lambda t: t.replace("P  0 0 1 door", "P  0 0 9 door"),
     ["bad.house:6", "field 'region1_index' = 9 points nowhere"]),
    ("portal first region nowhere", lambda t: t.replace("P  0 0 1 door", "P  0 8 1 door"),
     ["bad.house:6", "field 'region0_index' = 8 points nowhere"]),
    ("surface region nowhere", lambda t: t.replace("S  0 0  0  F", "S  0 6  0  F"),
     ["bad.house:7", "field 'region_index' = 6 points nowhere"]),
    ("bad region code", lambda t: t.replace("R  1 0  0 0  b", "R  1 0  0 0  Q"),
     ["bad.house:5", "not a Matterport3D region code: 'Q'"]),
    ("unknown record", lambda t: t + "X 1 2 3\n", ["bad.house:16", "unknown record type 'X'"]),
    ("no header", lambda t: t.replace("ASCII 1.1\n", ""), ["bad.house:1", "ASCII 1.1"]),
    ("two H lines", lambda t: t + t.splitlines()[1] + "\n", ["bad.house", "exactly one H line, found 2"]),
    ("not finite", lambda t: t.replace("R  1 0  0 0  b  4.5", "R  1 0  0 0  b  nan"),
     ["bad.house:5", "field 'px' is not finite"]),
]


@pytest.mark.parametrize("name,transform,parts", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_malformed_house_errors_name_file_line_and_field(tmp_path, name, transform, parts):
    path = write(tmp_path, transform(GOOD))
    with pytest.raises(HouseFormatError) as info:
        read_house(path)
    for part in parts:
        assert part in str(info.value)


def test_missing_house_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothere.house"):
        read_house(tmp_path / "nothere.house")


def test_misplaced_object_goes_to_the_smallest_containing_region(tmp_path):
    # region 2 (a big lobby box) overlaps region 1 (the bedroom); the bed, listed in region 0,
    # lies in both: the smaller bedroom wins
    text = (GOOD.replace("H  -  -  0 0 4 1 0 2 2 2 1 1", "H  -  -  0 0 4 1 0 2 2 3 1 1")
            .replace("L  0  2  -", "L  0  3  -")
            .replace("P  0 0 1 door", "R  2 0  0 0  e  4 1.5 0  2 0 0  6 3 2.5  2.5  0 0 0 0\nP  0 0 1 door")
            .replace("O  1 1 1  4.5 1.5 0.4", "O  1 0 1  4.5 1.5 0.4"))
    scene = read_house(write(tmp_path, text, "overlap.house"))
    assert [r.id for r in scene.rooms] == [0, 1, 2]
    assert scene.objects[1].room_id == 1 and scene.metadata["reassigned_objects"] == 1
