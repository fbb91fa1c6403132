"""Words for prompts: plural object names, "a"/"an" before room labels, object lists in English."""

from __future__ import annotations

import functools

#: labels that are already plural or uncountable: never pluralised again
NOT_PLURALISED = {
    "stairs", "clothes", "shelves", "shelving", "blinds", "blind", "gym equipment", "exercise equipment",
    "furniture", "lighting", "seating", "books", "papers", "newspapers", "stones", "toilet paper",
    "paper", "glass", "tv", "appliance", "board panel", "chest of drawers",
}


@functools.cache
def _engine():
    import inflect

    return inflect.engine()


def plural(label: str) -> str:
    """"chair" -> "chairs", "shelf" -> "shelves"; "stairs", "gym equipment" stay as they are."""
    if label in NOT_PLURALISED or label.endswith("s") and _engine().singular_noun(label):
        return label
    words = label.split(" ")
    if words[0] in ("chest", "board") and len(words) > 2:   # "chest of drawers" & co.
        return label
    words[-1] = _engine().plural_noun(words[-1]) or words[-1]
    return " ".join(words)


def article(label: str) -> str:
    """"a kitchen", "an office"."""
    return _engine().a(label)


def join(items: list[str]) -> str:
    """"a", "a and b", "a, b, and c" (the paper's Oxford comma)."""
    if len(items) <= 2:
        return " and ".join(items)
    return ", ".join(items[:-1]) + ", and " + items[-1]
