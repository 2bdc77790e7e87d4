"""The image-model database: its format and a loader that validates everything.

A database is a folder (`make database`, python -m dev.build.database, writes it):

    manifest.json        {"schema": "furniture_colorizer.database", "schema_version": 1,
                          "files": {"image_objects": ..., "scene_records": ..., "models": ...},
                          "counts": {...}}
    image_objects.json   {"image_objects": [{"id", "source": "render"|"photo", "category",
                          "split", "palette", "thumbnail", "licence", "origin",
                          "parts": [{"roles", "material_category", "palette", "area",
                                     "centroid_y", "extent_y"}]}]}
    image_objects.npz    the same records as arrays, made from image_objects.json by the build
                         (core/database_arrays.py; manifest "arrays": its file and hashes)
    scene_records.json   {"scene_records": [{"id", "source", "objects": [image object ids]}]}
    models.json          {"models": [{"id", "category", "catalog", "creator", "licence",
                          "split", "n_components", "roles": {role: area share}}]}
    thumbs/              JPEG thumbnails of the render image objects
    textures/            the texture library (core/textures.py)
    ATTRIBUTION.md

Only JSON is parsed and NPZ arrays read with allow_pickle=False: nothing in
a database can execute code. The image objects come from the arrays while
image_objects.json is the file they were made from (its hash says so), else
from the JSON. Every record is checked on load; the first problem raises DatabaseError naming the file and
the record, so a corrupt, truncated, wrong-version or hostile file is refused
as a whole instead of half-loaded.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import database_arrays, materials, roles
from .errors import ColorizerError, PaletteError
from .jsonfile import MAX_FILE_BYTES, read_versioned
from .palette import Palette

SCHEMA = "furniture_colorizer.database"
SCHEMA_VERSION = 1
SOURCES = ("render", "photo")
SPLITS = ("train", "test", None)


class DatabaseError(ColorizerError):
    """The database is missing, corrupt, of another version, or inconsistent."""


@dataclass(frozen=True)
class Part:
    roles: tuple
    material_category: str | None
    palette: Palette
    area: float
    centroid_y: float
    extent_y: float


@dataclass(frozen=True)
class ImageObject:
    id: str
    source: str
    category: str
    split: str | None
    parts: tuple
    palette: Palette
    thumbnail: Path | None
    licence: str
    origin: dict


@dataclass(frozen=True)
class SceneRecord:
    id: str
    source: str
    objects: tuple


@dataclass(frozen=True)
class ModelEntry:
    id: str
    category: str
    catalog: str
    creator: str
    licence: str
    split: str
    n_components: int
    roles: dict


class _Checker:
    """Type checks that say which file and which record failed."""

    def __init__(self, path: Path):
        self.path = path
        self.where = ""

    def fail(self, message: str):
        raise DatabaseError(f"{self.path.name}{self.where}: {message}")

    def field(self, record: dict, key: str, kind, *, optional=False):
        if not isinstance(record, dict):
            self.fail("a record is not an object")
        if key not in record or record[key] is None:
            if optional:
                return None
            self.fail(f"missing '{key}'")
        value = record[key]
        if kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                self.fail(f"'{key}' is not a finite number")
            return float(value)
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            self.fail(f"'{key}' should be {kind.__name__}")
        return value

    def palette(self, record: dict, key: str = "palette") -> Palette:
        try:
            return Palette.from_json(self.field(record, key, dict))
        except (PaletteError, KeyError, TypeError, ValueError) as exc:
            self.fail(f"bad palette in '{key}': {exc}")

    def fraction(self, record: dict, key: str) -> float:
        value = self.field(record, key, float)
        if not -1e-6 <= value <= 1 + 1e-6:
            self.fail(f"'{key}' = {value} is not within 0..1")
        return value


def _read_json(path: Path, expect_key: str) -> tuple[list, _Checker]:
    if not path.is_file():
        raise DatabaseError(f"the database file {path} is missing")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise DatabaseError(f"{path.name} is larger than any database file should be")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatabaseError(f"{path.name} is corrupt or truncated: {exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get(expect_key), list):
        raise DatabaseError(f"{path.name} has no '{expect_key}' list")
    return data[expect_key], _Checker(path)


def _parse_image_object(record, check: _Checker, root: Path) -> ImageObject:
    check.where = f" [{record.get('id', '?') if isinstance(record, dict) else '?'}]"
    ident = check.field(record, "id", str)
    source = check.field(record, "source", str)
    if source not in SOURCES:
        check.fail(f"unknown source {source!r}")
    category = check.field(record, "category", str)
    if category not in roles.BY_NAME:
        check.fail(f"unknown category {category!r}")
    vocabulary = roles.category(category).roles
    split = check.field(record, "split", str, optional=True)
    if split not in SPLITS:
        check.fail(f"unknown split {split!r}")
    parts = []
    for part in check.field(record, "parts", list):
        part_roles = tuple(check.field(part, "roles", list))
        if source == "render" and (not part_roles or any(r not in vocabulary for r in part_roles)):
            check.fail(f"part roles {part_roles} are not roles of {category}")
        material = check.field(part, "material_category", str, optional=True)
        if material is not None and material not in materials.BY_NAME:
            check.fail(f"unknown material category {material!r}")
        parts.append(Part(part_roles, material, check.palette(part), check.fraction(part, "area"),
                          check.fraction(part, "centroid_y"), check.fraction(part, "extent_y")))
    if not parts:
        check.fail("an image object needs at least one part")
    thumb = check.field(record, "thumbnail", str, optional=True)
    thumbnail = None
    if thumb is not None:
        thumbnail = (root / thumb).resolve()
        if root.resolve() not in thumbnail.parents or not thumbnail.is_file():
            check.fail(f"thumbnail {thumb!r} is not a file inside the database")
    origin = check.field(record, "origin", dict, optional=True) or {}
    return ImageObject(ident, source, category, split, tuple(parts), check.palette(record), thumbnail,
                       check.field(record, "licence", str), origin)


def _image_objects_from_arrays(arrays: dict, root: Path, name: str) -> dict:
    """The image objects of database_arrays.read's columns, checked as _parse_image_object checks a record."""
    ids = arrays["id"]

    def fail(rows, message):
        raise DatabaseError(f"{name} [{ids[int(np.flatnonzero(rows)[0])]}]: {message}")

    starts = arrays["part_start"]
    n, counts = len(ids), np.diff(starts)
    part_object = np.repeat(np.arange(n), counts)

    def of_parts(part_rows):
        """The image objects that own the marked parts."""
        return np.isin(np.arange(n), part_object[part_rows])

    if np.any(counts == 0):
        fail(counts == 0, "an image object needs at least one part")
    for column, known, what in (("source", SOURCES, "source"), ("category", tuple(roles.BY_NAME), "category"),
                                ("split", ("train", "test", ""), "split")):
        bad = ~np.isin(arrays[column], known)
        if np.any(bad):
            fail(bad, f"unknown {what} {str(arrays[column][bad][0])!r}")
    material = arrays["part_material"]
    bad = ~np.isin(material, ("",) + tuple(materials.BY_NAME))
    if np.any(bad):
        fail(of_parts(bad), f"unknown material category {str(material[bad][0])!r}")
    for column in database_arrays.PART_NUMBER_COLUMNS:
        values = arrays[column]
        bad = (values < -1e-6) | (values > 1 + 1e-6)
        if np.any(bad):
            fail(of_parts(bad), f"'{column.removeprefix('part_')}' = {values[bad][0]} is not within 0..1")
    rgb8, weights, lab = arrays["palette_rgb8"], arrays["palette_weights"], arrays["palette_lab"]
    role_lists = {text: tuple(text.split(database_arrays.ROLE_SEPARATOR)) if text else ()
                  for text in np.unique(arrays["part_roles"]).tolist()}
    render_parts = arrays["source"][part_object] == "render"
    pairs = np.unique(np.stack([arrays["category"][part_object][render_parts],
                                arrays["part_roles"][render_parts]], axis=1), axis=0) if np.any(render_parts) else ()
    for category, text in pairs:
        part_roles = role_lists[text]
        vocabulary = roles.category(category).roles
        if not part_roles or any(r not in vocabulary for r in part_roles):
            fail((arrays["category"] == category) & of_parts(arrays["part_roles"] == text),
                 f"part roles {part_roles} are not roles of {category}")
    thumbnails = _checked_thumbnails(arrays["thumbnail"], root, lambda rows, m: fail(rows, m))
    colors = rgb8.astype(np.float64) / 255.0  # exactly parse_hex of the hex codes they were made from
    palettes = [Palette.with_lab(colors[k], weights[k], lab[k]) for k in range(len(rgb8))]
    part_roles = [role_lists[t] for t in arrays["part_roles"].tolist()]
    part_material = [m or None for m in material.tolist()]
    areas, centroids, extents = (arrays[c].tolist() for c in database_arrays.PART_NUMBER_COLUMNS)
    parts = [Part(part_roles[j], part_material[j], palettes[n + j], areas[j], centroids[j], extents[j])
             for j in range(len(part_roles))]
    out = {}
    columns = zip(ids.tolist(), arrays["source"].tolist(), arrays["category"].tolist(), arrays["split"].tolist(),
                  arrays["licence"].tolist(), arrays["origin"].tolist(), starts[:-1].tolist(), starts[1:].tolist())
    for i, (ident, source, category, split, licence, origin, a, b) in enumerate(columns):
        if ident in out:
            raise DatabaseError(f"{name}: image object id {ident!r} appears twice")
        try:
            origin = json.loads(origin)
        except json.JSONDecodeError:
            origin = None
        if not isinstance(origin, dict):
            raise DatabaseError(f"{name} [{ident}]: 'origin' should be dict")
        out[ident] = ImageObject(ident, source, category, split or None, tuple(parts[a:b]), palettes[i],
                                 thumbnails[i], licence, origin)
    return out


