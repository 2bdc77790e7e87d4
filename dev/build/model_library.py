"""Build the labelled model library (the paper's model database) from the Sweet Home 3D furniture.

    .venv/bin/python -m dev.build.model_library [--sh3d .cache/sh3d]
        [--out .cache/fcol-database/models] [--quick] [--contact-sheets] [--jobs N]

--quick builds three models (a chair, a table, a bed) into models-quick/;
--contact-sheets also writes .cache/fcol-database/contact_sheets/<category>.png
(about two minutes with the bpy module; the build itself needs no Blender).

Steps, each a small function below:
  1. Catalogs: every PluginFurnitureCatalog.properties under <sh3d>/catalogs and
     the application's DefaultFurnitureCatalog.properties (its models are
     unzipped from the jar). A catalog entry's English name (its French name
     where the English one is ambiguous) and size map it to one of OUR
     categories (core/roles.py) by CATEGORY_RULES, or skip it.
  2. Per model: the OBJ/MTL (core/obj.py), oriented and sized as Sweet Home 3D
     shows it, in metres with Z up (front towards -Y); connected components
     after welding (core/components.py); the designer's material of each
     component (area majority); a part role per component from the category's
     vocabulary: overrides > names > rules > grouping > default (see
     `label_components`). The source of every label is recorded.
  3. --contact-sheets: a grid per category of role-coloured renders beside the
     designer's colours (Workbench), to review the labels by eye.
  4. Split by catalog (TEST_CATALOGS): the test models are never trained on.
  5. Output: <out>/index.json and one <out>/<id>.npz per model (no pickle).
  6. A model that cannot be used is skipped with a log line and counted by reason.
  7. Cache: <out>/cache/<id>.json holds each model's record under a key of its
     OBJ/MTL bytes, RULES_VERSION and overrides entry; a rerun redoes only what
     changed. Every write is a temp file + rename, so an interrupted build resumes.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import struct
import sys
import tempfile
import time
import zipfile
from collections import Counter, defaultdict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dev.args import Parser
from dev.blender_output import quiet_stdout
from dev.files import replacing, write_bytes, write_json
from dev.paths import DATABASE, DATABASE_CACHE, ROOT, SH3D
from furniture_colorizer.core import components as comp
from furniture_colorizer.core import materials, roles
from furniture_colorizer.core import obj as objreader

SCHEMA = "furniture_colorizer.model_library"
SCHEMA_VERSION = 1
# The rules' version: a revision number plus a hash of the code that makes a
# record (this file and the core modules it uses), so editing a rule rebuilds
# every model and nothing stale survives in the cache.
RULES_REVISION = 2
_RULE_SOURCES = ("dev/build/model_library.py", "core/obj.py", "core/components.py", "core/materials.py",
                 "core/roles.py")


def _rules_hash() -> str:
    """Hash of the rule sources; the contact-sheet code of this file is left out (it changes no record)."""
    h = hashlib.sha256()
    for name in _RULE_SOURCES:
        text = (ROOT / name).read_text(encoding="utf-8")
        text = re.sub(r"# --- 3\. contact sheets.*?# --- 5\. the index", "", text, flags=re.DOTALL)
        h.update(text.encode("utf-8"))
    return h.hexdigest()[:10]


RULES_VERSION = f"{RULES_REVISION}-{_rules_hash()}"

OVERRIDES_PATH = DATABASE / "overrides" / "roles.json"
JAR_IN_PKG = Path("pkg/usr/share/sweethome3d/sweethome3d.jar")
DEFAULT_CATALOG = Path("jar/com/eteks/sweethome3d/io/DefaultFurnitureCatalog.properties")
DEFAULT_MTL = Path("jar/default_materials.mtl")  # written from the jar's OBJ loader, see ensure_jar_models

# Catalog folder -> (id slug, licence). Licences from the Debian copyright file
# (catalogs/COPYRIGHT-furniture) and the default catalog's OBJ headers.
LIBRARIES = {
    "BlendSwap-CC-0": ("blendswap-cc0", "CC0-1.0"),
    "BlendSwap-CC-BY": ("blendswap-ccby", "CC-BY-3.0"),
    "KatorLegaz": ("katorlegaz", "CC-BY-3.0-US"),
    "Reallusion": ("reallusion", "CC-BY-3.0-US"),
    "Scopia": ("scopia", "CC-BY-3.0"),
    "Default": ("default", "GPL-2.0-or-later OR CC-BY-3.0"),
}

BLENDSWAP_ATTRIBUTION = re.compile(r"Creative Commons Attribution (\d\.\d)")


def model_licence(library: str, obj_path: Path) -> str:
    """The catalog's licence, unless the model's own Blend Swap licence file says otherwise.

    Two models of the "CC-0" Blend Swap catalog (winchesterArmchair and
    winchesterSofa) carry licence files saying Creative Commons Attribution 3.0.
    """
    for licence_file in sorted(obj_path.parent.glob("*LICENSE*")):
        text = licence_file.read_text(encoding="utf-8", errors="replace")
        found = BLENDSWAP_ATTRIBUTION.search(text)
        if found:
            return f"CC-BY-{found.group(1)}"
    return LIBRARIES[library][1]


# The test set is whole catalogs, so no designer's style, modelling habits or
# naming language leaks from training into testing. BlendSwap-CC-BY (many
# designers, English names) and KatorLegaz (one studio, English names) hold
# about a quarter of the labelled models and cover most categories; the
# training side keeps Scopia (Spanish/Catalan names), BlendSwap-CC-0 and the
# default catalog (French names), the largest and most varied.
TEST_CATALOGS = ("BlendSwap-CC-BY", "KatorLegaz")

QUICK_IDS = ("sh3d-blendswap-cc0-oakChair", "sh3d-blendswap-cc0-oakTable", "sh3d-blendswap-cc0-bed1")

# --- 1. catalogs ---------------------------------------------------------------------------------------------


@dataclass
class Entry:
    """One piece of furniture of a catalog."""

    library: str  # catalog folder name, or "Default"
    index: int  # N of the catalog's key#N
    name: str  # English name
    sh3d_category: str
    model: str  # model path as the catalog writes it
    width: float  # cm, Sweet Home 3D's x
    depth: float  # cm, Sweet Home 3D's z
    height: float  # cm, Sweet Home 3D's y (up)
    creator: str = ""
    rotation: tuple | None = None  # modelRotation, 3x3 row-major
    localized: dict = field(default_factory=dict)  # language -> name

    @property
    def folder(self) -> str:
        """The model's folder name, or its file stem when models share a folder (the jar)."""
        parts = self.model.strip("/").split("/")
        if self.library == "Default" or len(parts) < 3:
            return Path(parts[-1]).stem
        return parts[-2]

    @property
    def id(self) -> str:
        return f"sh3d-{LIBRARIES[self.library][0]}-{self.folder}"


def read_properties(path) -> dict:
    """A Java .properties file: latin-1, `\\uXXXX` escapes, `\\` line continuations, `#`/`!` comments."""
    text = Path(path).read_bytes().decode("latin-1")
    props: dict = {}
    logical = ""
    for raw in text.splitlines():
        line = raw.lstrip()
        if not logical and (not line or line[0] in "#!"):
            continue
        # An odd number of trailing backslashes continues the line.
        trailing = len(line) - len(line.rstrip("\\"))
        if trailing % 2 == 1:
            logical += line[:-1]
            continue
        logical += line
        match = re.match(r"((?:[^=:\s\\]|\\.)+)\s*[=:\s]\s*(.*)$", logical)
        if match:
            props[_unescape(match.group(1))] = _unescape(match.group(2))
        logical = ""
    return props


def _unescape(value: str) -> str:
    def replace(match):
        s = match.group(1)
        if s.startswith("u"):
            return chr(int(s[1:], 16))
        return {"t": "\t", "n": "\n", "r": "\r", "f": "\f"}.get(s, s)

    return re.sub(r"\\(u[0-9a-fA-F]{4}|.)", replace, value)


def _number(value, default=0.0) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return default


def catalog_entries(library: str, properties: dict, localized: dict | None = None) -> list:
    """The Entries of one catalog's properties (keys `name#N`, `model#N`, ...)."""
    indices = sorted({int(k.split("#")[1]) for k in properties if k.startswith("model#") and k.split("#")[1].isdigit()})
    entries = []
    for n in indices:
        get = lambda key: properties.get(f"{key}#{n}", "")  # noqa: E731
        rotation = None
        if get("modelRotation"):
            values = [_number(v) for v in get("modelRotation").split()]
            if len(values) == 9:
                rotation = tuple(values)
        entries.append(Entry(
            library=library, index=n, name=get("name").strip(), sh3d_category=get("category").strip(),
            model=get("model").strip(), width=_number(get("width")), depth=_number(get("depth")),
            height=_number(get("height")), creator=get("creator").strip(), rotation=rotation,
            localized={lang: p.get(f"name#{n}", "") for lang, p in (localized or {}).items()},
        ))
    return entries


LOCALIZED_LANGUAGES = ("fr", "es", "it", "de")


def _localized(folder: Path, stem: str) -> dict:
    out = {}
    for lang in LOCALIZED_LANGUAGES:
        path = folder / f"{stem}_{lang}.properties"
        if path.is_file():
            out[lang] = read_properties(path)
    return out


