"""Object and room names from other label sets (a robot's detector, Hydra, AI2-THOR, COCO, a home-
design program) mapped onto roomenv's vocabularies. Every importer uses these two functions
(the label spaces themselves are in :mod:`roomenv.labels`):

* :func:`map_object_names` ``(names, label_space)`` -> one vocabulary label or None per name, and
  the names it could not place. For each name, in order: the label itself; after normalisation
  (case, CamelCase and underscores split, "&" -> "and", numbers dropped, plurals), each of its
  candidates - the whole name, each part of "A and B", then shorter tails ("kitchen upper cabinet"
  -> "upper cabinet" -> "cabinet": the head noun), then the first word - looked up in the label
  space, in a small reviewed synonym table, and in the raw-category column of Matterport's
  ``category_mapping.tsv`` (about 1,600 free-text names with their nyuClass and mpcat40 labels;
  a name that Matterport files under a rejected category, such as "rug" or "wall", stays out);
  finally, if ``embedding`` is on, the vocabulary label nearest by all-MiniLM-L6-v2 sentence
  embedding, when its cosine similarity reaches ``threshold``.
* :func:`map_room_name` ``(name)`` -> one of the 23 room labels, or None for outdoor spaces, unnamed
  rooms and names that map to none (:func:`place_room_name` also says why).
"""

from __future__ import annotations

import difflib
import functools
import re
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from roomenv import labels
from roomenv.weights import load_sentence_embedder

#: cosine similarity the nearest nyuClass label by embedding must reach. On 60 detector, COCO and
#: home-design names that no table places, the right matches score 0.51-0.64 (espresso maker ->
#: coffee machine 0.64) and the wrong ones up to 0.62 (tableware -> table): the threshold takes only
#: clear matches; names it misses belong in the synonym table.
EMBEDDING_THRESHOLD = 0.63

#: reviewed object synonyms: name -> a name that the label spaces or category_mapping.tsv know
OBJECT_SYNONYMS = {
    "television": "tv", "tv set": "tv", "fridge freezer": "refrigerator", "freezer": "refrigerator",
    "garbage can": "trash can", "waste bin": "trash can", "wastebasket": "trash can", "dustbin": "trash can",
    "armoire": "wardrobe", "closet": "wardrobe", "bedside table": "nightstand", "side board": "cabinet",
    "sideboard": "cabinet", "cupboard": "cabinet", "stove burner": "stove", "cooktop": "stove", "hob": "stove",
    "sofa bed": "sofa", "settee": "sofa", "loveseat": "sofa", "arm chair": "armchair", "houseplant": "plant",
    "house plant": "plant", "washer": "washing machine", "washbasin": "sink", "sink basin": "sink",
    "basin": "sink", "wc": "toilet", "bath": "bathtub", "bath tub": "bathtub", "tub": "bathtub",
    "bookcase": "bookshelf", "book case": "bookshelf", "counter top": "countertop", "worktop": "countertop",
    "floor lamp": "lamp", "desk lamp": "lamp", "table lamp": "lamp",
    "ceiling light": "light", "painting": "picture", "poster": "picture", "frame": "picture",
    "uplight": "lamp", "spotlight": "light", "downlight": "light",
    "cooker": "stove", "air con": "air conditioner", "sectional": "sofa", "futon": "bed", "cot": "bed",
}