def _checked_thumbnails(names: np.ndarray, root: Path, fail) -> list:
    """Each thumbnail's path, None where there is none; `fail(rows, message)` for one outside the database.
    A folder is listed once instead of resolving every path: a name is safe when it is relative, has no
    '..' and names a file of its folder."""
    resolved_root = root.resolve()
    listed, out = {}, []
    for name in names.tolist():
        if not name:
            out.append(None)
            continue
        folder, _, file = name.rpartition("/")
        if name.startswith("/") or "\\" in name or ".." in name.split("/") or not file:
            fail(names == name, f"thumbnail {name!r} is not a file inside the database")
        if folder not in listed:
            try:
                listed[folder] = {e.name for e in os.scandir(resolved_root / folder)
                                  if e.is_file(follow_symlinks=False)}  # no link out of the database
            except OSError:
                listed[folder] = set()
        if file not in listed[folder]:
            fail(names == name, f"thumbnail {name!r} is not a file inside the database")
        out.append(resolved_root / name)
    return out


def _arrays_of(root: Path, manifest: dict, records: Path) -> Path | None:
    """The manifest's image_objects.npz when it was made from `records` as they are now (its source hash),
    else None: the JSON was edited after the build, or the database has no arrays."""
    entry = manifest.get("arrays")
    entry = entry.get("image_objects") if isinstance(entry, dict) else None
    if not isinstance(entry, dict) or not all(isinstance(entry.get(k), str)
                                              for k in ("file", "sha256", "source_sha256")):
        return None
    npz = Path(entry["file"])
    if npz.is_absolute() or ".." in npz.parts or not (root / npz).is_file() or not records.is_file():
        return None
    return root / npz if database_arrays.sha256_of(records.read_bytes()) == entry["source_sha256"] else None