def list_entries(sh3d: Path) -> list:
    """Every catalog entry: the plugin libraries (sorted by name), then the default catalog."""
    entries = []
    for folder in sorted((sh3d / "catalogs").iterdir()) if (sh3d / "catalogs").is_dir() else ():
        props = folder / "PluginFurnitureCatalog.properties"
        if folder.name in LIBRARIES and props.is_file():
            entries += catalog_entries(folder.name, read_properties(props),
                                       _localized(folder, "PluginFurnitureCatalog"))
    default = sh3d / DEFAULT_CATALOG
    if default.is_file():
        entries += catalog_entries("Default", read_properties(default),
                                   _localized(default.parent, "DefaultFurnitureCatalog"))
    return entries


def model_path(sh3d: Path, entry: Entry) -> Path:
    """Where an entry's model file lies in the cache."""
    if entry.library == "Default":
        return sh3d / "jar" / entry.model.lstrip("/")
    return sh3d / "catalogs" / entry.library / entry.model.lstrip("/")


def ensure_jar_models(sh3d: Path, log) -> None:
    """Unzip the default catalog's models and the OBJ loader's built-in materials from the jar.

    The default catalog's OBJ files name materials (amber, flgrey, ...) that no
    MTL defines: Sweet Home 3D's OBJLoader carries them as one string constant,
    which is copied out of the class file into DEFAULT_MTL.
    """
    jar = sh3d / JAR_IN_PKG
    if not jar.is_file():
        log(f"no application jar at {jar}: the default catalog is left out")
        return
    resources = "com/eteks/sweethome3d/io/resources/"
    with zipfile.ZipFile(jar) as zf:
        for info in zf.infolist():
            name = info.filename
            if not name.startswith(resources) or name.endswith("/") or "/examples/" in name:
                continue
            target = sh3d / "jar" / name
            if not target.is_file() or target.stat().st_size != info.file_size:
                target.parent.mkdir(parents=True, exist_ok=True)
                write_bytes(target, zf.read(info))
        mtl = sh3d / DEFAULT_MTL
        if not mtl.is_file():
            text = _class_string_constant(zf.read("com/eteks/sweethome3d/j3d/OBJLoader.class"), b"newmtl amber")
            if text:
                write_bytes(mtl, text.encode("utf-8"))
            else:
                log("the OBJ loader's default materials were not found in the jar")


def _class_string_constant(data: bytes, needle: bytes) -> str | None:
    """The first UTF-8 constant of a Java class file that contains `needle`."""
    count = struct.unpack(">H", data[8:10])[0]
    i, k = 10, 1
    sizes = {3: 4, 4: 4, 5: 8, 6: 8, 7: 2, 8: 2, 9: 4, 10: 4, 11: 4, 12: 4, 15: 3, 16: 2, 17: 4, 18: 4, 19: 2, 20: 2}
    while k < count:
        tag = data[i]
        if tag == 1:
            length = struct.unpack(">H", data[i + 1:i + 3])[0]
            value = data[i + 3:i + 3 + length]
            if needle in value:
                return value.decode("utf-8", errors="replace")
            i += 3 + length
        elif tag in sizes:
            i += 1 + sizes[tag]
            k += 1 if tag in (5, 6) else 0  # longs and doubles take two slots
        else:
            return None
        k += 1
    return None


# --- category mapping ----------------------------------------------------------------------------------------

# Sweet Home 3D categories that never hold our furniture.
SKIP_SH3D_CATEGORIES = {"Doors and windows", "Characters", "Vehicles", "Staircases"}

# Rules on the lower-cased English name, first match wins. A category of None
# skips the entry (the reason is the comment's gist). "table" is resolved by
# `table_kind` (French name, then size).
CATEGORY_RULES = (
    # Things whose names hold a furniture word but are something else.
    (r"pool table|football table|table tennis|table fan|workbench|abdominal bench|chopping board|tablet"
     r"|wheelchair|deck chair|beach chair|pool lounge|air mattress|sleeping bag|opened convertible"
     r"|chest freezer|hanger|clothes rack|clothes horse|living room$|\bbath\b", None),
    # Lights that are fittings, not lamps with a base/stem/shade (streets, tubes, spots, candles).
    (r"street|lamppost|park light|porch light|flashlight|fluorescent|light source|track light|spotlight"
     r"|candle|stone lantern|outdoor lamp|camping lamp|lamp artwork", None),
    (r"lamp|\blight\b|lantern|chandelier|uplight|sconce", "lamp"),
    (r"curtain|drape|blind$", "curtain"),  # venetian and window blinds: slats hang from a rail like a curtain
    (r"\brugs?\b|carpet|doormat|bath ?mat|tatami", "rug"),  # a tatami mat lies on the floor with a border
    (r"sofa|couch|settee|loveseat", "sofa"),
    (r"armchair|arm chair|relax chair|ottoman|recliner", "armchair"),
    # Stools, bar and high chairs, class seats, a piano stool; benches ('bank' in Scopia's
    # English) are seats for several without upholstery: seat, back, legs, frame.
    (r"chair|stool|\bseat\b|\bbench\b|\bbank$", "chair"),
    (r"bedside|nightstand|night table", "nightstand"),
    (r"\bbeds?\b|crib|cradle|^futon$", "bed"),  # bunk, child, baby, loft, captain's, mezzanine, day beds
    (r"wardrobe|closet|armoire", "wardrobe"),
    (r"\btv\b (stand|unit|cabinet)|television cabinet|media (unit|cabinet)", "tv_stand"),
    # Kitchen and bathroom cabinets, dressers, chests, islands, vanities.
    (r"cabinet|cupboard|dresser|^chest$|drawers|vanity|^island|sideboard|commode|dressing table|changing table"
     r"|^sink$|locker|^trunc?k$", "cabinet"),
    (r"bookcase|bookshelf|shel(f|ves|ving)", "bookcase"),
    (r"desk|technical table|office table", "desk"),
    (r"coffee table|cocktail table|low table", "coffee_table"),
    (r"side table|end table", "side_table"),
    (r"children table|child table", "dining_table"),  # a child's table is a small dining table, not a coffee table
    (r"table", "table"),
)

# French names (the catalogs' author writes them first) that settle what an English "table" is.
FRENCH_TABLE_NAMES = (
    (r"\bbureau\b", "desk"),
    (r"table basse", "coffee_table"),
    (r"table de (nuit|chevet)", "nightstand"),
    (r"gu[ée]ridon|bout de canap", "side_table"),
)


def table_kind(entry: Entry) -> str:
    """dining, coffee, side table or desk for an entry named just 'table'."""
    french = entry.localized.get("fr", "").lower()
    for pattern, category in FRENCH_TABLE_NAMES:
        if re.search(pattern, french):
            return category
    if entry.sh3d_category == "Office":
        return "desk"
    if entry.height < 55:  # coffee tables are knee height; dining tables 70-80 cm
        return "coffee_table"
    if max(entry.width, entry.depth) <= 70:  # a small top at table height
        return "side_table"
    return "dining_table"


def map_category(entry: Entry) -> tuple:
    """(our category or None, the reason) for a catalog entry."""
    if entry.sh3d_category in SKIP_SH3D_CATEGORIES:
        return None, f"sh3d category {entry.sh3d_category}"
    name = entry.name.lower()
    for pattern, category in CATEGORY_RULES:
        if re.search(pattern, name):
            if category == "table":
                return table_kind(entry), f"table by french name/size ({pattern})"
            return category, pattern if category else f"excluded ({pattern[:40]})"
    return None, "no furniture rule matches"


# --- 2. geometry ---------------------------------------------------------------------------------------------


def to_metres_z_up(vertices: np.ndarray, entry: Entry) -> np.ndarray:
    """The model as Sweet Home 3D shows it: rotated, sized to the catalog, in metres, Z up.

    Sweet Home 3D applies modelRotation, then scales the bounding box to the
    catalog's width (x), height (y) and depth (z); the files' units vary
    (cm, m, inches), the catalog size does not. Y-up to Z-up keeps the front
    (+z in Sweet Home 3D) facing -Y, Blender's front view.
    """
    v = np.asarray(vertices, dtype=np.float64)
    if entry.rotation is not None:
        v = v @ np.asarray(entry.rotation, dtype=np.float64).reshape(3, 3).T
    lo, hi = v.min(axis=0), v.max(axis=0)
    extent = np.where(hi - lo > 1e-12, hi - lo, 1.0)
    target = np.array([entry.width, entry.height, entry.depth], dtype=np.float64)
    scale = np.where(target > 0, target / extent, 1.0)  # a missing size keeps the file's units (cm)
    v = (v - (lo + hi) / 2) * scale
    v[:, 1] -= v[:, 1].min()  # standing on the floor
    out = np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1) / 100.0
    return out


def triangle_geometry(vertices: np.ndarray, triangles: np.ndarray) -> tuple:
    """Area and unit normal per triangle."""
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    cross = np.cross(b - a, c - a)
    norm = np.linalg.norm(cross, axis=1)
    normals = cross / np.where(norm > 0, norm, 1.0)[:, None]
    return norm / 2, normals


