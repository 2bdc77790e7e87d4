"""Readers for the game texture sources of tools/build_textures.py.

UFO: Alien Invasion (Debian package ufoai-textures, fetched by
tools/fetch_ufoai_textures.sh): the game's map textures, a zip
(0textures.pk3), with the licence of every file in the package's
machine-readable Debian copyright file.

* `parse_debian_copyright` / `licence_for` read that file (DEP-5: the last
  `Files:` stanza whose patterns match a path decides its licence).
* `GAME_LICENCES` says which of its licences may ship in this
  GPL-3.0-or-later extension, and why the others may not.
* `UFOAI_RULES` gives a file's material category from its folder and name;
  `UFOAI_BY_EYE` names the category of files whose name does not say it
  ('floor012', 'wall041'), and `UFOAI_REJECTED_BY_EYE` the files that pass
  the automatic tests but that a designer would not take as an interior
  material swatch; both were decided on contact sheets of the images.

Everything here reads files and returns plain data; no output is written.
"""

from __future__ import annotations

import functools
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path

# --------------------------------------------------------------------------
# Debian machine-readable copyright files (DEP-5)
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class CopyrightStanza:
    files: tuple          # the glob patterns of its Files: field
    holders: tuple        # its Copyright: lines, one holder (or group of holders) each
    licence: str          # the short name on its License: line ('GPL-2+', 'CC-BY-3.0')


def _paragraph_fields(paragraph: str) -> dict[str, str]:
    """Fields of one DEP-5 paragraph; continuation lines are kept one per line."""
    fields: dict[str, str] = {}
    current = None
    for line in paragraph.splitlines():
        if line[:1] in (" ", "\t"):
            if current is not None:
                fields[current] += "\n" + line.strip()
        elif ":" in line:
            key, value = line.split(":", 1)
            current = key.strip()
            fields[current] = value.strip()
    return fields


def parse_debian_copyright(text: str) -> list[CopyrightStanza]:
    """The `Files:` stanzas of a machine-readable debian/copyright, in file order.

    The header paragraph and the stand-alone `License:` paragraphs (licence
    texts) have no Files field and are skipped. Only the first line of a
    License field is its name; the rest is the licence text.
    """
    out = []
    for paragraph in re.split(r"\n[ \t]*\n", text):
        f = _paragraph_fields(paragraph)
        if "Files" not in f or "License" not in f:
            continue
        holders = tuple(h for h in (x.strip() for x in f.get("Copyright", "").splitlines()) if h)
        out.append(CopyrightStanza(tuple(f["Files"].split()), holders, f["License"].splitlines()[0].strip()))
    return out


def _dep5_regex(pattern: str) -> str:
    return "".join(".*" if c == "*" else "." if c == "?" else re.escape(c) for c in pattern)


def dep5_match(pattern: str, path: str) -> bool:
    """DEP-5 patterns: `*` matches any characters, slashes included, `?` one character."""
    return re.fullmatch(_dep5_regex(pattern), path) is not None


@functools.lru_cache(maxsize=None)
def _stanza_matcher(stanza: CopyrightStanza) -> tuple[frozenset, re.Pattern | None]:
    """The literal paths of a stanza, and one regex for its wildcard patterns (files list thousands)."""
    literal = frozenset(p for p in stanza.files if "*" not in p and "?" not in p)
    wild = [_dep5_regex(p) for p in stanza.files if p not in literal]
    return literal, (re.compile("|".join(f"(?:{w})" for w in wild)) if wild else None)


def licence_for(path: str, stanzas: list[CopyrightStanza]) -> CopyrightStanza | None:
    """The stanza that decides a path's licence: the last one with a matching pattern."""
    for s in reversed(stanzas):
        literal, wild = _stanza_matcher(s)
        if path in literal or (wild is not None and wild.fullmatch(path)):
            return s
    return None


def holder_names(holders: tuple) -> list[str]:
    """The distinct people and groups of a stanza's Copyright lines, in first-seen order.

    The UFO:AI file joins the authors of one file with ';' ('Werner Höhrer
    (hoehrer);MCR'); spacing and quote style vary between copies of one name.
    """
    seen: dict[str, str] = {}
    for line in holders:
        for name in line.split(";"):
            name = re.sub(r"\s+", " ", name).strip()
            key = re.sub(r"['\"]", "", name).lower()
            if name and key not in seen:
                seen[key] = name
    return list(seen.values())