def _image_objects(root: Path, manifest: dict, records_file: str) -> dict:
    """The image objects from the arrays when the manifest's hashes say they are image_objects.json's,
    else parsed from the JSON."""
    path = root / records_file
    npz = _arrays_of(root, manifest, path)
    if npz is None:
        records, check = _read_json(path, "image_objects")
        return _unique([_parse_image_object(r, check, root) for r in records], check.path, "image object")
    data = npz.read_bytes()
    if database_arrays.sha256_of(data) != manifest["arrays"]["image_objects"]["sha256"]:
        raise DatabaseError(f"{npz.name} is damaged (its hash is not the manifest's): "
                            "rebuild the database (make database)")

    def fail(message):
        raise DatabaseError(f"{npz.name} {message}")

    return _image_objects_from_arrays(database_arrays.read(data, fail), root, npz.name)


def _parse_scene(record, check: _Checker, known: dict) -> SceneRecord:
    check.where = f" [{record.get('id', '?') if isinstance(record, dict) else '?'}]"
    objects = tuple(check.field(record, "objects", list))
    missing = [o for o in objects if o not in known]
    if missing:
        check.fail(f"refers to unknown image objects {missing[:3]}")
    return SceneRecord(check.field(record, "id", str), check.field(record, "source", str), objects)