@dataclass
class Features:
    """Per-component geometry in the model's frame, relative to the model's bounding box."""

    area: np.ndarray  # (C,) m^2
    lo: np.ndarray  # (C, 3) bounding box, metres
    hi: np.ndarray
    size: np.ndarray  # model bounding-box size (3,)
    flat_up: np.ndarray  # (C,) area-weighted |n_z|: 1 for horizontal surfaces, 0 for vertical ones
    model_lo: np.ndarray  # (3,) the model's bounding-box corner

    @property
    def n(self) -> int:
        return len(self.area)

    @property
    def extent(self) -> np.ndarray:
        return self.hi - self.lo

    @property
    def rel_lo(self) -> np.ndarray:
        return (self.lo - self.model_lo) / self.size

    @property
    def rel_hi(self) -> np.ndarray:
        return (self.hi - self.model_lo) / self.size

    @property
    def rel_center(self) -> np.ndarray:
        return (self.rel_lo + self.rel_hi) / 2

    @property
    def rel_extent(self) -> np.ndarray:
        return self.extent / self.size

    @property
    def footprint(self) -> np.ndarray:
        """Share of the model's x-y footprint the component's box covers."""
        return self.rel_extent[:, 0] * self.rel_extent[:, 1]

    @property
    def fill(self) -> np.ndarray:
        """Surface area over the bounding box's: about 1 for slabs, boxes and panels, small for rings and wires."""
        e = np.maximum(self.extent, 1e-6)
        box = 2 * (e[:, 0] * e[:, 1] + e[:, 1] * e[:, 2] + e[:, 0] * e[:, 2])
        return self.area / box

    @property
    def rel_diagonal(self) -> np.ndarray:
        return np.linalg.norm(self.extent, axis=1) / np.linalg.norm(self.size)


def component_features(vertices, triangles, tri_component, n_components) -> Features:
    area, normals = triangle_geometry(vertices, triangles)
    lo = np.full((n_components, 3), np.inf)
    hi = np.full((n_components, 3), -np.inf)
    corners = vertices[triangles]  # (F, 3, 3)
    np.minimum.at(lo, tri_component, corners.min(axis=1))
    np.maximum.at(hi, tri_component, corners.max(axis=1))
    comp_area = np.bincount(tri_component, weights=area, minlength=n_components)
    up = np.bincount(tri_component, weights=area * np.abs(normals[:, 2]), minlength=n_components)
    model_lo, model_hi = vertices.min(axis=0), vertices.max(axis=0)
    size = np.maximum(model_hi - model_lo, 1e-9)
    return Features(area=comp_area, lo=lo, hi=hi, size=size,
                    flat_up=up / np.maximum(comp_area, 1e-12), model_lo=model_lo)


def majority(values: np.ndarray, groups: np.ndarray, weights: np.ndarray, n_groups: int) -> np.ndarray:
    """Per group, the value with the largest total weight."""
    n_values = int(values.max()) + 1 if len(values) else 1
    table = np.zeros((n_groups, n_values))
    np.add.at(table, (groups, values), weights)
    return table.argmax(axis=1)


# --- part-role labels: names ---------------------------------------------------------------------------------

# Words of component (group) and material names, per role, in the designers'
# languages (en, es, ca, fr, it, de, pt, nl). A keyword is a word prefix; one
# ending in "=" must be the whole word ('leg=' is not 'legno', Italian wood).
# Left out on purpose: 'la' (Dutch drawer, and every Romance 'the'), 'ante'
# (Italian doors, Spanish suede), 'sobre' (Spanish top, and 'on').
ROLE_KEYWORDS = {
    "pillow": ("pillow", "almohad", "oreiller", "travesseiro", "kopfkissen", "guancial", "coixi", "kussensloop",
               "hoofdkussen"),
    "cushion": ("cushion", "cojin", "coussin", "cuscin", "kissen", "polster", "almofada", "pad=", "padding",
                "upholster", "tapizado", "coixin", "kussen"),
    "mattress": ("mattress", "matress", "matras", "matrass", "matelas", "colchon", "materass", "matratze", "colchao",
                 "matalas"),
    "bedclothes": ("sheet", "sabana", "drap", "lenzuol", "blanket", "manta", "duvet", "quilt", "edredon", "couette",
                   "colcha", "bedspread", "coperta", "bettdecke", "cobertor", "cobija", "plaid", "throw=", "bedding",
                   "bedcover", "coverlet", "llencol", "nordic", "cubrecama", "laken", "deken", "dekbed"),
    "headboard": ("headboard", "cabecero", "cabecera", "cabezal", "tete=", "testiera", "kopfteil", "head=", "capcal"),
    "seat": ("seat", "asiento", "siege", "assise", "sedile", "seduta", "sitz", "assento", "seient", "zitting"),
    "back": ("back", "respaldo", "dossier", "schienale", "lehne", "rucken", "encosto", "espaldar", "respatller",
             "leuning", "rugleuning"),
    "arms": ("arm=", "arms=", "armrest", "brazo", "reposabrazo", "accoudoir", "bracciol", "armlehne", "braco",
             "armleuning"),
    "legs": ("leg=", "legs=", "pata", "pied", "gamba", "gambe", "piede", "bein", "fuss", "feet", "foot", "pe=",
             "perna", "pie=", "patte", "pota", "poot", "poten", "achterpot", "voorpot", "caster", "wheel", "rueda",
             "roulette", "ruota"),
    "frame": ("frame", "struct", "estruct", "struttur", "chassis", "gestell", "rahmen", "marco=", "telaio",
              "armazon", "cadre=", "bastidor", "montant", "estructura"),
    # A tablecloth is what the top shows.
    "top": ("top=", "tabletop", "tablero", "plateau", "piano=", "encimera", "worktop", "countertop", "tapa=",
            "desktop", "plan=", "taulell", "tablecloth", "nappe", "mantel", "tovaglia", "tischdecke"),
    "base": ("base", "pedestal", "socle", "zocalo", "sockel", "stand=", "soporte", "piedistallo", "basamento"),
    "door": ("door", "puerta", "porte", "anta=", "tur=", "porta=", "hoja=", "portes", "deur"),
    "drawer": ("drawer", "cajon", "tiroir", "cassett", "schublad", "gaveta", "calaix", "lade"),
    "handle": ("handle", "tirador", "poignee", "manigl", "griff", "knob", "pomo", "puxador", "pull=", "manija",
               "asa=", "pom=", "handvat"),
    "shelf": ("shelf", "shelv", "estante", "balda", "repisa", "etagere", "tablette", "mensol", "ripian",
              "prateleira", "prestatge"),
    "glass": ("glass", "pane=", "panes=", "vitre", "vitrage", "luna=", "vidrio", "cristal", "verre", "vetro", "glas=",
              "mirror", "espejo", "miroir", "specchio", "spiegel", "vidre"),
    "shade": ("shade", "lampshade", "pantalla", "abat", "paralum", "schirm", "tulipa", "globe", "diffuser",
              "difusor", "abajur", "cupula"),
    # Not 'light' or 'luz': designers call the whole lamp or its ceiling fitting so.
    "bulb": ("bulb", "bombill", "ampoule", "lampadin", "birne", "emit", "emission", "glow", "filament", "halogen",
             "foco="),
    "stem": ("stem", "pole=", "tige", "stelo", "tubo=", "tube=", "mast=", "column", "columna", "cable", "cord=",
             "chain", "cadena", "wire"),
    "rod": ("rod=", "barra", "tringle", "bastone", "stange", "riel", "varilla", "ring=", "rings=", "anilla", "anneau",
            "anell", "hook", "gancho", "crochet", "rail="),
    "curtain": ("curtain", "cortina", "rideau", "tenda", "vorhang", "drape", "voile"),
    "rug": ("rug=", "carpet", "alfombra", "tapis", "tappeto", "teppich", "catifa"),
    "border": ("border", "borde", "fringe", "fleco", "frange", "trim=", "bordure", "franja", "tassel", "edge="),
}

# Keywords are looked up longest first, so 'armrest' wins over 'arm=' and 'lampshade' over 'lamp'.
_KEYWORD_LIST = sorted(((k.rstrip("="), k.endswith("="), role) for role, ks in ROLE_KEYWORDS.items() for k in ks),
                       key=lambda item: -len(item[0]))

# A role named that a category does not have, read in that category's vocabulary.
_SEATING_ALIAS = {"headboard": "back", "pillow": "cushion", "mattress": "cushion", "bedclothes": "cushion",
                  "base": "frame", "stem": "legs", "body": "frame"}  # a sofa's 'base' is its plinth
_TABLE_ALIAS = {"frame": "base", "body": "base", "stem": "base", "handle": "drawer", "door": "base", "shelf": "base"}
_CASE_ALIAS = {"frame": "body", "base": "body", "stem": "legs", "seat": "body", "back": "body", "mirror": "glass"}
ROLE_ALIASES = {
    "chair": _SEATING_ALIAS, "armchair": _SEATING_ALIAS,
    "sofa": {**_SEATING_ALIAS, "pillow": "pillow", "mattress": "seat", "bedclothes": "cushion"},
    "bed": {"cushion": "pillow", "seat": "mattress", "back": "headboard", "base": "frame", "body": "frame",
            "drawer": "frame", "shelf": "frame", "stem": "legs"},
    "dining_table": _TABLE_ALIAS, "side_table": _TABLE_ALIAS, "coffee_table": _TABLE_ALIAS, "desk": _TABLE_ALIAS,
    "nightstand": _CASE_ALIAS, "cabinet": _CASE_ALIAS, "wardrobe": _CASE_ALIAS, "bookcase": _CASE_ALIAS,
    "tv_stand": _CASE_ALIAS,
    "lamp": {"legs": "base", "frame": "stem", "rod": "stem", "body": "base", "glass": "shade", "top": "shade",
             "curtain": "shade"},
    "curtain": {"frame": "rod", "stem": "rod", "handle": "rod", "border": "curtain"},
    "rug": {},
}


