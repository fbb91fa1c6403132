"""Surface materials of the generated houses' floors, walls and ceilings, textured at their real size.

Photographs of wood, tiles, marble, concrete, drywall, stucco, brick and ceiling tiles come from
miniworld's textures (PyPI ``miniworld``, Apache-2.0). They are read as image files from its package
folder: roomenv never imports miniworld, which would load its window toolkit. Carpet and wallpaper
are drawn here. A paint is the drywall or stucco photograph tinted with the paint's colour, so walls
keep the subtle variation of a real painted wall. Which material a room gets follows a prior per
group of room types, mixed with a uniform choice, so that no room type owns a material (colour alone
does not name the room: measured by color-histogram).
"""

from __future__ import annotations

import functools
import importlib.util
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from roomenv.errors import RoomenvError

TEXTURE_PIXELS = 256
MINIWORLD = "miniworld"
MINIWORLD_LICENSE = "Apache-2.0"
#: miniworld's folder of paintings (public-domain portraits), which the generated pictures show
PAINTINGS = "portraits"
#: textures drawn here (no file, no licence of another's)
DRAWN = ("carpet", "wallpaper_stripes", "wallpaper_dots")


@dataclass(frozen=True)
class Material:
    image: str                                  # a miniworld texture's file stem, or one of DRAWN
    scale: float                                # metres covered by one repeat of the texture
    tint: tuple[int, int, int] | None = None    # the colour the image's brightness is multiplied into


MATERIALS: dict[str, Material] = {
    # floors
    "wood_oak": Material("wood_1", 1.2),
    "wood_light": Material("wood_2", 1.2),
    "wood_planks": Material("wood_planks_1", 1.0),           # seven 14 cm planks a repeat
    "tiles_white": Material("floor_tiles_white", 1.2),       # 30 cm tiles
    "tiles_blue": Material("floor_tiles_white", 1.2, (170, 195, 215)),
    "tiles_checker": Material("floor_tiles_bw_1", 1.2),
    "tiles_stone": Material("concrete_tiles_1", 1.8),        # 60 cm tiles
    "tiles_terracotta": Material("concrete_tiles_1", 1.8, (196, 120, 88)),
    "marble": Material("marble_1", 1.0),
    "carpet_grey": Material("carpet", 0.5, (140, 135, 130)),
    "carpet_beige": Material("carpet", 0.5, (195, 180, 150)),
    "concrete": Material("concrete_3", 2.0),
    # walls
    "paint_white": Material("drywall_1", 1.5, (238, 236, 230)),
    "paint_cream": Material("drywall_1", 1.5, (236, 226, 200)),
    "paint_sage": Material("drywall_1", 1.5, (190, 205, 180)),
    "paint_blue": Material("drywall_1", 1.5, (185, 205, 225)),
    "paint_rose": Material("drywall_1", 1.5, (230, 200, 195)),
    "stucco_white": Material("stucco_1", 1.0, (240, 236, 228)),
    "wallpaper_stripes": Material("wallpaper_stripes", 0.5, (222, 212, 190)),
    "wallpaper_dots": Material("wallpaper_dots", 0.5, (200, 212, 218)),
    "brick": Material("brick_wall_1", 1.2),
    "cinder_blocks": Material("cinder_blocks_1", 1.6),
    "concrete_wall": Material("concrete_1", 2.0),
    # wall tiles and panels to a height (wainscot)
    "tiles_wall": Material("floor_tiles_white", 0.6),        # 15 cm wall tiles
    "tiles_wall_blue": Material("floor_tiles_white", 0.6, (165, 190, 212)),
    "wood_panel": Material("wood_2", 1.2, (200, 160, 115)),
    # ceilings
    "ceiling_tiles": Material("ceiling_tiles_1", 2.4),       # 60 cm tiles
}

FLOORS = ("tiles_white", "tiles_blue", "tiles_checker", "tiles_stone", "tiles_terracotta", "marble",
          "wood_oak", "wood_light", "wood_planks", "carpet_grey", "carpet_beige", "concrete")
WALLS = ("paint_white", "paint_cream", "paint_sage", "paint_blue", "paint_rose", "stucco_white",
         "wallpaper_stripes", "wallpaper_dots", "brick", "cinder_blocks", "concrete_wall", "tiles_wall")
WAINSCOTS = ("tiles_wall", "tiles_wall_blue", "wood_panel")
CEILINGS = ("paint_white", "stucco_white", "ceiling_tiles")
#: metres of wall a wainscot covers from the floor
WAINSCOT_HEIGHT = 1.2

