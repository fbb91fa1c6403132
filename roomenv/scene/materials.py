"""Procedural surface materials (tiles, wood, carpet, paint, concrete) as small repeating textures."""

from __future__ import annotations

import functools

import numpy as np
from PIL import Image

TEXTURE_PIXELS = 128

#: material name -> (kind, base RGB, metres covered by one texture repeat)
MATERIALS: dict[str, tuple[str, tuple[int, int, int], float]] = {
    "tiles_white": ("tiles", (225, 225, 220), 0.6),
    "tiles_blue": ("tiles", (170, 195, 215), 0.6),
    "tiles_terracotta": ("tiles", (190, 110, 80), 0.8),
    "wood_oak": ("wood", (170, 125, 80), 1.0),
    "wood_dark": ("wood", (105, 70, 45), 1.0),
    "carpet_grey": ("carpet", (140, 135, 130), 0.5),
    "carpet_beige": ("carpet", (195, 180, 150), 0.5),
    "concrete": ("concrete", (150, 150, 145), 1.5),
    "paint_white": ("paint", (238, 236, 230), 1.0),
    "paint_cream": ("paint", (236, 226, 200), 1.0),
    "paint_sage": ("paint", (190, 205, 180), 1.0),
    "paint_blue": ("paint", (185, 205, 225), 1.0),
    "paint_rose": ("paint", (230, 200, 195), 1.0),
}

#: room label -> (floor materials, wall materials) to choose from
ROOM_MATERIALS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "bathroom": (("tiles_white", "tiles_blue"), ("tiles_white", "tiles_blue", "paint_white")),
    "kitchen": (("tiles_terracotta", "tiles_white", "wood_oak"), ("paint_white", "paint_cream")),
    "laundry room": (("tiles_white", "concrete"), ("paint_white",)),
    "spa": (("tiles_blue", "wood_oak"), ("tiles_white", "paint_sage")),
    "garage": (("concrete",), ("paint_white", "concrete")),
    "utility room": (("concrete", "tiles_white"), ("paint_white",)),
    "bedroom": (("carpet_beige", "carpet_grey", "wood_oak"), ("paint_blue", "paint_rose", "paint_cream")),
    "closet": (("carpet_beige", "wood_oak"), ("paint_white", "paint_cream")),
    "gym": (("carpet_grey", "wood_oak"), ("paint_white", "paint_blue")),
}
DEFAULT_MATERIALS = (("wood_oak", "wood_dark", "carpet_grey"),
                     ("paint_white", "paint_cream", "paint_sage", "paint_blue"))
CEILING_MATERIAL = "paint_white"


def room_materials(label: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    return ROOM_MATERIALS.get(label, DEFAULT_MATERIALS)


@functools.cache
def texture(name: str) -> Image.Image:
    """The texture image of a material (deterministic, independent of any house seed)."""
    kind, base, _ = MATERIALS[name]
    rng = np.random.default_rng(sum(map(ord, name)))
    n = TEXTURE_PIXELS
    y, x = np.mgrid[0:n, 0:n]
    base = np.array(base, dtype=np.float64)
    if kind == "tiles":
        grout = (x % (n // 4) < 2) | (y % (n // 4) < 2)
        shade = rng.normal(0, 4, (4, 4)).repeat(n // 4, 0).repeat(n // 4, 1)
        img = base + shade[..., None]
        img[grout] = base * 0.7
    elif kind == "wood":
        grain = np.sin(y / n * 2 * np.pi * 12 + 2 * np.sin(x / n * 2 * np.pi)) * 10
        planks = ((y // (n // 8)) % 3 - 1) * 8.0
        img = base + (grain + planks)[..., None]
    elif kind == "carpet":
        img = base + rng.normal(0, 9, (n, n))[..., None]
    elif kind == "concrete":
        img = base + rng.normal(0, 6, (n, n))[..., None] + np.sin(x / 9.0)[..., None] * 2
    else:
        img = base + rng.normal(0, 2, (n, n))[..., None]
    img = np.broadcast_to(img, (n, n, 3)) if img.ndim == 2 else img
    return Image.fromarray(np.clip(img, 0, 255).astype(np.uint8), "RGB")


def texture_scale(name: str) -> float:
    return MATERIALS[name][2]