def name_words(text: str) -> list:
    """Lower-case, accent-free words; camelCase, digits and separators split ('BedSheet.002' -> bed sheet)."""
    text = re.sub(r"([a-z])([A-Z])", r"\1 \2", text or "")
    table = str.maketrans("áàâäãéèêëíìîïóòôöõúùûüñçÁÀÂÄÃÉÈÊËÍÌÎÏÓÒÔÖÕÚÙÛÜÑÇ",
                          "aaaaaeeeeiiiiooooouuuuncaaaaaeeeeiiiiooooouuuunc")
    return [w for w in re.split(r"[^a-z]+", text.translate(table).lower()) if w]


# When one name holds several role words, the most specific part wins:
# 'Door-Handles' is a handle, 'base_big_cushion' a cushion, 'Assise & Dossier'
# (seat and back in one piece) a seat unless the geometry says back.
SPECIFICITY = ("handle", "bulb", "glass", "pillow", "cushion", "drawer", "door", "shelf", "top", "seat", "back",
               "arms", "headboard", "mattress", "bedclothes", "shade", "stem", "rod", "border", "legs", "curtain",
               "rug", "frame", "body", "base")


def roles_in_names(category: str, text: str) -> list:
    """The roles of the category that a name's words say, most specific first."""
    vocabulary = roles.category(category).roles
    aliases = ROLE_ALIASES.get(category, {})
    found = set()
    for word in name_words(text):
        for keyword, whole, role in _KEYWORD_LIST:  # longest keyword first: 'armrest' over 'arm='
            if word == keyword if whole else word.startswith(keyword):
                role = role if role in vocabulary else aliases.get(role)
                if role in vocabulary:
                    found.add(role)
                    break
    return sorted(found, key=SPECIFICITY.index)


def role_from_names(category: str, *names: str) -> str | None:
    """The most specific role the first name that says one says, or None."""
    for text in names:
        found = roles_in_names(category, text)
        if found:
            return found[0]
    return None


# --- part-role labels: geometric rules ---------------------------------------------------------------------

SOFT = {"fabric", "leather", "carpet"}
HARD = {"wood", "metal", "stone", "glass", "tile", "concrete"}
DEFAULT_ROLE = {  # what a component nothing says anything about is: the bulk of the piece
    "chair": "frame", "armchair": "frame", "sofa": "frame", "bed": "frame",
    "dining_table": "base", "side_table": "base", "coffee_table": "base", "desk": "base",
    "nightstand": "body", "cabinet": "body", "wardrobe": "body", "bookcase": "body", "tv_stand": "body",
    "lamp": "base", "curtain": "curtain", "rug": "rug",
}
FAMILY = {
    "chair": "seating", "armchair": "seating", "sofa": "seating",
    "dining_table": "table", "side_table": "table", "coffee_table": "table", "desk": "table",
    "bed": "bed", "nightstand": "case", "cabinet": "case", "wardrobe": "case", "bookcase": "case",
    "tv_stand": "case", "lamp": "lamp", "curtain": "curtain", "rug": "rug",
}


def is_leg(f: Features, max_top: float) -> np.ndarray:
    """Thin upright pieces standing on the floor, lower than max_top of the model height."""
    ext, rel_lo, rel_hi = f.extent, f.rel_lo, f.rel_hi
    thin = np.minimum(ext[:, 0], ext[:, 1]) <= 0.12 * max(f.size[0], f.size[1])
    narrow = np.maximum(ext[:, 0], ext[:, 1]) <= 0.5 * max(f.size[0], f.size[1])
    upright = ext[:, 2] >= 1.5 * np.minimum(ext[:, 0], ext[:, 1])
    return (rel_lo[:, 2] <= 0.05) & (rel_hi[:, 2] <= max_top) & (f.rel_extent[:, 2] >= 0.12) & thin & narrow & upright


def slender(f: Features) -> np.ndarray:
    """Splayed or turned legs: a small footprint, and not a solid box (a desk's drawer pedestal is the base)."""
    return (f.footprint <= 0.06) & (f.fill < 0.6)


def seat_slabs(f: Features, category: str) -> tuple:
    """(mask of seat components, relative height of the seat's top).

    A seat is a solid, near-horizontal slab at sitting height (a stool's is at
    its top); a sofa's deck and the cushions on it are all seat. A ring (a
    footrest) or a wire frame is not solid: its area is small for its box (`fill`).
    """
    c, rl, re_ = f.rel_center, f.rel_lo, f.rel_extent
    min_footprint = 0.06 if category == "sofa" else 0.2  # a sofa's seat is several cushions
    slab = ((f.footprint >= min_footprint) & (re_[:, 2] <= 0.35) & (f.flat_up >= 0.45) & (f.fill >= 0.4)
            & (rl[:, 2] >= 0.08))
    for zone in ((c[:, 2] >= 0.15) & (c[:, 2] <= 0.65), f.rel_hi[:, 2] >= 0.9):
        seat = slab & zone
        if seat.any():
            return seat, float(f.rel_hi[seat, 2].max())
    return seat, 0.55


def seating_rules(f: Features, soft: np.ndarray, hard: np.ndarray, category: str) -> list:
    """Legs, seat, back, arms, cushions and pillows of chairs, armchairs and sofas (front -Y, back +Y)."""
    out = [None] * f.n
    c, rl, rh, re_ = f.rel_center, f.rel_lo, f.rel_hi, f.rel_extent
    seat, seat_top = seat_slabs(f, category)
    cushion_on_seat = np.zeros(f.n, dtype=bool)
    if category != "sofa" and seat.any():
        # A chair's loose cushion lies on its (larger) seat: it is the cushion, the board the seat.
        main = np.flatnonzero(seat)[np.argmax(f.footprint[seat])]
        cushion_on_seat = seat & soft & (f.footprint < f.footprint[main]) & (rl[:, 2] >= rh[main, 2] - 0.02)
        seat &= ~cushion_on_seat
    below_seat = (rl[:, 2] <= 0.05) & (rh[:, 2] <= seat_top + 0.05)
    # Legs: thin uprights, splayed or turned ones, or a sparse tubular piece (a sled, a cross base) under the seat.
    legs = below_seat & (is_leg(f, max_top=1.0) | slender(f) | (f.fill < 0.25)) & ~soft
    # The back rises behind the seat to the top; its cushions start a little below the seat's top.
    back = (c[:, 1] >= 0.55) & (rl[:, 2] >= seat_top - 0.15) & (rh[:, 2] >= 0.8) & (re_[:, 2] >= 0.2)
    side = ((c[:, 0] <= 0.25) | (c[:, 0] >= 0.75)) & (re_[:, 0] <= 0.3) & (re_[:, 1] >= 0.4)
    # Arms float at elbow height, or, on upholstered pieces, are side panels down to the floor.
    arms = side & (rh[:, 2] >= seat_top + 0.05) & (rh[:, 2] <= 0.9) & (
        (rl[:, 2] >= seat_top - 0.2) | ((category != "chair") & (f.fill >= 0.4)))
    # Loose soft pieces on the seat: a sofa's pillows, a chair's cushion. On a sofa
    # anything not hard that is small and compact is one (many are flat-coloured).
    bedding = ~hard if category == "sofa" else soft
    loose = (bedding & (f.fill >= 0.4) & (rl[:, 2] >= seat_top - 0.1) & (re_[:, 0] <= 0.4) & (re_[:, 1] <= 0.5)
             & (re_[:, 2] <= 0.45) & (f.footprint <= 0.1) & (rh[:, 2] <= 0.85))  # back cushions reach the top
    for i in range(f.n):
        if legs[i]:
            out[i] = "legs"
        elif seat[i]:
            out[i] = "seat"
        elif cushion_on_seat[i]:
            out[i] = "cushion"
        elif loose[i]:
            out[i] = "pillow" if category == "sofa" else "cushion"
        elif back[i]:
            out[i] = "back"
        elif arms[i]:
            out[i] = "arms"
    return out


def table_rules(f: Features, transparent: np.ndarray) -> list:
    """Top, glass and legs of tables and desks.

    The top is the largest solid horizontal slab in the upper half (a desk's
    hutch may stand above it) and every slab at its level (a top in boards).
    Legs are thin uprights or sparse tubular pieces standing under it.
    """
    out = [None] * f.n
    rl, rh, re_ = f.rel_lo, f.rel_hi, f.rel_extent
    slab = (f.flat_up >= 0.5) & (re_[:, 2] <= 0.25) & (rh[:, 2] >= 0.5)
    candidates = np.flatnonzero(slab & (f.footprint >= 0.3))
    top = np.zeros(f.n, dtype=bool)
    top_level = 1.0
    if len(candidates):
        main = candidates[np.argmax(f.footprint[candidates])]
        top_level = rh[main, 2]
        top = slab & (np.abs(rh[:, 2] - top_level) <= 0.05) & (f.footprint >= 0.03)
        top[main] = True
    under = (rl[:, 2] <= 0.05) & (rh[:, 2] <= top_level + 0.02)
    legs = under & (is_leg(f, max_top=1.0) | slender(f) | (f.fill < 0.25)) & ~top
    for i in range(f.n):
        if transparent[i]:
            out[i] = "glass"
        elif top[i]:
            out[i] = "top"
        elif legs[i]:
            out[i] = "legs"
    return out