# Licences of game texture files, as their Debian copyright files name them:
# the SPDX identifier a swatch gets, or None where the file may not ship in a
# GPL-3.0-or-later extension.
GAME_LICENCES = {
    "GPL-2+": "GPL-2.0-or-later",          # may be used under GPL-3.0-or-later
    "GPL-3+": "GPL-3.0-or-later",
    "Expat": "MIT",                         # permissive, GPL-compatible; the notice ships in ATTRIBUTION.md
    "public-domain": "public-domain",
    "CC0-1.0": "CC0-1.0",
    "CC-BY-3.0": "CC-BY-3.0",               # attribution only, like the Sweet Home 3D libraries shipped already
    # left out
    "GPL-2": None,                          # GPL-2.0 only: no 'or later', incompatible with GPL-3.0
    "CC-BY-SA-3.0": None,                   # share-alike 3.0 (not 'or later'): not compatible with GPL-3.0
}


# --------------------------------------------------------------------------
# UFO: Alien Invasion
# --------------------------------------------------------------------------

UFOAI_PK3 = "0textures.pk3"
UFOAI_COPYRIGHT = "copyright"
UFOAI_PATH_PREFIX = "base/"        # the copyright file names 'base/textures/...', the pk3 'textures/...'
IMAGE_EXT = (".jpg", ".jpeg", ".png", ".tga")

# Maps that are not colour images of a material: normal, specular, gloss,
# height, glow/emission maps, and the paletted variants of the engine.
NOT_COLOUR_MAP = re.compile(r"_(nm|sm|gm|h|glow|bump|spec|norm|gloss|rm)$")

# Folder (exact) and name (regex, matched at the start of the file's stem) ->
# category, in order, the first match wins. None: not an interior material
# swatch (the comment says why); a category of "?" means the name does not
# say which material it is, and UFOAI_BY_EYE decides (or the file is left out).
UFOAI_RULES: list[tuple[str, str, str | None]] = [
    # whole folders that hold no interior material
    ("tex_nature", r"", None),             # grass, rock, ice, dirt, trees
    ("tex_streets", r"", None),            # road markings, kerbs, asphalt
    ("tex_vehicles", r"", None),
    ("tex_pics", r"", None),               # paintings, posters, graffiti
    ("tex_lights", r"", None),
    ("tex_doors", r"", None),
    ("tex_tech", r"", None),               # computers, screens
    ("tex_shop", r"", None),               # packaging, tills
    ("tex_common", r"", None),             # editor tool textures (clip, caulk, nodraw)
    ("tex_anim", r"", None),
    ("tex_ufo", r"", None),                # alien craft hull
    ("tex_alienb", r"", None),             # alien base: sci-fi panels and screens
    ("tex_dirt", r"", None),
    ("tex_terrain", r"", None),
    ("tex_buildings_snow", r"", None),     # snow-covered exterior walls
    ("tex_misc", r"", None),               # objects: books, signs, adverts, crates, phones
    ("tex_base", r"", None),               # the soldiers' base: sci-fi panels, signs, screens
    # objects, openings and decals inside the material folders (OBJECT_WORDS)
    ("*", "<objects>", None),
    # tex_buildings
    ("tex_buildings", r"carpet", "carpet"),
    ("tex_buildings", r"(concrete|cement|cemdrk|con_block|e8crete)", "concrete"),
    ("tex_buildings", r"(wall_brick|streetbricks|bricks?)", "concrete"),   # core groups brick with concrete
    ("tex_buildings", r"(floor_wood|wizwood|woodceiling|wall_wood)", "wood"),
    ("tex_buildings", r"(tile|tin_floor)", "tile"),
    ("tex_buildings", r"wallpaper", "wallpaper"),
    ("tex_buildings", r"(japwall|wall_tab)", "wallpaper"),   # paper wall panels of the Japanese houses
    ("tex_buildings", r"(metal|mtl_|pewter|rustpipes|met_panel)", "metal"),
    ("tex_buildings", r"(ceiling|plaster|wall_se|wall_dirt|surface)", "paint"),
    ("tex_buildings", r"(floor|wall|sfloor)", "?"),
    # tex_mattn: photographs of real buildings (mostly facades, some interiors)
    ("tex_mattn", r"(wall_bricks|brick)", "concrete"),
    ("tex_mattn", r"concrete", "concrete"),
    ("tex_mattn", r"carpet", "carpet"),
    ("tex_mattn", r"jute", "fabric"),
    ("tex_mattn", r"marmor", "stone"),      # German: marble
    ("tex_mattn", r"stone", "stone"),
    ("tex_mattn", r"(metal|rust|plate)", "metal"),
    ("tex_mattn", r"wood", "wood"),
    ("tex_mattn", r"(floor|wall)", "?"),
    # tex_material: the game's generic materials
    ("tex_material", r"c_", None),          # 16-32 px flat colour chips
    ("tex_material", r"(blue|green|red)_gray", None),   # 64 px flat colour chips
    ("tex_material", r"(circle|window|shell)", None),   # a disc decal, a window pane, shell casings
    ("tex_material", r"conc", "concrete"),
    ("tex_material", r"(metal|metall)", "metal"),
    ("tex_material", r"(s_wood|wood)", "wood"),
    # tex_furniture: brush textures of the maps' furniture
    ("tex_furniture", r"(textil|couch|jap_carpet)", "fabric"),   # upholstery and cloth
    ("tex_furniture", r"", None),           # fronts of cupboards, ovens, beds: one object each
    # tex_trak (Georges "TRaK" Grondin): industrial sci-fi set; its plain walls only
    ("tex_trak", r"trak4_brick", "concrete"),
    ("tex_trak", r"trak4_concrete", "concrete"),
    ("tex_trak", r"trak4_plaster", "paint"),
    ("tex_trak", r"", None),                # panels, crates, grates
    # tex_ctp1: all GPL-2.0-only, left out by licence before these rules
    ("tex_ctp1", r"", None),
]


