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

FLOORS = ("tiles_white", "tiles_blue", "tiles_terracotta", "wood_oak", "wood_dark", "carpet_grey",
          "carpet_beige", "concrete")
WALLS = ("paint_white", "paint_cream", "paint_sage", "paint_blue", "paint_rose", "tiles_white", "concrete")

#: floor-material weights (in FLOORS order) per group of room types: a prior with overlap, so that
#: tiles are most likely in wet rooms and kitchens but also appear in halls, and wood or carpet in
#: most living spaces; no room type owns a material
FLOOR_PRIOR = {
    "wet": (0.28, 0.18, 0.14, 0.12, 0.06, 0.05, 0.05, 0.12),
    "kitchen": (0.16, 0.06, 0.18, 0.22, 0.14, 0.06, 0.06, 0.12),
    "hall": (0.12, 0.05, 0.13, 0.22, 0.16, 0.12, 0.12, 0.08),
    "utility": (0.12, 0.06, 0.10, 0.12, 0.08, 0.08, 0.06, 0.38),
    "living": (0.06, 0.04, 0.06, 0.26, 0.18, 0.18, 0.18, 0.04),
}
#: wall-material weights (in WALLS order): the paint colours are shared by every room type
WALL_PRIOR = {
    "wet": (0.22, 0.14, 0.14, 0.14, 0.10, 0.20, 0.06),
    "kitchen": (0.22, 0.18, 0.16, 0.14, 0.10, 0.14, 0.06),
    "hall": (0.22, 0.18, 0.18, 0.16, 0.14, 0.06, 0.06),
    "utility": (0.24, 0.14, 0.12, 0.12, 0.08, 0.10, 0.20),
    "living": (0.20, 0.20, 0.18, 0.18, 0.16, 0.04, 0.04),
}
ROOM_GROUPS = {
    "bathroom": "wet", "spa": "wet", "laundry room": "wet",
    "kitchen": "kitchen", "dining room": "kitchen", "bar": "kitchen",
    "hallway": "hall", "lobby": "hall", "staircase": "hall",
    "garage": "utility", "utility room": "utility", "gym": "utility",
}
CEILING_MATERIAL = "paint_white"
#: how much of a room's material choice follows its group's prior; the rest is uniform over all
#: materials (so the rendering alone does not give the room away: measured by color-histogram)
PRIOR_STRENGTH = 0.4


def room_materials(label: str) -> tuple[tuple[tuple[str, ...], np.ndarray], tuple[tuple[str, ...], np.ndarray]]:
    """((floor names, probabilities), (wall names, probabilities)) for a room type."""
    group = ROOM_GROUPS.get(label, "living")
    floors, walls = np.array(FLOOR_PRIOR[group]), np.array(WALL_PRIOR[group])
    floors = PRIOR_STRENGTH * floors / floors.sum() + (1 - PRIOR_STRENGTH) / len(FLOORS)
    walls = PRIOR_STRENGTH * walls / walls.sum() + (1 - PRIOR_STRENGTH) / len(WALLS)
    return (FLOORS, floors / floors.sum()), (WALLS, walls / walls.sum())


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