def bed_rules(f: Features, soft: np.ndarray, hard: np.ndarray) -> list:
    """Legs, headboard, mattress, bedclothes and pillows of beds (head end at +Y).

    `hard` are wood, metal, stone, glass: never bedding. A flat-coloured
    material of unknown kind may be bedding (many mattresses are just 'white').
    """
    out = [None] * f.n
    c, rl, rh, re_ = f.rel_center, f.rel_lo, f.rel_hi, f.rel_extent
    legs = is_leg(f, max_top=0.5) & ~soft
    headboard = (c[:, 1] >= 0.85) & (re_[:, 1] <= 0.2) & (re_[:, 0] >= 0.5) & (rh[:, 2] >= 0.7) & ~soft
    # Bedding slabs: the mattress is the lowest-topped thick one off the floor; a
    # slab reaching higher is bedclothes, which may drape down to the floor.
    slab = (f.footprint >= 0.35) & (re_[:, 0] >= 0.5) & (re_[:, 2] <= 0.8) & (f.flat_up >= 0.4) & ~hard
    raised = slab & (rl[:, 2] >= 0.08) & (re_[:, 2] <= 0.6)
    thick = np.flatnonzero(raised & (re_[:, 2] >= 0.1))
    pool = thick if len(thick) else np.flatnonzero(raised)
    mattress = pool[np.argmin(f.hi[pool, 2])] if len(pool) else -1
    mattress_top = rh[mattress, 2] if mattress >= 0 else 0.0
    mattress_bottom = rl[mattress, 2] if mattress >= 0 else 0.25
    pillow = ((f.footprint >= 0.01) & (f.footprint <= 0.2) & (c[:, 1] >= 0.6) & (re_[:, 2] <= 0.35)
              & (f.fill >= 0.4) & (rl[:, 2] >= mattress_bottom) & ~hard)
    for i in range(f.n):
        if legs[i]:
            out[i] = "legs"
        elif headboard[i]:
            out[i] = "headboard"
        elif pillow[i]:
            out[i] = "pillow"
        elif i == mattress:
            out[i] = "mattress"
        elif slab[i] and rh[i, 2] > mattress_top + 0.01:
            out[i] = "bedclothes"
        elif raised[i]:
            out[i] = "mattress"
    return out


def case_rules(f: Features, transparent: np.ndarray) -> list:
    """Glass, handles, legs, doors, drawers, shelves and the top of cabinets, wardrobes and shelves (front -Y)."""
    out = [None] * f.n
    c, rl, rh, re_, ext = f.rel_center, f.rel_lo, f.rel_hi, f.rel_extent, f.extent
    # Handles stand proud of the doors, which may sit behind a protruding top or plinth.
    handle = (f.rel_diagonal <= 0.08) & (rl[:, 2] >= 0.03) & (rl[:, 1] <= 0.25)
    front = c[:, 1] <= 0.2
    legs = (rl[:, 2] <= 0.02) & (rh[:, 2] <= 0.3) & (f.footprint <= 0.05) & (f.rel_diagonal <= 0.25)
    panel = front & (re_[:, 1] <= 0.12) & (re_[:, 0] * re_[:, 2] >= 0.02) & (f.flat_up <= 0.4)
    drawer = panel & (ext[:, 0] >= 1.4 * ext[:, 2]) & (re_[:, 2] <= 0.35) & (re_[:, 2] >= 0.06) & (rl[:, 2] >= 0.04)
    door = panel & ~drawer
    board = (re_[:, 2] <= 0.06) & (f.flat_up >= 0.6) & (f.footprint >= 0.3)
    top = board & (rh[:, 2] >= 0.97)
    shelf = board & (rh[:, 2] < 0.97) & (rl[:, 2] >= 0.04)
    for i in range(f.n):
        if transparent[i]:
            out[i] = "glass"
        elif handle[i]:
            out[i] = "handle"
        elif legs[i]:
            out[i] = "legs"
        elif drawer[i]:
            out[i] = "drawer"
        elif door[i]:
            out[i] = "door"
        elif top[i]:
            out[i] = "top"
        elif shelf[i]:
            out[i] = "shelf"
    return out


def lamp_rules(f: Features, soft: np.ndarray, transparent: np.ndarray, hanging: bool) -> list:
    """Shade, base and stem of lamps; a hanging lamp's base is its ceiling canopy."""
    out = [None] * f.n
    c, rl, rh, re_ = f.rel_center, f.rel_lo, f.rel_hi, f.rel_extent
    if hanging:
        base = (rh[:, 2] >= 0.95) & (rl[:, 2] >= 0.7)
        shade_zone = rh[:, 2] <= 0.9
    else:
        base = (rl[:, 2] <= 0.05) & (rh[:, 2] <= 0.4)
        shade_zone = (rh[:, 2] >= 0.5) & (rl[:, 2] >= 0.1)
    candidates = shade_zone & ~base
    shade = np.zeros(f.n, dtype=bool)
    if candidates.any():
        biggest = f.footprint[candidates].max()
        shade = candidates & ((f.footprint >= 0.6 * biggest) | soft | transparent) & (f.footprint >= 0.05)
    stem = (np.maximum(re_[:, 0], re_[:, 1]) <= 0.2) & (re_[:, 2] >= 0.2)
    for i in range(f.n):
        if shade[i]:
            out[i] = "shade"
        elif base[i]:
            out[i] = "base"
        elif stem[i]:
            out[i] = "stem"
    return out


def curtain_rules(f: Features, soft: np.ndarray) -> list:
    """The rod (and its rings) across the top; the rest is curtain."""
    out = [None] * f.n
    # Up at the very top: a blind's upper slats are below its headrail, not part of it.
    rod = ((f.rel_lo[:, 2] >= 0.85) & (f.rel_hi[:, 2] >= 0.98) & ~soft
           & ((f.rel_extent[:, 0] >= 0.5) | (f.rel_diagonal <= 0.05)))
    for i in range(f.n):
        if rod[i]:
            out[i] = "rod"
        elif soft[i]:
            out[i] = "curtain"
    return out


def geometric_roles(category: str, f: Features, material_category: list, transparent: np.ndarray,
                    hanging: bool = False) -> list:
    """Per component a role from the category's rules, or None where the rules say nothing."""
    soft = np.array([m in SOFT for m in material_category], dtype=bool)
    hard = np.array([m in HARD for m in material_category], dtype=bool) | transparent
    family = FAMILY[category]
    if family == "seating":
        return seating_rules(f, soft, hard, category)
    if family == "table":
        return table_rules(f, transparent)
    if family == "bed":
        return bed_rules(f, soft, hard)
    if family == "case":
        return case_rules(f, transparent)
    if family == "lamp":
        return lamp_rules(f, soft, transparent, hanging)
    if family == "curtain":
        return curtain_rules(f, soft)
    return [None] * f.n


# --- part-role labels: all sources together ----------------------------------------------------------------

# Roles that say where a part is rather than what it is made of. A material
# named so ("Schienale" on the back and the seat) is refined by geometry when
# the rules see a different part; the generic ones (frame/body/base: "the
# bulk") are refined even when the component's own name says them.
POSITIONAL_ROLES = {"frame", "body", "base", "seat", "back", "arms", "legs", "top", "door", "drawer", "shelf",
                    "headboard", "stem", "handle"}
GENERIC_ROLES = {"frame", "body", "base"}
# On a sofa or an armchair everything soft is a cushion: a material named
# 'cojines' covers seat, back and pillows alike, so geometry says which.
UPHOLSTERED = {"sofa", "armchair"}


def plausible(role: str, f: Features, i: int) -> bool:
    """A top is flat and high ('Cupboard-Top-Right-box' is an upper cabinet's box, not its top)."""
    if role == "top":
        return bool(f.flat_up[i] >= 0.5 and f.rel_hi[i, 2] >= 0.8)
    return True


def upholstered_cushion(category: str, role: str) -> bool:
    return role == "cushion" and category in UPHOLSTERED


def refinable(category: str, role: str) -> bool:
    """Whether a role read from a material's name gives way to a different rule."""
    return role in POSITIONAL_ROLES or upholstered_cushion(category, role)


# Roles that a material carries to its other components: what a thing is made
# as (a cushion, a door, a handle). Where a thing is (a headboard, legs, the
# back) does not spread by material: a crib's 'Back' shares its white with
# every slat.
GROUPABLE = {"cushion", "pillow", "mattress", "bedclothes", "glass", "shade", "bulb", "curtain", "rod", "rug",
             "border", "handle", "door", "drawer", "shelf"}
GROUPING_AGREEMENT = 0.6  # share of a material's voting area one role needs to speak for the rest


