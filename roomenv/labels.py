"""Label spaces: the paper's room labels, Matterport3D region codes, and the mpcat40 / nyuClass
object vocabularies built from Matterport's ``category_mapping.tsv`` with the paper's cleaning rules.

Rules (Chen et al., "Leveraging Large (Visual) Language Models for Robot 3D Scene Understanding"):

* rooms: outdoor regions (porch, balcony, outdoor), junk, "other room" and unlabelled regions are
  excluded; 23 room labels remain.
* mpcat40: the categories ceiling, wall, floor, misc, objects, unlabeled (and void) are rejected,
  leaving 35 labels.
* nyuClass: the same rejection, except that rows whose mpcat40 category is "objects" are kept
  (nyuClass labels are fine-grained); misspellings are fixed; a nyuClass label that maps to several
  mpcat40 labels takes the first non-rejected one (in category_mapping order); nyuClass labels equal
  to a rejected structural category (ceiling, floor, wall) are dropped, as are empty/unknown labels.
"""

from __future__ import annotations

import csv
import functools
from dataclasses import dataclass
from importlib import resources
from roomenv.errors import ConfigError, RoomenvError

ROOM_LABELS: tuple[str, ...] = (
    "bar", "bathroom", "bedroom", "classroom", "closet", "conference room", "dining room",
    "family room", "game room", "garage", "gym", "hallway", "kitchen", "laundry room", "library",
    "living room", "lobby", "lounge", "office", "spa", "staircase", "television room",
    "utility room",
)

#: Matterport3D region code -> (Matterport's description, room label or None when excluded).
REGION_CODES: dict[str, tuple[str, str | None]] = {
    "a": ("bathroom", "bathroom"),
    "b": ("bedroom", "bedroom"),
    "c": ("closet", "closet"),
    "d": ("dining room", "dining room"),
    "e": ("entryway/foyer/lobby", "lobby"),
    "f": ("familyroom", "family room"),
    "g": ("garage", "garage"),
    "h": ("hallway", "hallway"),
    "i": ("library", "library"),
    "j": ("laundryroom/mudroom", "laundry room"),
    "k": ("kitchen", "kitchen"),
    "l": ("living room", "living room"),
    "m": ("meetingroom/conferenceroom", "conference room"),
    "n": ("lounge", "lounge"),
    "o": ("office", "office"),
    "p": ("porch/terrace/deck/driveway", None),
    "r": ("rec/game", "game room"),
    "s": ("stairs", "staircase"),
    "t": ("toilet", "bathroom"),
    "u": ("utilityroom/toolroom", "utility room"),
    "v": ("tv", "television room"),
    "w": ("workout/gym/exercise", "gym"),
    "x": ("outdoor", None),
    "y": ("balcony", None),
    "z": ("other room", None),
    "B": ("bar", "bar"),
    "C": ("classroom", "classroom"),
    "D": ("dining booth", "dining room"),
    "S": ("spa/sauna", "spa"),
    "Z": ("junk", None),
    "-": ("no label", None),
}

#: The region code written for each room label in generated houses (the inverse of REGION_CODES).
ROOM_LABEL_CODES: dict[str, str] = {
    "bar": "B", "bathroom": "a", "bedroom": "b", "classroom": "C", "closet": "c",
    "conference room": "m", "dining room": "d", "family room": "f", "game room": "r",
    "garage": "g", "gym": "w", "hallway": "h", "kitchen": "k", "laundry room": "j",
    "library": "i", "living room": "l", "lobby": "e", "lounge": "n", "office": "o", "spa": "S",
    "staircase": "s", "television room": "v", "utility room": "u",
}

REJECTED_MPCAT40 = frozenset({"void", "wall", "floor", "ceiling", "misc", "objects", "unlabeled"})
STRUCTURAL_NYU = frozenset({"wall", "floor", "ceiling"})
NYU_DROPPED = frozenset({"", "void", "unknown", "nyuClass"})
NYU_SPELLING_FIXES = {
    "refridgerator": "refrigerator",
    "excercise equipment": "exercise equipment",
    "mantle": "mantel",
}
#: mpcat40 raw names -> the readable names used in the paper's data (and in this package).
MPCAT40_DISPLAY = {
    "chest_of_drawers": "chest of drawers", "tv_monitor": "tv", "gym_equipment": "gym equipment",
    "board_panel": "board panel", "appliances": "appliance", "blinds": "blind",
}
#: nyuClass labels used by the paper's published room->object data that category_mapping.tsv lacks.
EXTRA_NYU_LABELS = {"kitchen counter": "counter"}
LABEL_SPACES = ("nyuClass", "mpcat40")


class UnknownLabelError(RoomenvError, ValueError):
    """A label that is not part of the label space it was looked up in."""


def room_label_for_code(code: str) -> str | None:
    """Room label for a Matterport3D region code, ``None`` when the paper excludes the region."""
    if code not in REGION_CODES:
        raise UnknownLabelError(
            f"unknown Matterport3D region code {code!r}; known codes: {''.join(REGION_CODES)}")
    return REGION_CODES[code][1]


def check_room_label(label: str) -> str:
    if label not in ROOM_LABELS:
        raise UnknownLabelError(f"unknown room label {label!r}; expected one of {list(ROOM_LABELS)}")
    return label


def check_label_space(name: str) -> str:
    if name not in LABEL_SPACES:
        raise UnknownLabelError(f"unknown label space {name!r}; expected one of {list(LABEL_SPACES)}")
    return name