#: room names -> room labels (besides the labels themselves and Matterport's region descriptions)
ROOM_SYNONYMS = {
    "corridor": "hallway", "hall": "hallway", "passage": "hallway", "passageway": "hallway",
    "landing": "hallway", "stairwell": "staircase", "stairway": "staircase", "stairs": "staircase",
    "stair": "staircase", "wc": "bathroom", "toilet": "bathroom", "restroom": "bathroom",
    "washroom": "bathroom", "bath": "bathroom", "shower room": "bathroom", "shower": "bathroom",
    "ensuite": "bathroom", "en suite": "bathroom", "lavatory": "bathroom", "powder room": "bathroom",
    "study": "office", "home office": "office", "workroom": "office", "work room": "office",
    "foyer": "lobby", "entrance": "lobby", "entryway": "lobby", "entry": "lobby", "entrance hall": "lobby",
    "vestibule": "lobby", "reception": "lobby", "dressing room": "closet", "walk in closet": "closet",
    "wardrobe": "closet", "cloakroom": "closet", "storage": "utility room", "storeroom": "utility room",
    "store room": "utility room", "boiler room": "utility room", "utility": "utility room",
    "mudroom": "laundry room", "mud room": "laundry room", "laundry": "laundry room",
    "living": "living room", "sitting room": "living room", "salon": "living room",
    "drawing room": "living room", "den": "family room", "playroom": "game room", "games room": "game room",
    "recreation room": "game room", "rec room": "game room", "tv room": "television room",
    "media room": "television room", "home cinema": "television room", "dining": "dining room",
    "dining area": "dining room", "kitchenette": "kitchen", "fitness room": "gym", "exercise room": "gym",
    "sauna": "spa", "meeting room": "conference room", "nursery": "bedroom", "guest room": "bedroom",
    "chamber": "bedroom", "kids room": "bedroom", "childrens room": "bedroom", "children room": "bedroom",
    "bed room": "bedroom", "bath room": "bathroom", "class room": "classroom",
}
#: names of outdoor spaces: never a room label
OUTDOOR_WORDS = frozenset({
    "terrace", "balcony", "roof", "rooftop", "porch", "patio", "deck", "garden", "yard", "backyard",
    "veranda", "verandah", "loggia", "driveway", "outdoor", "outdoors", "outside", "courtyard", "lawn",
})


def normalise_name(name: str) -> str:
    """Lower-case words: CamelCase and underscores split, "&" -> "and", numbers and "#" dropped."""
    name = re.sub(r"(?<=[a-z])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", " ", str(name))
    name = name.replace("&", " and ").replace("+", " and ")
    name = re.sub(r"[#_\-.,:()\[\]\"]", " ", name.lower().replace("'", ""))
    name = re.sub(r"\b\d+\w*\b", " / ", name)     # a number separates parts ("wardrobe 2 doors")
    name = " ".join(name.split())
    return re.sub(r"^(?:/ ?)+|(?: ?/)+$", "", re.sub(r"/( /)+", "/", name)).strip()


def singular(words: str) -> str:
    """The last word in the singular ("shelves" -> "shelf", "boxes" -> "box", "chairs" -> "chair")."""
    head, _, last = words.rpartition(" ")
    for plural, single in (("ves", "f"), ("ies", "y"), ("ches", "ch"), ("shes", "sh"), ("sses", "ss"),
                           ("xes", "x"), ("s", "")):
        if last.endswith(plural) and not last.endswith("ss") and len(last) > max(3, len(plural) + 1):
            last = last[: -len(plural)] + single
            break
    return f"{head} {last}".strip()


def candidates(normalised: str) -> list[str]:
    """What a name may mean, most literal first: the name, its parts ("A and B", "A / B", "A;B"),
    then each part's shorter tails (its head noun last), then its first word; each also singular."""
    parts = [p.strip() for p in re.split(r"\band\b|\bor\b|/|;|\bwith\b", normalised) if p.strip()]
    out = [normalised]
    for part in parts:
        words = part.split()
        out += [" ".join(words[i:]) for i in range(len(words))] + words[:1]
    seen = []
    for candidate in out:
        for form in (candidate, singular(candidate)):
            if form and form not in seen:
                seen.append(form)
    return seen


@functools.cache
def _raw_categories(label_space: str) -> dict[str, str | None]:
    """category_mapping.tsv's raw names -> their label in ``label_space``: the first (most
    annotated) row with a kept label, None where every row of the name is rejected."""
    table: dict[str, str | None] = {}
    for category in labels.categories().values():
        raw = normalise_name(category.raw)
        label = category.nyu_class if label_space == "nyuClass" else category.mpcat40
        if label_space == "mpcat40" and label is None and category.nyu_class is not None:
            label = labels.nyu_to_mpcat40().get(category.nyu_class)
        if table.get(raw) is None:
            table[raw] = label
    return table