def label_components(category: str, features: Features, comp_material: np.ndarray, comp_group: list,
                     material_names: list, material_textures: list, material_category: list,
                     transparent_material: np.ndarray, overrides: dict | None = None,
                     hanging: bool = False) -> tuple:
    """(role per component, source per component).

    Sources, strongest first:
      overrides  the reviewed file, by component index or "material:<name>"
      (glass)    a see-through component is glass (a lamp's: shade or bulb), whatever its group is called
      names      the component's own (group) name, unless it is generic (frame/body/base),
                 a sofa's 'cushion' or names several parts and a rule picks one of them;
                 else its material's name and texture file, unless that says a
                 position (POSITIONAL_ROLES) the geometry disputes
      rules      geometry and material per category (`geometric_roles`)
      grouping   unlabelled components of a material take the role its other
                 components were given by their own names or an override, when
                 that role says what a thing is (GROUPABLE: cushion, door ...),
                 not where it is; never a rule's role: a leg's wood is not all legs
      default    the bulk role of the category (DEFAULT_ROLE)
    """
    overrides = overrides or {}
    n = features.n
    vocabulary = roles.category(category).roles
    comp_mat_category = [material_category[m] for m in comp_material]
    transparent = transparent_material[comp_material]
    rules = geometric_roles(category, features, comp_mat_category, transparent, hanging)
    labels, sources, votes = [None] * n, [None] * n, [False] * n
    for i in range(n):
        m = int(comp_material[i])
        override = overrides.get(str(i)) or overrides.get(f"material:{material_names[m]}")
        texture = Path(material_textures[m].replace("\\", "/")).stem if material_textures[m] else ""
        own_names = [r for r in roles_in_names(category, comp_group[i]) if plausible(r, features, i)]
        material_name = role_from_names(category, material_names[m], texture)
        rule = rules[i]
        if override in vocabulary:
            labels[i], sources[i], votes[i] = override, "overrides", override in GROUPABLE
        elif transparent[i] and rule in ("glass", "shade", "bulb"):
            labels[i], sources[i] = rule, "rules"  # see-through is what it is, whatever the group is called
        elif own_names and not (rule and rule != own_names[0] and (
                rule in own_names or own_names[0] in GENERIC_ROLES or upholstered_cushion(category, own_names[0]))):
            labels[i], sources[i], votes[i] = own_names[0], "names", own_names[0] in GROUPABLE
        elif material_name and not (refinable(category, material_name) and rule and rule != material_name):
            labels[i], sources[i] = material_name, "names"
        elif rule:
            labels[i], sources[i] = rule, "rules"
    _label_by_grouping(labels, sources, votes, comp_material, features.area)
    for i in range(n):
        if labels[i] is None:
            labels[i], sources[i] = DEFAULT_ROLE[category], "default"
    return labels, sources


def _label_by_grouping(labels: list, sources: list, votes: list, comp_material: np.ndarray,
                       area: np.ndarray) -> None:
    """Unlabelled components take the role most of their material's voting area has."""
    by_material = defaultdict(Counter)
    largest = defaultdict(float)  # (material, role) -> area of its largest voter
    for i, role in enumerate(labels):
        if role is not None and votes[i]:
            m = int(comp_material[i])
            by_material[m][role] += float(area[i])
            largest[m, role] = max(largest[m, role], float(area[i]))
    for i, role in enumerate(labels):
        if role is not None:
            continue
        ballot = by_material.get(int(comp_material[i]))
        if ballot:
            best, weight = ballot.most_common(1)[0]
            # A piece much larger than any that named the role is something else (a
            # cupboard's body sharing its white with the drawers' sides).
            if (weight >= GROUPING_AGREEMENT * sum(ballot.values())
                    and area[i] <= 1.5 * largest[int(comp_material[i]), best]):
                labels[i], sources[i] = best, "grouping"


HANGING_LAMP = r"pendant|hanging|ceiling|chandelier|suspension"

# --- 2b. one model ---------------------------------------------------------------------------------------------


MODEL_LEVEL_GROUP = 0.8  # a group holding this share of the surface names the model, not a part


def own_group_names(comp_group: np.ndarray, groups: list, comp_area: np.ndarray) -> list:
    """Each component's group name, or '' where that group is the whole model.

    Exporters often put everything in one group named after the piece
    ('wheel_chair_Cylinder', 'Piano_Bench_M'): such a name says nothing
    about the part, and its words ('wheel', 'piano' = Italian tabletop) mislead.
    """
    share = np.bincount(comp_group, weights=comp_area, minlength=len(groups)) / max(float(comp_area.sum()), 1e-12)
    members = np.bincount(comp_group, minlength=len(groups))
    # A lamp's one big shade may hold most of the surface: a model-level group also holds most of the pieces.
    whole = (share >= MODEL_LEVEL_GROUP) & (members >= max(2, len(comp_group) / 2))
    return ["" if whole[g] else groups[g] for g in comp_group]


class SkipModel(Exception):
    """A model that cannot be part of the library; the message is the reason, counted in the summary."""

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(reason)
        self.reason, self.detail = reason, detail


def material_record(material: objreader.Material, folder: Path, sh3d: Path) -> dict:
    texture = objreader.resolve_texture(material.texture, folder) if material.texture else None
    texture_rel = _relative(texture, sh3d) if texture else (material.texture or None)
    texture_name = Path(material.texture.replace("\\", "/")).name if material.texture else ""
    category = materials.guess_category(texture_name, material.name, color=material.kd,
                                        alpha=material.opacity, textured=bool(material.texture))
    return {"name": material.name, "kd": [round(float(x), 4) for x in material.kd],
            "opacity": round(float(material.opacity), 4), "texture": texture_rel,
            "texture_found": texture is not None if material.texture else None,
            "material_category": category}


def _relative(path: Path, base: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(Path(base).resolve()))
    except ValueError:
        return str(path)


def read_model(sh3d: Path, entry: Entry) -> objreader.ObjMesh:
    path = model_path(sh3d, entry)
    if not path.is_file():
        raise SkipModel("model file missing", str(path))
    if path.suffix.lower() != ".obj":
        raise SkipModel("not an OBJ model", path.suffix)
    extra = [sh3d / DEFAULT_MTL] if entry.library == "Default" and (sh3d / DEFAULT_MTL).is_file() else []
    try:
        return objreader.read_obj(path, extra_mtl=extra)
    except (OSError, ValueError, IndexError) as error:
        raise SkipModel("unreadable OBJ", f"{type(error).__name__}: {error}") from error


def build_model(sh3d: Path, entry: Entry, category: str, overrides: dict) -> tuple:
    """(record, arrays) of one model; raises SkipModel."""
    mesh = read_model(sh3d, entry)
    if len(mesh.triangles) == 0:
        raise SkipModel("no faces")
    vertices = to_metres_z_up(mesh.vertices, entry)
    triangles = mesh.triangles
    n_tri = len(triangles)
    tri_component = comp.polygon_components(vertices, triangles.reshape(-1), np.arange(n_tri) * 3,
                                            np.full(n_tri, 3))
    n_components = int(tri_component.max()) + 1
    if n_components < 2:
        raise SkipModel("single component")
    area, _ = triangle_geometry(vertices, triangles)
    comp_material = majority(mesh.tri_material, tri_component, area + 1e-12, n_components)
    comp_group_index = majority(mesh.tri_group, tri_component, area + 1e-12, n_components)
    comp_group = own_group_names(comp_group_index, mesh.groups, np.bincount(tri_component, area, n_components))
    features = component_features(vertices, triangles, tri_component, n_components)
    folder = model_path(sh3d, entry).parent
    mats = [material_record(m, folder, sh3d) for m in mesh.materials]
    # Designers give glass an opacity of 0.5 or so (a smoked top 0.65); 'glass' in a name says it too.
    transparent = np.array([m["opacity"] < 0.75 or m["material_category"] == "glass" for m in mats], dtype=bool)
    labels, sources = label_components(
        category, features, comp_material, comp_group,
        [m.name for m in mesh.materials], [m.texture for m in mesh.materials],
        [m["material_category"] for m in mats], transparent, overrides,
        hanging=bool(re.search(HANGING_LAMP, entry.name.lower())),
    )
    vocabulary = roles.category(category).roles
    component_role = np.array([vocabulary.index(r) for r in labels], dtype=np.int16)
    total_area = float(features.area.sum()) or 1.0
    shares = Counter()
    for r, a in zip(labels, features.area):
        shares[r] += float(a) / total_area
    record = {
        "id": entry.id, "catalog": entry.library, "catalog_index": entry.index, "catalog_name": entry.name,
        "sh3d_category": entry.sh3d_category, "category": category, "creator": entry.creator,
        "licence": model_licence(entry.library, model_path(sh3d, entry)), "source": _relative(model_path(sh3d, entry), sh3d),
        "split": "test" if entry.library in TEST_CATALOGS else "train",
        "size_m": [round(entry.width / 100, 4), round(entry.depth / 100, 4), round(entry.height / 100, 4)],
        "n_vertices": int(len(vertices)), "n_triangles": n_tri, "n_components": n_components,
        "materials": mats,
        "components": [{"material": int(comp_material[i]), "role": labels[i], "source": sources[i],
                        "area": round(float(features.area[i]), 6)} for i in range(n_components)],
        "role_area_shares": {r: round(s, 4) for r, s in sorted(shares.items(), key=lambda kv: -kv[1])},
    }
    arrays = {
        "vertices": vertices.astype(np.float32), "triangles": triangles.astype(np.int32),
        "tri_component": tri_component.astype(np.int32), "tri_material": mesh.tri_material.astype(np.int32),
        "component_role": component_role,
    }
    return record, arrays