#: weights (in FLOORS / WALLS / WAINSCOTS / CEILINGS order) per group of room types: tiles are most
#: likely in wet rooms and kitchens but appear in halls too, wood or carpet in most living spaces
FLOOR_PRIOR = {
    "wet": (0.20, 0.12, 0.10, 0.12, 0.10, 0.12, 0.05, 0.05, 0.02, 0.02, 0.02, 0.08),
    "kitchen": (0.12, 0.05, 0.10, 0.12, 0.12, 0.06, 0.12, 0.10, 0.08, 0.02, 0.02, 0.09),
    "hall": (0.08, 0.03, 0.08, 0.10, 0.08, 0.08, 0.14, 0.12, 0.10, 0.08, 0.06, 0.05),
    "utility": (0.08, 0.04, 0.04, 0.12, 0.06, 0.02, 0.06, 0.06, 0.04, 0.06, 0.04, 0.38),
    "living": (0.03, 0.02, 0.02, 0.04, 0.03, 0.04, 0.20, 0.16, 0.16, 0.14, 0.14, 0.02),
}
WALL_PRIOR = {
    "wet": (0.16, 0.10, 0.10, 0.12, 0.08, 0.08, 0.02, 0.04, 0.02, 0.02, 0.04, 0.22),
    "kitchen": (0.18, 0.14, 0.12, 0.10, 0.08, 0.08, 0.04, 0.04, 0.06, 0.02, 0.04, 0.10),
    "hall": (0.18, 0.14, 0.12, 0.10, 0.08, 0.10, 0.08, 0.06, 0.06, 0.02, 0.04, 0.02),
    "utility": (0.16, 0.08, 0.06, 0.06, 0.04, 0.08, 0.02, 0.02, 0.08, 0.20, 0.16, 0.04),
    "living": (0.16, 0.14, 0.12, 0.12, 0.10, 0.08, 0.10, 0.08, 0.06, 0.01, 0.02, 0.01),
}
WAINSCOT_PRIOR = {"wet": (0.6, 0.3, 0.1), "kitchen": (0.5, 0.3, 0.2), "hall": (0.1, 0.1, 0.8),
                  "utility": (0.4, 0.2, 0.4), "living": (0.05, 0.05, 0.9)}
#: chance a room's walls get a wainscot below WAINSCOT_HEIGHT (when they are not tiled already)
WAINSCOT_CHANCE = {"wet": 0.55, "kitchen": 0.35, "hall": 0.15, "utility": 0.1, "living": 0.08}
CEILING_PRIOR = {"wet": (0.6, 0.3, 0.1), "kitchen": (0.6, 0.25, 0.15), "hall": (0.6, 0.3, 0.1),
                 "utility": (0.5, 0.2, 0.3), "living": (0.65, 0.3, 0.05)}
ROOM_GROUPS = {
    "bathroom": "wet", "spa": "wet", "laundry room": "wet",
    "kitchen": "kitchen", "dining room": "kitchen", "bar": "kitchen",
    "hallway": "hall", "lobby": "hall", "staircase": "hall",
    "garage": "utility", "utility room": "utility", "gym": "utility",
}
#: how much of a room's material choice follows its group's prior; the rest is uniform over all
#: materials (so the rendering alone does not give the room away: measured by color-histogram)
PRIOR_STRENGTH = 0.4


@dataclass(frozen=True)
class RoomSurfaces:
    """The materials of a room's floor, walls, wall band below WAINSCOT_HEIGHT (or None) and ceiling."""

    floor: str
    wall: str
    wainscot: str | None
    ceiling: str


def _choose(rng: np.random.Generator, names: tuple[str, ...], prior: tuple[float, ...]) -> str:
    p = np.asarray(prior, dtype=np.float64)
    p = PRIOR_STRENGTH * p / p.sum() + (1 - PRIOR_STRENGTH) / len(names)
    return names[int(rng.choice(len(names), p=p / p.sum()))]


def choose_room_surfaces(label: str, rng: np.random.Generator) -> RoomSurfaces:
    """A room type's materials, drawn from its group's priors (mixed with a uniform choice)."""
    group = ROOM_GROUPS.get(label, "living")
    floor = _choose(rng, FLOORS, FLOOR_PRIOR[group])
    wall = _choose(rng, WALLS, WALL_PRIOR[group])
    wainscot = _choose(rng, WAINSCOTS, WAINSCOT_PRIOR[group])
    has_wainscot = rng.random() < WAINSCOT_CHANCE[group] and wall.startswith(("paint", "stucco", "wallpaper"))
    ceiling = _choose(rng, CEILINGS, CEILING_PRIOR[group])
    return RoomSurfaces(floor, wall, wainscot if has_wainscot else None, ceiling)