def _lookup(candidate: str, label_space: str) -> tuple[bool, str | None, str]:
    """(decided, label, rule) for one candidate name."""
    vocabulary = set(labels.vocabulary(label_space))
    spaced = labels.normalize_object_label(candidate, label_space)
    if spaced in vocabulary:
        return True, spaced, "label"
    if candidate in OBJECT_SYNONYMS:
        decided, label, _ = _lookup(OBJECT_SYNONYMS[candidate], label_space)
        if decided:
            return True, label, "synonym"
    raw = _raw_categories(label_space)
    if candidate in raw:
        return True, raw[candidate], "category_mapping" if raw[candidate] else "rejected by category_mapping"
    return False, None, ""


@dataclass(frozen=True)
class Placement:
    """Where one name went: its label (None: dropped) and the rule that decided it."""

    name: str
    label: str | None
    rule: str


@functools.cache
def _nyu_embeddings(model: str | None):
    """The embedder and its unit vectors of the nyuClass labels (finer than mpcat40's categories,
    and worded as objects are named; an mpcat40 match goes through nyuClass -> mpcat40)."""
    embedder = load_sentence_embedder(model)
    vocabulary = labels.nyu_vocabulary()
    return embedder, vocabulary, embedder.encode(list(vocabulary), normalize_embeddings=True, show_progress_bar=False)


def place_object_name(name: str, label_space: str, embedding: bool = True,
                      threshold: float = EMBEDDING_THRESHOLD, model: str | None = None) -> Placement:
    """One name's vocabulary label (or None) and the rule that placed it; see the module doc."""
    labels.check_label_space(label_space)
    normalised = normalise_name(name)
    if not normalised:
        return Placement(name, None, "empty name")
    exact = labels.normalize_object_label(str(name), label_space)
    if exact in labels.vocabulary(label_space):
        return Placement(name, exact, "label")
    for candidate in candidates(normalised):
        decided, label, rule = _lookup(candidate, label_space)
        if decided:
            return Placement(name, label, rule if candidate == normalised else f"{rule} ({candidate!r})")
    if embedding:
        embedder, vocabulary, table = _nyu_embeddings(model)
        vector = embedder.encode([normalised], normalize_embeddings=True, show_progress_bar=False)[0]
        similarity = table @ vector
        best = int(np.argmax(similarity))
        nearest, score = vocabulary[best], float(similarity[best])
        if score < threshold:
            return Placement(name, None, f"no match (nearest {nearest!r} at {score:.2f})")
        label = nearest if label_space == "nyuClass" else labels.nyu_to_mpcat40().get(nearest)
        return Placement(name, label, f"embedding ({nearest!r} at {score:.2f})")
    return Placement(name, None, "no match")


def map_object_names(names, label_space: str, embedding: bool = True, threshold: float = EMBEDDING_THRESHOLD,
                     model: str | None = None) -> tuple[list[str | None], list[str]]:
    """For each name a vocabulary label of ``label_space`` or None, and the distinct names it could
    not place. ``embedding=False`` keeps the mapping to tables and rules only."""
    placed = {n: place_object_name(n, label_space, embedding, threshold, model) for n in dict.fromkeys(names)}
    mapped = [placed[n].label for n in names]
    return mapped, [n for n, p in placed.items() if p.label is None]