# --- 7. cache and atomic writes -------------------------------------------------------------------------------


def write_npz(path: Path, arrays: dict) -> None:
    with replacing(path) as tmp, open(tmp, "wb") as handle:  # a file object: savez would add '.npz' to a name
        np.savez_compressed(handle, **arrays)


def cache_key(sh3d: Path, entry: Entry, category: str, overrides: dict) -> str:
    """Hash of what a model's record depends on: its OBJ and MTL bytes, catalog entry, rules and overrides."""
    h = hashlib.sha256()
    path = model_path(sh3d, entry)
    h.update(f"{RULES_VERSION}|{SCHEMA_VERSION}|{category}|{TEST_CATALOGS}".encode())
    h.update(json.dumps([entry.name, entry.width, entry.depth, entry.height, entry.rotation, entry.creator]).encode())
    h.update(json.dumps(overrides, sort_keys=True).encode())
    if path.is_file():
        data = path.read_bytes()
        h.update(data)
        for value in re.findall(rb"^mtllib[ \t]+(.+?)\s*$", data, flags=re.MULTILINE):
            mtl = path.parent / value.decode("latin-1")
            h.update(mtl.read_bytes() if mtl.is_file() else b"-")
        if entry.library == "Default" and (sh3d / DEFAULT_MTL).is_file():
            h.update((sh3d / DEFAULT_MTL).read_bytes())
    return h.hexdigest()[:24]


def process(args: tuple) -> dict:
    """Build (or take from the cache) one model; returns its cache record. Never raises."""
    sh3d, out, entry, category, overrides = args
    cache_file = out / "cache" / f"{entry.id}.json"
    key = cache_key(sh3d, entry, category, overrides)
    if cache_file.is_file():
        try:
            cached = json.loads(cache_file.read_text())
            if cached.get("key") == key and (cached.get("skip") or (out / f"{entry.id}.npz").is_file()):
                cached["cached"] = True
                return cached
        except (OSError, ValueError):
            pass
    t0 = time.time()
    try:
        record, arrays = build_model(sh3d, entry, category, overrides)
        write_npz(out / f"{entry.id}.npz", arrays)
        result = {"key": key, "record": record}
    except SkipModel as skip:
        result = {"key": key, "skip": {"id": entry.id, "catalog": entry.library, "name": entry.name,
                                       "category": category, "reason": skip.reason, "detail": skip.detail}}
    except Exception as error:  # one broken model never stops the build
        result = {"key": key, "skip": {"id": entry.id, "catalog": entry.library, "name": entry.name,
                                       "category": category, "reason": "build error",
                                       "detail": f"{type(error).__name__}: {error}"}}
    result["seconds"] = round(time.time() - t0, 3)
    write_json(cache_file, result)
    result["cached"] = False
    return result


# --- 3. contact sheets ---------------------------------------------------------------------------------------

ROLE_COLOURS = {
    "frame": "#8d6e63", "seat": "#ff9800", "back": "#1e88e5", "cushion": "#ec407a", "legs": "#37474f",
    "arms": "#43a047", "pillow": "#fdd835", "top": "#fb8c00", "base": "#9e9e9e", "drawer": "#8e24aa",
    "glass": "#00e5ff", "body": "#bcaaa4", "door": "#3949ab", "shelf": "#7cb342", "handle": "#e53935",
    "headboard": "#00897b", "mattress": "#90caf9", "bedclothes": "#ab47bc", "bulb": "#ffee58",
    "stem": "#546e7a", "shade": "#ffa726", "curtain": "#f06292", "rod": "#263238", "rug": "#d84315",
    "border": "#1a237e",
}


def _srgb_to_linear(hex_colour: str) -> tuple:
    rgb = [int(hex_colour[i:i + 2], 16) / 255 for i in (1, 3, 5)]
    return tuple(c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in rgb)


def render_contact_sheets(out: Path, records: list, sheet_dir: Path, cell: int = 180, columns: int = 6,
                          log=print) -> list:
    """Per category a PNG: each model's role colours beside the designer's colours, its id and index below."""
    import bpy  # only here: the build itself needs no Blender

    sheet_dir.mkdir(parents=True, exist_ok=True)
    renderer = _Renderer(bpy, cell)
    by_category = defaultdict(list)
    for record in records:
        by_category[record["category"]].append(record)
    written = []
    for category in sorted(by_category):
        models = [(out, r) for r in sorted(by_category[category], key=lambda r: r["id"])]
        title = f"{category}: {len(models)} models (left: roles, right: designer's materials)"
        sheet = contact_sheet(renderer, models, roles.category(category).roles, title, cell, columns)
        path = sheet_dir / f"{category}.png"
        with replacing(path) as tmp:
            sheet.save(tmp)
        written.append(path)
        log(f"contact sheet {path} ({len(models)} models)")
    return written


def contact_sheet(renderer, models: list, vocabulary: tuple, title: str, cell: int, columns: int):
    """One sheet (a PIL image) of (library folder, record) pairs: a legend of `vocabulary`, then a cell per model."""
    from PIL import Image, ImageDraw, ImageFont

    font = ImageFont.load_default(size=11)
    width, label_h = columns * 2 * cell, 26
    # The legend, then the title, in lines as wide as the sheet: (x, line) of each entry.
    measure = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    entries = [(role, 30 + int(measure.textlength(role, font=font))) for role in vocabulary]
    entries.append((None, 20 + int(measure.textlength(title, font=font))))
    places, x, line = [], 6, 0
    for _, w in entries:
        if x > 6 and x + w > width:
            x, line = 6, line + 1
        places.append((x, line))
        x += w
    legend_h = 28 + 20 * line
    rows = (len(models) + columns - 1) // columns
    sheet = Image.new("RGB", (width, legend_h + rows * (cell + label_h)), "white")
    draw = ImageDraw.Draw(sheet)
    for (role, _), (x, line) in zip(entries, places):
        y = 8 + 20 * line
        if role is None:
            draw.text((x + 4, y + 1), title, fill="black", font=font)
        else:
            draw.rectangle([x, y, x + 14, y + 14], fill=ROLE_COLOURS[role], outline="black")
            draw.text((x + 18, y + 1), role, fill="black", font=font)
    for k, (folder, record) in enumerate(models):
        names = roles.category(record["category"]).roles
        with np.load(folder / f"{record['id']}.npz", allow_pickle=False) as data:
            role_colours = [_srgb_to_linear(ROLE_COLOURS[r]) for r in names]
            kd = [tuple(m["kd"]) for m in record["materials"]]
            pair = renderer.render_pair(data["vertices"], data["triangles"],
                                        (data["component_role"][data["tri_component"]], role_colours),
                                        (data["tri_material"], kd))
        col, row = k % columns, k // columns
        x0, y0 = col * 2 * cell, legend_h + row * (cell + label_h)
        sheet.paste(pair, (x0, y0), pair)
        draw.rectangle([x0, y0, x0 + 2 * cell - 1, y0 + cell + label_h - 1], outline="#cccccc")
        tag = "T " if record["split"] == "test" else ""
        draw.text((x0 + 4, y0 + cell + 1), f"{tag}{record['id'].removeprefix('sh3d-')}", fill="black", font=font)
        draw.text((x0 + 4, y0 + cell + 13), f"{record['n_components']} comp, {record['catalog_name']}"[:52],
                  fill="#555555", font=font)
    return sheet


class _Renderer:
    """Workbench renders (flat material colours, studio light) from the front-left, above, on one scene."""

    def __init__(self, bpy, size: int):
        self.bpy = bpy
        bpy.ops.wm.read_factory_settings(use_empty=True)
        scene = self.scene = bpy.context.scene
        scene.render.engine = "BLENDER_WORKBENCH"
        scene.display.shading.light = "STUDIO"
        scene.display.shading.color_type = "MATERIAL"
        scene.display.shading.show_object_outline = False
        scene.render.film_transparent = True
        scene.render.resolution_x, scene.render.resolution_y = 2 * size, size
        scene.view_settings.view_transform = "Standard"
        self.camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
        self.camera.data.type = "ORTHO"
        scene.collection.objects.link(self.camera)
        scene.camera = self.camera
        self.path = Path(bpy.app.tempdir or tempfile.gettempdir()) / f"fcol_contact_{os.getpid()}.png"
        scene.render.filepath = str(self.path)

    def _add(self, name, vertices, triangles, tri_colour_index, colours, offset):
        bpy = self.bpy
        mesh = bpy.data.meshes.new(name)
        mesh.vertices.add(len(vertices))
        mesh.vertices.foreach_set("co", (np.asarray(vertices, dtype=np.float32) + offset).reshape(-1))
        n = len(triangles)
        mesh.loops.add(3 * n)
        mesh.loops.foreach_set("vertex_index", np.asarray(triangles, dtype=np.int32).reshape(-1))
        mesh.polygons.add(n)
        mesh.polygons.foreach_set("loop_start", np.arange(n, dtype=np.int32) * 3)
        mesh.polygons.foreach_set("loop_total", np.full(n, 3, dtype=np.int32))
        for i, colour in enumerate(colours):
            material = bpy.data.materials.new(f"{name}{i}")
            material.diffuse_color = (*[float(c) for c in colour[:3]], 1.0)
            mesh.materials.append(material)
        mesh.polygons.foreach_set("material_index", np.asarray(tri_colour_index, dtype=np.int32))
        mesh.update()
        obj = bpy.data.objects.new(name, mesh)
        self.scene.collection.objects.link(obj)
        return obj

    def render_pair(self, vertices, triangles, left: tuple, right: tuple):
        """One render of the model twice, side by side: (colour index per triangle, colours) for each copy."""
        from mathutils import Vector
        from PIL import Image

        bpy = self.bpy
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        centre = Vector(((lo + hi) / 2).tolist())
        radius = float(np.linalg.norm(hi - lo)) / 2 or 1.0
        view = Vector((-0.55, -1.0, 0.6)).normalized()
        right_axis = view.cross(Vector((0, 0, 1))).normalized() * -1  # the camera's right, in the floor plane
        offset = np.array(right_axis * (2.05 * radius), dtype=np.float32)
        objects = [self._add("l", vertices, triangles, *left, np.zeros(3, dtype=np.float32)),
                   self._add("r", vertices, triangles, *right, offset)]
        middle = centre + right_axis * (1.025 * radius)
        self.camera.data.ortho_scale = 2 * 2.05 * radius
        self.camera.data.clip_end = radius * 12
        self.camera.location = middle + view * radius * 4
        self.camera.rotation_euler = (middle - self.camera.location).to_track_quat("-Z", "Y").to_euler()
        with quiet_stdout():
            bpy.ops.render.render(write_still=True)
        for obj in objects:
            mesh = obj.data
            materials = list(mesh.materials)
            bpy.data.objects.remove(obj)
            bpy.data.meshes.remove(mesh)
            for material in materials:
                bpy.data.materials.remove(material)
        image = Image.open(self.path).convert("RGBA")
        image.load()
        return image


