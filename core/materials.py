"""Material categories: their physical parameters, tile sizes and how to guess one.

The paper takes reflectance from a material database because a category fixes
it far better than it fixes colour; this table is that database. Parameters
are Principled BSDF inputs.
"""

from __future__ import annotations

import functools
import json
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class MaterialCategory:
    name: str
    label: str
    roughness: float
    metallic: float = 0.0
    sheen: float = 0.0
    transmission: float = 0.0
    coat: float = 0.0
    tile_size_m: float = 1.0  # real-world width of one swatch when nothing better is known
    keywords: tuple = field(default=())  # prefixes of words that name the category
    whole_words: frozenset = frozenset()  # words that name it only as a whole word (short ones: "ek", "tra")
    # See RECOLOURABLE below.
    recolourable: bool = False


# The words that name each category, in the languages furniture files come in,
# are kept in material_words.json beside this file (see its "about").
WORDS_FILE = Path(__file__).with_name("material_words.json")
_VOCABULARY = json.loads(WORDS_FILE.read_text(encoding="utf-8"))["classes"]

CATEGORIES = (
    MaterialCategory("wood", "Wood", 0.55, coat=0.1, tile_size_m=1.0),
    MaterialCategory("fabric", "Fabric", 0.9, sheen=0.6, tile_size_m=0.5),
    MaterialCategory("leather", "Leather", 0.45, coat=0.2, tile_size_m=0.5),
    MaterialCategory("metal", "Metal", 0.3, metallic=1.0, tile_size_m=0.5),
    MaterialCategory("stone", "Stone / marble", 0.35, tile_size_m=1.0),
    MaterialCategory("tile", "Tile", 0.25, coat=0.3, tile_size_m=1.0),
    MaterialCategory("carpet", "Carpet / rug", 1.0, sheen=0.3, tile_size_m=1.0),
    MaterialCategory("plastic", "Plastic", 0.4, tile_size_m=0.5),
    MaterialCategory("glass", "Glass", 0.05, transmission=1.0, tile_size_m=1.0),
    MaterialCategory("paint", "Paint / plaster", 0.7, tile_size_m=2.0),
    MaterialCategory("wallpaper", "Wallpaper", 0.8, tile_size_m=0.7),
    MaterialCategory("concrete", "Concrete / brick", 0.85, tile_size_m=2.0),
)
CATEGORIES = tuple(replace(c, keywords=tuple(_VOCABULARY[c.name]["prefixes"]),
                           whole_words=frozenset(_VOCABULARY[c.name]["words"])) for c in CATEGORIES)

# Which categories come in any colour. A recolourable swatch gives the surface
# its texture (weave, grain, light and dark detail) and is written in the
# colour asked for (core/recolour.py): fabric, leather, carpet and wallpaper
# are dyed or printed, paint and plastic are made in any colour, and the
# library holds only a few of each (2 leathers, 23 wallpapers, 25 carpets), so
# picking by colour alone lands far from the colour asked for. The natural
# ones take their colour from what they are made of: wood, stone and marble,
# metal, concrete and brick, tile (fired clay and glazes, 199 real ones from
# beige to blue) and glass; they take the nearest real swatch and move only a
# little, inside the colours their category's swatches span.
RECOLOURABLE = tuple(name for name, entry in _VOCABULARY.items() if entry["recolourable"])
NATURAL = tuple(name for name, entry in _VOCABULARY.items() if not entry["recolourable"])

CATEGORIES = tuple(replace(c, recolourable=c.name in RECOLOURABLE) for c in CATEGORIES)
# Categories a flat colour serves as well as a swatch: glass shows what is behind it, not a texture, so a
# glass part written flat (with the category's transmission) is no shortfall of the library to warn about.
FLAT_BY_NATURE = ("glass",)
BY_NAME = {c.name: c for c in CATEGORIES}
NAMES = tuple(c.name for c in CATEGORIES)
DEFAULT_CATEGORY = "paint"


def category(name: str) -> MaterialCategory:
    try:
        return BY_NAME[name]
    except KeyError:
        raise KeyError(f"unknown material category {name!r}; known: {', '.join(NAMES)}") from None


def _words(text: str) -> list[str]:
    # Split camelCase and separators so 'WoodFloor_02' reads as 'wood floor 02'.
    text = re.sub(r"([a-z])([A-Z])", r"\1 \2", text)
    return [w for w in re.split(r"[^a-zA-Z\u00c0-\u024f]+", text.lower()) if w]


def _strip_accents(word: str) -> str:
    table = str.maketrans("áàâäãåéèêëíìîïóòôöõøúùûüñç", "aaaaaaeeeeiiiioooooouuuunc")
    return word.translate(table)


def name_words(text: str) -> tuple:
    """The words of a name as the vocabulary reads them: camelCase split, lower case, accents removed."""
    return tuple(_strip_accents(w) for w in _words(text))


@functools.lru_cache(maxsize=4096)
def guess_from_names(*names: str) -> str | None:
    """The category whose keywords the names mention, or None.

    Earlier names win over later ones, so pass the most specific first (a
    texture file name before a material name before an object name); within
    one name the longest keyword wins, so 'wallpaper' beats 'wall'.
    Remembered by the names: a room's copies of one model ask the same
    names once per part, and the vocabulary is fixed when the module loads.
    """
    for text in names:
        if not text:
            continue
        words = name_words(text)
        joined = " ".join(words)
        best, best_len = None, 0
        for cat in CATEGORIES:
            for key in cat.keywords:
                hit = key in joined if " " in key else any(w.startswith(key) for w in words)
                if hit and len(key) > best_len:
                    best, best_len = cat.name, len(key)
            for key in cat.whole_words.intersection(words):
                if len(key) > best_len:
                    best, best_len = cat.name, len(key)
        if best:
            return best
    return None


def looks_like_wood(color) -> bool:
    """A textured material in warm browns is wood far more often than anything else."""
    import colorsys

    r, g, b = (float(v) for v in np.asarray(color)[:3])
    hue, light, sat = colorsys.rgb_to_hls(r, g, b)
    return 0.03 <= hue <= 0.14 and 0.1 <= light <= 0.8 and sat >= 0.15


def guess_category(*names: str, color=None, metallic: float = 0.0, transmission: float = 0.0,
                   alpha: float = 1.0, textured: bool = False) -> str:
    """Best guess of a material's category from its names and its shading values.

    Names decide when they say something; otherwise shading does (a metallic
    material is metal, a transparent one glass, a brown texture wood);
    otherwise paint, the category whose swatches are closest to a flat colour.
    """
    by_name = guess_from_names(*names)
    if by_name:
        return by_name
    if metallic >= 0.5:
        return "metal"
    if transmission >= 0.5 or alpha < 0.5:
        return "glass"
    if textured and color is not None and looks_like_wood(color):
        return "wood"
    return DEFAULT_CATEGORY