def miniworld_textures() -> Path:
    """The folder of miniworld's texture images, found without importing miniworld."""
    spec = importlib.util.find_spec(MINIWORLD)
    folder = Path(next(iter(spec.submodule_search_locations or ()), "")) / "textures" if spec else None
    if folder is None or not folder.is_dir():
        raise RoomenvError("the built-in houses' surface textures come from the miniworld package (PyPI, "
                           "Apache-2.0), which is not installed: pip install miniworld (scripts/setup.sh does)")
    return folder


def source(name: str) -> dict | None:
    """Where a material's image comes from, for a scene's metadata (None: drawn here)."""
    material = MATERIALS[name]
    if material.image in DRAWN:
        return None
    return {"texture": f"{material.image}.png", "package": MINIWORLD, "license": MINIWORLD_LICENSE}


@functools.cache
def texture(name: str) -> Image.Image:
    """The texture image of a material, TEXTURE_PIXELS square (deterministic: no house seed)."""
    material = MATERIALS[name]
    if material.image in DRAWN:
        grey = _drawn(material.image)
    else:
        path = miniworld_textures() / f"{material.image}.png"
        try:
            with Image.open(path) as image:
                grey = np.asarray(image.convert("RGB").resize((TEXTURE_PIXELS, TEXTURE_PIXELS), Image.LANCZOS),
                                  dtype=np.float64)
        except OSError as error:
            raise RoomenvError(f"{path}: miniworld's texture for material {name!r} cannot be read "
                               f"({error}): reinstall miniworld") from None
    if material.tint is not None:   # the image's brightness, about its mean, times the tint
        brightness = grey.mean(axis=2, keepdims=True)
        grey = np.asarray(material.tint, dtype=np.float64) * brightness / max(brightness.mean(), 1.0)
    return Image.fromarray(np.clip(grey, 0, 255).round().astype(np.uint8), "RGB")


def _drawn(kind: str) -> np.ndarray:
    """Carpet and wallpapers, grey about 200 (they are always tinted)."""
    n = TEXTURE_PIXELS
    rng = np.random.default_rng(sum(map(ord, kind)))
    y, x = np.mgrid[0:n, 0:n]
    if kind == "carpet":   # tufts: fine noise over a softer mottle
        mottle = np.kron(rng.normal(0, 5, (16, 16)), np.ones((n // 16, n // 16)))
        img = 200 + rng.normal(0, 10, (n, n)) + mottle
    elif kind == "wallpaper_stripes":   # two stripes a repeat, a thin line between
        img = 200 + 12 * (((x * 4) // n) % 2) - 30 * ((x % (n // 4)) < 3)
    else:   # wallpaper_dots: a small dot pattern on a half-drop grid
        cell = n // 8
        cx, cy = x % cell - cell / 2, (y + (x // cell % 2) * cell // 2) % cell - cell / 2
        img = 205 - 40 * (cx ** 2 + cy ** 2 < (cell / 6) ** 2)
    return np.repeat(np.asarray(img, dtype=np.float64)[..., None], 3, axis=2)


@functools.cache
def paintings() -> tuple[str, ...]:
    """The file names of miniworld's paintings (portraits by old masters), sorted."""
    return tuple(sorted(p.name for p in (miniworld_textures() / PAINTINGS).glob("*.png")))


@functools.cache
def painting(name: str, aspect: float) -> Image.Image:
    """A painting cropped about its middle to ``aspect`` (width / height), TEXTURE_PIXELS square
    (the picture's texture coordinates stretch it back to its frame)."""
    path = miniworld_textures() / PAINTINGS / name
    try:
        with Image.open(path) as image:
            image = image.convert("RGB")
    except OSError as error:
        raise RoomenvError(f"{path}: miniworld's painting cannot be read ({error}): reinstall miniworld") from None
    w, h = image.size
    if w / h > aspect:
        cw, ch = max(1, round(h * aspect)), h
    else:
        cw, ch = w, max(1, round(w / aspect))
    box = ((w - cw) // 2, (h - ch) // 2, (w - cw) // 2 + cw, (h - ch) // 2 + ch)
    return image.crop(box).resize((TEXTURE_PIXELS, TEXTURE_PIXELS), Image.LANCZOS)


def painting_source(name: str) -> dict:
    return {"texture": f"{PAINTINGS}/{name}", "package": MINIWORLD, "license": MINIWORLD_LICENSE}


def texture_scale(name: str) -> float:
    return MATERIALS[name].scale