# Names of things that are no material: objects, openings, signs, decals,
# outdoor surfaces, trims and the sci-fi panels; each matches at the start of
# a file's name and must not run on into more letters ('car' is not 'carpet').
OBJECT_WORDS = (
    r"sign\w*", r"advert\w*", "art", "pic", "poster", "graffiti", "banner", "window", "door", "japdoor",
    "light", "lamp", "screen", "tv", "clock", r"stripe\w*", "warning", "hazard", "vent", "fan", "grate",
    "grill", "grid", "pipes?", "pipe_flat", "pipe_tall", "wire", "fence", "railway", "track", "ladder",
    "step", "sp_stairs", r"plat(?:side|step|vert)?", "roof", "street", "sidewalk", "paving", "gully2?",
    "tire", "car", "truck", "container", "crate", "barrel", "automat", "bar", "phone2?", "klavier",
    "magazine", "newspaper", "notes", "market", "egypt", "minigolf", "tech", "cornice", "trim", "steelrope",
    "hay2?", "straw2?", "dung2?", "bark", "grass", "hedge", "rock", "sand", "dirt", "ground_dirt",
    "solar", "toilet", "drawer", "rack", "subway_berlin", "ind05[a-z]?", "ind05_pipe", r"wall_ind\w*",
    "trisec", "vertpanel", r"q1metal\w*", r"metalbridge\w*", r"pent_metalbridge\w*", r"clang\w*",
    r"9\w*", r"e8_\w*", r"d_tech\w*", r"t_wll\w*", r"mtl_fnce\w*", "metal_window", r"metal_duct\w*",
    "metal_cover", "con_trim", r"crate_\w*", "yellow_rust\w*", r"red\d_\d", "metcoil", "step",
)
_OBJECTS = re.compile(r"(?:%s)(?![a-z])" % "|".join(OBJECT_WORDS))


def ufoai_rule(folder: str, stem: str) -> tuple[str | None, str]:
    """(category, the rule's pattern) for a file; category None: not an interior material, '?': by eye."""
    for rule_folder, pattern, category in UFOAI_RULES:
        if rule_folder not in ("*", folder):
            continue
        hit = _OBJECTS.match(stem.lower()) if pattern == "<objects>" else re.match(pattern, stem.lower())
        if hit:
            return category, f"{rule_folder}:{pattern or '*'}"
    return None, "no rule"


# Category of the files whose name does not say it, decided on the contact
# sheets; folder/stem -> category. A '?' file not listed here is left out as
# no_category.
UFOAI_BY_EYE: dict[str, str] = {}

# Files that pass the licence, the rules and the tileability tests but are
# no interior material swatch, decided on the contact sheets; folder/stem -> why.
UFOAI_REJECTED_BY_EYE: dict[str, str] = {}


@dataclass(frozen=True)
class GameTexture:
    """One colour image of a game texture archive."""
    archive_path: str       # path inside the archive ('textures/tex_buildings/floor002.png')
    folder: str             # its folder ('tex_buildings')
    stem: str               # its name without extension ('floor002')
    data: bytes


def read_pk3(pk3: Path) -> list[GameTexture]:
    """The images of a Quake-style pk3 (a zip), sorted by path; the maps (normal, specular...) left out."""
    out = []
    with zipfile.ZipFile(pk3) as z:
        for name in sorted(z.namelist()):
            p = Path(name)
            if p.suffix.lower() not in IMAGE_EXT or len(p.parts) < 3:
                continue
            if NOT_COLOUR_MAP.search(p.stem.lower()):
                continue
            out.append(GameTexture(name, p.parts[-2], p.stem, z.read(name)))
    return out


def count_maps(pk3: Path) -> int:
    """How many images of the pk3 are normal/specular/... maps rather than colour images."""
    with zipfile.ZipFile(pk3) as z:
        return sum(1 for n in z.namelist()
                   if Path(n).suffix.lower() in IMAGE_EXT and NOT_COLOUR_MAP.search(Path(n).stem.lower()))
