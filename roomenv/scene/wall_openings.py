"""Walls with openings: the solid parts of a straight wall once its doors and windows are cut out.

The house generator and the Sweet Home 3D importer both build their walls from these spans; each
turns a span into a box in its own frame (the generator's walls run along the axes, an imported
wall runs any way).
"""

from __future__ import annotations

Span = tuple[float, float, float, float]   # (start, end) along the wall, (bottom, top) up it


def solid_spans(start: float, end: float, height: float, openings, min_size: float) -> list[Span]:
    """The rectangles that cover a wall from ``start`` to ``end`` along it and from 0 to ``height`` up
    it, except its ``openings`` (start, end, bottom, top), in order along the wall: the wall before
    each opening, then the parts below and above the opening. Openings are clipped to the wall, one
    that misses it is ignored, and empty rectangles or ones narrower or lower than ``min_size`` are
    left out."""
    cuts = sorted((max(a, start), min(b, end), bottom, top) for a, b, bottom, top in openings
                  if b > start and a < end)
    spans, cursor = [], start
    for a, b, bottom, top in cuts:
        a = max(a, cursor)
        spans += [(cursor, a, 0.0, height), (a, b, 0.0, bottom), (a, b, top, height)]
        cursor = max(cursor, b)
    spans.append((cursor, end, 0.0, height))
    return [s for s in spans if 0 < min(s[1] - s[0], s[3] - s[2]) and min(s[1] - s[0], s[3] - s[2]) >= min_size]
