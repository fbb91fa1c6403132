import json

import pytest

from roomenv import labels

EXPECTED_CODES = {
    "a": "bathroom", "b": "bedroom", "c": "closet", "d": "dining room", "e": "lobby",
    "f": "family room", "g": "garage", "h": "hallway", "i": "library", "j": "laundry room",
    "k": "kitchen", "l": "living room", "m": "conference room", "n": "lounge", "o": "office",
    "p": None, "r": "game room", "s": "staircase", "t": "bathroom", "u": "utility room",
    "v": "television room", "w": "gym", "x": None, "y": None, "z": None, "B": "bar",
    "C": "classroom", "D": "dining room", "S": "spa", "Z": None, "-": None,
}


def test_room_labels_are_the_papers_23():
    assert len(labels.ROOM_LABELS) == 23
    assert len(set(labels.ROOM_LABELS)) == 23


@pytest.mark.parametrize("code,label", sorted(EXPECTED_CODES.items()))
def test_region_code_mapping(code, label):
    assert labels.room_label_for_code(code) == label


def test_every_room_label_has_a_code_that_maps_back():
    assert set(labels.REGION_CODES) == set(EXPECTED_CODES)
    for label, code in labels.ROOM_LABEL_CODES.items():
        assert labels.room_label_for_code(code) == label
    assert set(labels.ROOM_LABEL_CODES) == set(labels.ROOM_LABELS)


def test_unknown_region_code_and_room_label():
    with pytest.raises(labels.UnknownLabelError, match="'Q'"):
        labels.room_label_for_code("Q")
    with pytest.raises(labels.UnknownLabelError, match="'kitchenette'"):
        labels.check_room_label("kitchenette")
    with pytest.raises(labels.UnknownLabelError, match="'nyu40'"):
        labels.check_label_space("nyu40")


def test_mpcat40_has_35_labels_without_rejected_ones():
    vocab = labels.mpcat40_vocabulary()
    assert len(vocab) == 35
    for rejected in ("wall", "floor", "ceiling", "misc", "objects", "unlabeled", "void"):
        assert rejected not in vocab
    assert {"chest of drawers", "tv", "appliance", "blind", "gym equipment"} <= set(vocab)


def test_nyu_vocabulary_rules():
    vocab = set(labels.nyu_vocabulary())
    assert len(vocab) == 206      # 205 by the paper's rules + 'kitchen counter' (README)
    assert "refrigerator" in vocab and "refridgerator" not in vocab       # misspelling fixed
    assert "exercise equipment" in vocab and "excercise equipment" not in vocab
    assert not vocab & {"wall", "floor", "ceiling", "", "unknown"}          # structural filtered
    assert {"vase", "box", "book"} <= vocab                                 # mpcat40 'objects' kept
    mapping = labels.nyu_to_mpcat40()
    assert mapping["vase"] is None                  # only 'objects'/'misc' rows: no mpcat40 label
    assert mapping["picture"] == "picture"          # first non-rejected, not 'objects'
    assert mapping["shelves"] == "shelving"
    assert mapping["bench"] == "seating"


def test_categories_apply_rejection_per_row():
    cats = labels.categories()
    wall = next(c for c in cats.values() if c.raw == "wall")
    assert wall.nyu_class is None and wall.mpcat40 is None
    row = labels.category_for_label("refrigerator")
    assert row.nyu_class == "refrigerator" and row.mpcat40 == "appliance"


def test_shared_room_object_labels_are_in_the_vocabularies(room_objects):
    for space in ("nyuClass", "mpcat40"):
        vocab = set(labels.vocabulary(space))
        for split in ("train", "val"):
            for line in (room_objects / f"{space}_{split}.jsonl").read_text().splitlines():
                row = json.loads(line)
                assert row["room"] in labels.ROOM_LABELS
                assert set(row["objects"]) <= vocab, set(row["objects"]) - vocab


def test_label_conversion_from_nyuclass_to_mpcat40_only():
    assert labels.label_conversion("mpcat40", "mpcat40") is None
    table = labels.label_conversion("nyuClass", "mpcat40")
    assert table["refrigerator"] == "appliance" and table["pillow"] == "cushion" and table["chair"] == "chair"
    assert table["vase"] is None                                  # no kept mpcat40 category
    assert set(v for v in table.values() if v) <= set(labels.mpcat40_vocabulary())
    with pytest.raises(ValueError, match="cannot convert mpcat40 object labels to nyuClass"):
        labels.label_conversion("mpcat40", "nyuClass")
    with pytest.raises(labels.UnknownLabelError, match="unknown label space 'nyu'"):
        labels.label_conversion("nyu", "mpcat40")