# --- 5. the index ---------------------------------------------------------------------------------------------


def load_overrides(path: Path = OVERRIDES_PATH) -> dict:
    if not path.is_file():
        return {}
    data = json.loads(path.read_text(encoding="utf-8"))
    return {k: v for k, v in data.items() if not k.startswith("_")}  # '_comment' and the like


def summarise(records: list, skips: list, unmapped: list) -> dict:
    """Counts per category and split, and the label sources' shares: of components, and of area
    (each model's surface counted as one, so a huge model does not outweigh the rest)."""
    by_category = {c: {"train": 0, "test": 0} for c in roles.FURNITURE}
    sources_count, sources_area = Counter(), Counter()
    for r in records:
        by_category[r["category"]][r["split"]] += 1
        model_area = sum(c["area"] for c in r["components"]) or 1.0
        for c in r["components"]:
            sources_count[c["source"]] += 1
            sources_area[c["source"]] += c["area"] / model_area
    n_components = sum(sources_count.values()) or 1
    n_models = len(records) or 1
    return {
        "models": len(records),
        "train": sum(r["split"] == "train" for r in records),
        "test": sum(r["split"] == "test" for r in records),
        "categories_with_models": sum(1 for v in by_category.values() if v["train"] + v["test"]),
        "by_category": {c: v for c, v in by_category.items() if v["train"] + v["test"]},
        "by_catalog": dict(sorted(Counter(r["catalog"] for r in records).items())),
        "components": sum(r["n_components"] for r in records),
        "triangles": sum(r["n_triangles"] for r in records),
        "label_sources_components": {s: round(n / n_components, 4) for s, n in sources_count.most_common()},
        "label_sources_area": {s: round(a / n_models, 4) for s, a in sources_area.most_common()},
        "skipped": dict(Counter(s["reason"] for s in skips).most_common()),
        "unmapped_entries": len(unmapped),
    }


def make_index(records: list, skips: list, unmapped: list, mapping: list) -> dict:
    return {
        "schema": SCHEMA, "version": SCHEMA_VERSION, "rules_version": RULES_VERSION,
        "built_by": "dev.build.model_library",
        "units": "metres, Z up, front facing -Y; vertices as Sweet Home 3D sizes them from the catalog",
        "arrays": {"vertices": "float32 (V,3)", "triangles": "int32 (F,3)", "tri_component": "int32 (F,)",
                   "tri_material": "int32 (F,) index into materials",
                   "component_role": "int16 (C,) index into roles[category]"},
        "roles": {c: list(roles.category(c).roles) for c in roles.FURNITURE},
        "split": {"test_catalogs": list(TEST_CATALOGS),
                  "reason": "whole catalogs: no designer, modelling style or naming language of the test "
                            "models is seen in training"},
        "licences": {lib: lic for lib, (_, lic) in LIBRARIES.items()},
        "summary": summarise(records, skips, unmapped),
        "models": records,
        "skipped": skips,
        "mapping": mapping,
        "unmapped": unmapped,
    }


# --- CLI -----------------------------------------------------------------------------------------------------


def plan(sh3d: Path, log) -> tuple:
    """(entries to build with their category, mapping rows, unmapped rows)."""
    ensure_jar_models(sh3d, log)
    todo, mapping, unmapped, seen = [], [], [], set()
    for entry in list_entries(sh3d):
        category, reason = map_category(entry)
        row = {"catalog": entry.library, "name": entry.name, "sh3d_category": entry.sh3d_category,
               "id": entry.id, "reason": reason}
        if category is None:
            unmapped.append(row)
            continue
        if entry.id in seen:  # two entries of one model (the jar's light sources) are one model
            unmapped.append({**row, "reason": "duplicate model"})
            continue
        seen.add(entry.id)
        mapping.append({**row, "category": category})
        todo.append((entry, category))
    return todo, mapping, unmapped


def main(argv=None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sh3d", type=Path, default=SH3D)
    parser.add_argument("--out", type=Path, default=None,
                        help="default .cache/fcol-database/models (models-quick with --quick, so a quick "
                             "build never replaces the full index)")
    parser.add_argument("--quick", action="store_true", help=f"build only {', '.join(QUICK_IDS)}")
    parser.add_argument("--contact-sheets", action="store_true", help="render the review sheets")
    parser.add_argument("--sheets-dir", type=Path, default=None,
                        help="where the sheets go (default: <out>/../contact_sheets)")
    parser.add_argument("--jobs", type=int, default=min(4, os.cpu_count() or 1))
    parser.add_argument("--overrides", type=Path, default=OVERRIDES_PATH)
    args = parser.parse_args(argv)
    t0 = time.time()
    sh3d = args.sh3d
    out = args.out or DATABASE_CACHE / ("models-quick" if args.quick else "models")
    out.mkdir(parents=True, exist_ok=True)
    log_file = open(out / "build.log", "a", encoding="utf-8")

    def log(message: str) -> None:
        print(message, flush=True)
        log_file.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} {message}\n")
        log_file.flush()

    if not (sh3d / "catalogs").is_dir():
        log(f"no Sweet Home 3D cache at {sh3d}: run dev/build/fetch_sweethome3d.sh first")
        return 2
    overrides = load_overrides(args.overrides)
    todo, mapping, unmapped = plan(sh3d, log)
    if args.quick:
        todo = [t for t in todo if t[0].id in QUICK_IDS]
    log(f"{len(todo)} models to build, {len(unmapped)} catalog entries skipped by the category rules")
    mapped = Counter(category for _, category in todo)
    log("mapped: " + ", ".join(f"{c} {n}" for c, n in sorted(mapped.items())))
    why = Counter(row["reason"].split(" (")[0] for row in unmapped)
    log("not mapped: " + ", ".join(f"{r} {n}" for r, n in why.most_common()))
    jobs = [(sh3d, out, entry, category, overrides.get(entry.id, {})) for entry, category in todo]
    records, skips, rebuilt = [], [], 0
    executor = ProcessPoolExecutor(args.jobs) if args.jobs > 1 else None
    results = executor.map(process, jobs, chunksize=2) if executor else map(process, jobs)
    for k, result in enumerate(results, 1):
        rebuilt += not result["cached"]
        if "record" in result:
            records.append(result["record"])
            r = result["record"]
            status = f"{r['category']}, {r['n_components']} components"
        else:
            skips.append(result["skip"])
            s = result["skip"]
            status = f"SKIPPED ({s['reason']}{': ' + s['detail'] if s['detail'] else ''})"
            log(f"skip {s['id']}: {s['reason']} {s['detail']}")
        if not result["cached"] or k == len(jobs) or k % 25 == 0:
            print(f"[{k}/{len(jobs)}] {jobs[k - 1][2].id}: {status}"
                  f"{' (cached)' if result['cached'] else ''}", flush=True)
    if executor:
        executor.shutdown()
    records.sort(key=lambda r: r["id"])
    skips.sort(key=lambda s: s["id"])
    index = make_index(records, skips, unmapped, mapping)
    write_json(out / "index.json", index)
    s = index["summary"]
    log(f"built {s['models']} models ({s['train']} train, {s['test']} test) over {s['categories_with_models']} "
        f"categories, {s['components']} components; rebuilt {rebuilt}, skipped {len(skips)} {s['skipped']}; "
        f"label sources (components) {s['label_sources_components']}; {time.time() - t0:.1f} s")
    if args.contact_sheets:
        t1 = time.time()
        sheets_dir = args.sheets_dir or out.parent / "contact_sheets"
        render_contact_sheets(out, records, sheets_dir, log=log)
        log(f"contact sheets in {time.time() - t1:.1f} s")
    log_file.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