def mpcat40_display(raw: str) -> str:
    return MPCAT40_DISPLAY.get(raw, raw.replace("_", " "))


@dataclass(frozen=True)
class Category:
    """One row of ``category_mapping.tsv``: a raw annotator label and its cleaned labels."""

    index: int            # the "index" column (what .house C lines point at)
    raw: str
    nyu_class: str | None  # cleaned nyuClass label, None when rejected
    mpcat40: str | None    # readable mpcat40 label, None when rejected
    mpcat40_index: int


def metadata_path(name: str):
    return resources.files("roomenv") / "data" / "metadata" / name


@functools.cache
def categories() -> dict[int, Category]:
    """All rows of the shipped category_mapping.tsv keyed by index, with cleaned labels."""
    with metadata_path("category_mapping.tsv").open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    first_mpcat: dict[str, str] = {}
    for row in rows:
        nyu = NYU_SPELLING_FIXES.get(row["nyuClass"].strip(), row["nyuClass"].strip())
        if row["mpcat40"] not in REJECTED_MPCAT40 and nyu not in first_mpcat:
            first_mpcat[nyu] = row["mpcat40"]
    result = {}
    for row in rows:
        nyu = NYU_SPELLING_FIXES.get(row["nyuClass"].strip(), row["nyuClass"].strip())
        mp_raw = row["mpcat40"]
        keep_nyu = (nyu not in NYU_DROPPED and nyu not in STRUCTURAL_NYU
                    and (mp_raw not in REJECTED_MPCAT40 or mp_raw == "objects"))
        result[int(row["index"])] = Category(
            index=int(row["index"]),
            raw=row["raw_category"],
            nyu_class=nyu if keep_nyu else None,
            mpcat40=None if mp_raw in REJECTED_MPCAT40 else mpcat40_display(mp_raw),
            mpcat40_index=int(row["mpcat40index"]),
        )
    return result


@functools.cache
def nyu_to_mpcat40() -> dict[str, str | None]:
    """nyuClass label -> its first non-rejected mpcat40 label (None if every row is rejected)."""
    table: dict[str, str | None] = dict(EXTRA_NYU_LABELS)
    for cat in categories().values():
        if cat.nyu_class is None:
            continue
        if table.get(cat.nyu_class) is None:
            table[cat.nyu_class] = cat.mpcat40
    return table


def label_conversion(from_space: str, to_space: str) -> dict[str, str | None] | None:
    """How one label space's object labels become another's: None when they are the same space;
    nyuClass -> mpcat40 through Matterport's category mapping (None: no kept mpcat40 category).
    mpcat40 -> nyuClass is refused: one mpcat40 category covers many nyuClass labels."""
    check_label_space(from_space), check_label_space(to_space)
    if from_space == to_space:
        return None
    if (from_space, to_space) == ("nyuClass", "mpcat40"):
        return nyu_to_mpcat40()
    raise ConfigError(f"cannot convert {from_space} object labels to {to_space}: its categories are "
                     "coarser (only nyuClass -> mpcat40 is defined)")


@functools.cache
def mpcat40_vocabulary() -> tuple[str, ...]:
    """The 35 kept mpcat40 labels, in mpcat40 index order."""
    with metadata_path("mpcat40.tsv").open(encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    return tuple(mpcat40_display(r["mpcat40"]) for r in rows if r["mpcat40"] not in REJECTED_MPCAT40)


@functools.cache
def nyu_vocabulary() -> tuple[str, ...]:
    """The kept nyuClass labels, sorted."""
    return tuple(sorted(nyu_to_mpcat40()))


def vocabulary(label_space: str) -> tuple[str, ...]:
    check_label_space(label_space)
    return nyu_vocabulary() if label_space == "nyuClass" else mpcat40_vocabulary()


@functools.cache
def category_for_label(label: str) -> Category:
    """The category_mapping row written for an object with this nyuClass label (or wall/floor/ceiling).

    Among the rows of a nyuClass label, the most frequent one whose mpcat40 label is the label's
    first non-rejected mpcat40 label wins, so reading the row back gives the same labels.
    """
    rows = list(categories().values())  # sorted by annotation count, most frequent first
    if label in STRUCTURAL_NYU:
        return next(c for c in rows if c.raw == label)
    matches = [c for c in rows if c.nyu_class == label]
    if not matches:
        raise UnknownLabelError(f"no category_mapping row has nyuClass label {label!r}")
    target = nyu_to_mpcat40().get(label)
    return next((c for c in matches if c.mpcat40 == target), matches[0])


def has_category(label: str) -> bool:
    return any(c.nyu_class == label for c in categories().values())


@functools.cache
def mpcat40_raw_names() -> dict[int, str]:
    """mpcat40 index -> raw mpcat40 name (e.g. 17 -> 'ceiling')."""
    with metadata_path("mpcat40.tsv").open(encoding="utf-8") as handle:
        return {int(r["mpcat40index"]): r["mpcat40"] for r in csv.DictReader(handle, delimiter="\t")}


def normalize_object_label(label: str, label_space: str) -> str:
    """Map a label from outside data (JSONL, DSG) to the vocabulary, fixing known misspellings."""
    check_label_space(label_space)
    label = label.strip().replace("_", " ") if label_space == "mpcat40" else label.strip()
    label = NYU_SPELLING_FIXES.get(label, label)
    if label_space == "mpcat40":
        label = MPCAT40_DISPLAY.get(label.replace(" ", "_"), label)
    return label
