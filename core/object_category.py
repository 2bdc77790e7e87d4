"""Guessing an object's furniture category from its name, its size and its tag.

Furniture models come from catalogues in many languages, so names are read
as words (camelCase and separators split, accents dropped) and matched
against a small multilingual vocabulary; the longest, most specific keyword
wins ("coffee table" over "table", "armchair" over "chair", "Nachttisch" over
"Tisch"), and any furniture word beats a room-surface word ("Floor lamp" is a
lamp, "Wall shelf" a bookcase). A name alone can mislead, so the object's
size in metres must be plausible for the category: a 0.45 m tall box 2 m
wide is not a chair, and a bare "table" becomes a dining, coffee or side
table or a desk by its height and footprint. An explicit tag
(obj["fcol_category"], which the sample room sets) is trusted as is.

Pure Python: the Blender layer passes the name, `obj.dimensions` in metres
and the tag.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from . import roles
from .materials import _strip_accents, _words

# Keywords, accent-free and lowercase. A keyword matches a word it begins
# (plurals, "sofas", "chairs"); keywords of four letters or fewer must be the
# whole word or its plural ("lit", "mur", "cama"); keywords with a space match
# consecutive words; COMPOUND keywords also match inside a word (German
# compounds: "Esstisch", "Kleiderschrank", "Stehlampe"; a short one only at
# the word's end, "Doppelbett" but not "better").
KEYWORDS = {
    "armchair": ("armchair", "arm chair", "armchairs", "sillon", "butaca", "fauteuil", "poltrona", "sessel",
                 "recliner", "lounge chair", "club chair", "easy chair", "wingchair", "wing chair", "poltrone"),
    "chair": ("chair", "silla", "chaise", "stuhl", "sedia", "sedie", "cadeira", "stool", "taburete", "tabouret",
              "hocker", "sgabello", "banqueta"),
    "sofa": ("sofa", "couch", "canape", "divano", "settee", "loveseat", "love seat", "sectional", "divan",
             "chesterfield"),
    "dining_table": ("dining table", "dinner table", "kitchen table", "mesa comedor", "mesa de comedor",
                     "table a manger", "esstisch", "tavolo da pranzo", "mesa de jantar"),
    "coffee_table": ("coffee table", "cocktail table", "tea table", "mesa de centro", "mesa centro", "mesa baja",
                     "table basse", "tavolino da caffe", "couchtisch", "wohnzimmertisch", "coffeetable"),
    "side_table": ("side table", "end table", "sidetable", "mesa auxiliar", "mesa lateral", "table d appoint",
                   "gueridon", "beistelltisch", "tavolino", "console table"),
    "desk": ("desk", "escritorio", "bureau", "scrivania", "schreibtisch", "writing table", "computer table",
             "office table"),
    "bed": ("bed", "beds", "cama", "camas", "lit", "lits", "letto", "bett", "futon", "crib", "cuna", "berco",
            "bunk"),
    "nightstand": ("nightstand", "night stand", "bedside table", "bedside cabinet", "nightable", "night table",
                   "bedside", "mesita de noche",
                   "mesilla", "mesita", "table de chevet", "chevet", "comodino", "nachttisch", "nachtkastchen",
                   "nachtschrank"),
    "cabinet": ("cabinet", "dresser", "cupboard", "sideboard", "commode", "chest of drawers", "drawers",
                "comoda", "cassettiera", "credenza", "aparador", "kommode", "schrank", "buffet", "vitrine",
                "mueble", "meuble", "armadietto", "madia", "highboard", "lowboard"),
    "wardrobe": ("wardrobe", "armario", "armoire", "closet", "guardaroba", "guardarropa", "kleiderschrank",
                 "garderobe", "penderie", "roupeiro"),
    "bookcase": ("bookcase", "bookshelf", "book shelf", "shelf", "shelves", "shelving", "estanteria", "estante",
                 "librero", "etagere", "bibliotheque", "libreria", "scaffale", "regal", "bucherregal"),
    "tv_stand": ("tv stand", "tv unit", "tv cabinet", "tv table", "tv bench", "tv console", "tvstand",
                 "media console", "media unit", "mueble tv", "meuble tv", "mobile tv", "fernsehtisch",
                 "tv board", "tv-board"),
    "lamp": ("lamp", "lampe", "lampara", "lampada", "lampadaire", "lampadario", "light", "luminaire",
             "chandelier", "sconce", "applique", "leuchte", "flexo", "desklamp", "floorlamp",
             "tablelamp", "lampshade"),
    "curtain": ("curtain", "drape", "cortina", "rideau", "tenda", "tende", "vorhang", "gardine", "blind"),
    "rug": ("rug", "carpet", "tatami", "alfombra", "tapis", "tappeto", "teppich", "tapete", "doormat",
            "felpudo"),
    "wall": ("wall", "pared", "mur", "muro", "mure", "parete", "wand", "muur"),
    "floor": ("floor", "suelo", "piso", "sol", "pavimento", "boden", "ground", "parquet", "vloer"),
}

# "Tisch", "Mesa", "Table" and the like say only that it is some table: the
# size decides which (by TABLE_ORDER when several fit).
GENERIC_TABLE = ("table", "mesa", "tisch", "tavolo", "tavola", "tafel", "bord", "stol")
TABLE_ORDER = ("dining_table", "desk", "side_table", "coffee_table")

COMPOUND = frozenset({"tisch", "schrank", "stuhl", "sessel", "lampe", "leuchte", "regal", "bett", "teppich",
                      "vorhang", "gardine", "boden", "wand", "sofa", "couch", "kommode", "hocker"})

SHORT = 4  # keywords this short must be a whole word (or its plural)

# Plausible size per category: (height, longer horizontal side, shorter
# horizontal side), each (min, max) in metres, for the object upright as
# modelled. Generous: catalogues hold bar stools, bunk beds and L-sofas;
# SLACK widens every range further.
SIZES = {
    "chair": ((0.4, 1.35), (0.3, 0.85), (0.25, 0.85)),
    "armchair": ((0.5, 1.35), (0.5, 1.4), (0.45, 1.3)),
    "sofa": ((0.45, 1.3), (1.0, 4.5), (0.55, 3.5)),
    "dining_table": ((0.6, 1.15), (0.6, 4.0), (0.5, 1.8)),
    "side_table": ((0.3, 0.85), (0.2, 0.9), (0.2, 0.9)),
    "coffee_table": ((0.15, 0.6), (0.4, 2.0), (0.3, 1.4)),
    "desk": ((0.6, 1.3), (0.7, 3.0), (0.4, 1.6)),
    "bed": ((0.2, 2.2), (1.6, 3.0), (0.6, 2.6)),
    "nightstand": ((0.25, 0.9), (0.25, 0.9), (0.2, 0.7)),
    "cabinet": ((0.3, 2.6), (0.3, 3.5), (0.2, 1.0)),
    "wardrobe": ((1.2, 3.0), (0.4, 5.0), (0.3, 1.0)),
    "bookcase": ((0.2, 3.0), (0.25, 5.0), (0.1, 0.8)),
    "tv_stand": ((0.2, 1.0), (0.5, 3.5), (0.2, 0.8)),
    "lamp": ((0.05, 2.4), (0.05, 1.2), (0.05, 1.2)),
    "curtain": ((0.5, 4.0), (0.2, 8.0), (0.0, 0.6)),
    "rug": ((0.0, 0.08), (0.4, 8.0), (0.3, 6.0)),
    "wall": ((1.5, 10.0), (0.3, 50.0), (0.0, 0.6)),
    "floor": ((0.0, 0.4), (1.0, 50.0), (0.5, 50.0)),
}
SLACK = 1.2


@dataclass(frozen=True)
class Guess:
    category: str | None  # a core.roles category name, or None when nothing fits
    source: str           # "tag", "name", "size" or "none"
    reason: str           # one line for the user


def _tokens(name: str) -> list[str]:
    return [_strip_accents(w) for w in _words(name or "")]


ROMANCE_LINKS = frozenset({"de", "del", "da", "di", "della", "dello", "du", "des", "pour", "per", "para", "con",
                           "a", "al", "alla"})


@dataclass(frozen=True)
class _Match:
    category: str
    key: str
    start: int      # first token matched
    stop: int       # one past the last token matched
    inner_end: int  # where in its (last) token the keyword ends: a compound's head comes last


def _find(key: str, tokens: list[str]):
    """(start, stop, inner_end) of every place the keyword matches the tokens."""
    if " " in key:
        parts = key.split()
        n = len(parts)
        for i in range(len(tokens) - n + 1):
            window = tokens[i:i + n]
            if window[:-1] == parts[:-1] and window[-1].startswith(parts[-1]):
                yield i, i + n, len(parts[-1])
        return
    for i, word in enumerate(tokens):
        if len(key) <= SHORT:
            if word in (key, key + "s", key + "es"):
                yield i, i + 1, len(key)
            elif key in COMPOUND and word.endswith(key):  # a short compound head ends the word: "Doppelbett"
                yield i, i + 1, len(word)
        elif word.startswith(key):
            yield i, i + 1, len(key)
        elif key in COMPOUND and key in word:
            yield i, i + 1, word.rfind(key) + len(key)


def _all_matches(tokens: list[str]) -> list[_Match]:
    found = []
    for cat, keys in list(KEYWORDS.items()) + [("table", GENERIC_TABLE)]:
        for key in keys:
            found.extend(_Match(cat, key, *where) for where in _find(key, tokens))
    return found


def _beats(a: _Match, b: _Match) -> bool:
    """Whether match a, overlapping b, is the more specific reading of the same words."""
    a_tokens, b_tokens = a.stop - a.start, b.stop - b.start
    if a_tokens != b_tokens:
        return a_tokens > b_tokens
    if len(a.key) != len(b.key):
        return len(a.key) > len(b.key)
    return a.inner_end > b.inner_end


def name_candidates(name: str) -> list[tuple[str, str]]:
    """(category, keyword) pairs the name mentions, the likeliest first; generic tables as "table".

    Overlapping matches keep the more specific ("coffee table" over "table",
    "Nachttisch" over "Tisch", in a compound its last keyword: "Wandregal" is
    a shelf). Of the words left, the head noun wins: the last in English and
    German ("bedside lamp", "dining chair"), the first where a Romance
    connector links them ("lampara de mesa", "lampe de chevet"). Any
    furniture word beats a room-surface word ("floor lamp", "wall shelf").
    """
    tokens = _tokens(name)
    matches = _all_matches(tokens)
    if not matches:
        return []
    furniture = [m for m in matches if m.category == "table" or not roles.BY_NAME[m.category].surface]
    pool = furniture or matches
    kept = [m for m in pool
            if not any(o is not m and o.start <= m.start and m.stop <= o.stop and _beats(o, m) for o in pool)]
    romance = any(t in ROMANCE_LINKS for t in tokens)
    kept.sort(key=lambda m: ((m.start if romance else -m.stop), -len(m.key)))
    ranked = kept + sorted((m for m in matches if m not in kept), key=lambda m: -len(m.key))
    out, seen = [], set()
    for m in ranked:
        if m.category not in seen:
            seen.add(m.category)
            out.append((m.category, m.key))
    return out


def _shape(dimensions) -> tuple[float, float, float] | None:
    if dimensions is None:
        return None
    try:
        x, y, z = (float(v) for v in dimensions)
    except (TypeError, ValueError):
        return None
    if not all(v == v and abs(v) != float("inf") and v >= 0 for v in (x, y, z)):
        return None
    return z, max(x, y), min(x, y)


def plausible(category: str, dimensions) -> bool:
    """Whether an object of this size (x, y, z in metres; None: unknown) can be of the category."""
    shape = _shape(dimensions)
    if shape is None or category not in SIZES:
        return True
    return all(low / SLACK <= value <= high * SLACK for value, (low, high) in zip(shape, SIZES[category]))


def misfit(category: str, dimensions) -> float:
    """How far outside the category's usual sizes (without slack) an object lies: 0 inside them."""
    shape = _shape(dimensions)
    if shape is None or category not in SIZES:
        return 0.0
    total = 0.0
    for value, (low, high) in zip(shape, SIZES[category]):
        if value < low:
            total += (low - value) / max(low, 1e-6)
        elif value > high:
            total += (value - high) / max(high, 1e-6)
    return total