@dataclass
class NameReport:
    """What a source's names became: counts per (name, label) and per dropped name, with rules."""

    label_space: str
    mapped: Counter = field(default_factory=Counter)     # (name, label) -> count
    dropped: Counter = field(default_factory=Counter)    # name -> count
    rules: dict = field(default_factory=dict)            # name -> rule

    def add(self, placement: Placement):
        self.rules[placement.name] = placement.rule
        if placement.label is None:
            self.dropped[placement.name] += 1
        else:
            self.mapped[(placement.name, placement.label)] += 1

    def merge(self, other: "NameReport"):
        self.mapped.update(other.mapped)
        self.dropped.update(other.dropped)
        self.rules.update(other.rules)

    def __bool__(self) -> bool:
        return bool(self.mapped or self.dropped)

    def to_dict(self) -> dict:
        return {"label_space": self.label_space,
                "n_names": sum(self.mapped.values()) + sum(self.dropped.values()),
                "n_mapped": sum(self.mapped.values()), "n_dropped": sum(self.dropped.values()),
                "mapped": [{"name": n, "label": label, "count": c, "rule": self.rules[n]}
                           for (n, label), c in sorted(self.mapped.items())],
                "dropped": [{"name": n, "count": c, "rule": self.rules[n]} for n, c in sorted(self.dropped.items())]}

    def summary(self) -> str:
        kept = ", ".join(f"{n!r}->{label!r}" for (n, label) in sorted(self.mapped) if n != label)
        return (f"{sum(self.mapped.values())} object name(s) mapped to {self.label_space}"
                f"{' (' + kept + ')' if kept else ''}, {sum(self.dropped.values())} dropped"
                f"{': ' + ', '.join(map(repr, sorted(self.dropped))) if self.dropped else ''}")


class NameMapper:
    """Places names once each (the embedding model loads only for names the rules leave) and keeps
    a :class:`NameReport` of what every name became."""

    def __init__(self, label_space: str, embedding: bool = True, threshold: float = EMBEDDING_THRESHOLD):
        self.label_space = labels.check_label_space(label_space)
        self.embedding, self.threshold = embedding, threshold
        self.report = NameReport(label_space)
        self._placed: dict[str, Placement] = {}

    def __call__(self, name: str) -> str | None:
        if name not in self._placed:
            self._placed[name] = place_object_name(name, self.label_space, self.embedding, self.threshold)
        placement = self._placed[name]
        self.report.add(placement)
        return placement.label


def place_room_name(name: str | None) -> tuple[str | None, str]:
    """(room label or None, why): "label", "synonym", "region description", or the reason it is
    left unlabelled ("unnamed", "outdoor", "no room label")."""
    normalised = normalise_name(name or "")
    if not normalised:
        return None, "unnamed"
    if OUTDOOR_WORDS & set(normalised.split()) or OUTDOOR_WORDS & {singular(w) for w in normalised.split()}:
        return None, "outdoor"
    descriptions = _region_descriptions()
    known = {**{label: label for label in labels.ROOM_LABELS}, **ROOM_SYNONYMS, **descriptions}
    for candidate in candidates(normalised):
        for form in (candidate, f"{candidate} room"):
            if form in labels.ROOM_LABELS:
                return form, "label"
            if form in ROOM_SYNONYMS:
                return ROOM_SYNONYMS[form], "synonym"
            if form in descriptions:
                return descriptions[form], "region description"
    for candidate in candidates(normalised):   # a misspelling ("Bedrom #3"): one close known name
        close = difflib.get_close_matches(candidate, list(known), n=1, cutoff=0.85)
        if close and len(candidate) >= 5:
            return known[close[0]], f"close spelling ({close[0]!r})"
    return None, "no room label"


def map_room_name(name: str | None) -> str | None:
    """A room label for a free-text room name ("Bedroom #2" -> bedroom, corridor -> hallway, WC ->
    bathroom), None for outdoor spaces, unnamed rooms and names that match no label."""
    return place_room_name(name)[0]


@functools.cache
def _region_descriptions() -> dict[str, str]:
    """Matterport3D's region descriptions ("familyroom", "rec/game", "tv") -> room labels."""
    table = {}
    for description, label in labels.REGION_CODES.values():
        if label is None:
            continue
        for part in description.split("/"):
            table.setdefault(normalise_name(part), label)
    return table