def _parse_model(record, check: _Checker) -> ModelEntry:
    check.where = f" [{record.get('id', '?') if isinstance(record, dict) else '?'}]"
    category = check.field(record, "category", str)
    if category not in roles.BY_NAME:
        check.fail(f"unknown category {category!r}")
    split = check.field(record, "split", str)
    if split not in ("train", "test"):
        check.fail(f"unknown split {split!r}")
    shares = check.field(record, "roles", dict)
    bad = [r for r in shares if r not in roles.category(category).roles]
    if bad:
        check.fail(f"roles {bad} are not roles of {category}")
    return ModelEntry(check.field(record, "id", str), category, check.field(record, "catalog", str),
                      check.field(record, "creator", str), check.field(record, "licence", str), split,
                      check.field(record, "n_components", int), shares)


def _unique(items, path: Path, what: str) -> dict:
    out = {}
    for item in items:
        if item.id in out:
            raise DatabaseError(f"{path.name}: {what} id {item.id!r} appears twice")
        out[item.id] = item
    return out


class Database:
    def __init__(self, root: Path, image_objects: dict, scene_records: dict, models: dict, counts: dict):
        self.root = root
        self.image_objects = image_objects
        self.scene_records = scene_records
        self.models = models
        self.counts = counts

    @staticmethod
    def load(root: str | Path) -> "Database":
        root = Path(root)
        manifest = read_versioned(root / "manifest.json", SCHEMA, SCHEMA_VERSION, DatabaseError, "database")
        files = manifest.get("files")
        if not isinstance(files, dict) or not all(isinstance(files.get(k), str)
                                                  for k in ("image_objects", "scene_records", "models")):
            raise DatabaseError("manifest.json does not name the database's files")
        for name in files.values():
            if Path(name).is_absolute() or ".." in Path(name).parts:
                raise DatabaseError(f"manifest.json names a file outside the database: {name!r}")
        image_objects = _image_objects(root, manifest, files["image_objects"])
        records, check = _read_json(root / files["scene_records"], "scene_records")
        scenes = _unique([_parse_scene(r, check, image_objects) for r in records], check.path, "scene record")
        records, check = _read_json(root / files["models"], "models")
        models = _unique([_parse_model(r, check) for r in records], check.path, "model")
        return Database(root, image_objects, scenes, models, manifest.get("counts", {}))

    def of_category(self, category: str, source: str | None = None) -> list[ImageObject]:
        return [o for o in self.image_objects.values()
                if o.category == category and (source is None or o.source == source)]