def describe_size(dimensions) -> str:
    shape = _shape(dimensions)
    if shape is None:
        return "of unknown size"
    h, long_side, short_side = shape
    return f"{h:.2f} m tall, {long_side:.2f} x {short_side:.2f} m"


def _surface_by_size(dimensions) -> str | None:
    """A thin plane is a floor (lying) or a wall (standing), whatever it is called."""
    shape = _shape(dimensions)
    if shape is None:
        return None
    h, long_side, short_side = shape
    if h <= 0.02 and long_side >= 1.5 and short_side >= 1.0:
        return "floor"
    if short_side <= 0.02 and h >= 2.0 and long_side >= 1.0:
        return "wall"
    return None


def guess(name: str, dimensions=None, tag: str | None = None) -> Guess:
    """The category of an object called `name`, `dimensions` (x, y, z) metres in size, tagged `tag`."""
    if isinstance(tag, str) and tag in roles.BY_NAME:
        return Guess(tag, "tag", f"tagged {tag}")
    size = describe_size(dimensions)
    rejected = []
    for cat, key in name_candidates(name):
        if cat == "table":
            fits = sorted((t for t in TABLE_ORDER if plausible(t, dimensions)),
                          key=lambda t: (misfit(t, dimensions), TABLE_ORDER.index(t)))
            if fits:
                chosen = fits[0]
                return Guess(chosen, "name", f"named '{key}', {size}: {roles.BY_NAME[chosen].label.lower()}")
            rejected.append("a table")
            continue
        if plausible(cat, dimensions):
            return Guess(cat, "name", f"named '{key}'")
        rejected.append(f"a {roles.BY_NAME[cat].label.lower()}")
    surface = _surface_by_size(dimensions)
    if surface is not None:
        return Guess(surface, "size", f"a thin plane, {size}")
    if rejected:
        return Guess(None, "none", f"named like {' or '.join(rejected)}, but {size} is not its size")
    return Guess(None, "none", "the name says nothing about its category" if _tokens(name) else "no name")


def guess_category(name: str, dimensions=None, tag: str | None = None) -> str | None:
    return guess(name, dimensions, tag).category


_NUMBERED = re.compile(r"\.\d{3,}$")


def base_name(name: str) -> str:
    """A Blender object name without its duplicate suffix ("Chair.001" -> "Chair")."""
    return _NUMBERED.sub("", name or "")
