"""The image objects of a database as arrays: what the loader reads instead of parsing image_objects.json.

    image_objects.npz   written by the database build from image_objects.json (arrays_of, below)

Parsing 1,750 records of hex colours and converting every palette to CIELAB
took most of a cold start's database load; these arrays hold the same
records with the palettes as 8-bit sRGB, weights and their CIELAB already
computed, and the parts as flat columns. The manifest names the file with
the SHA-256 of its bytes and of the image_objects.json it was made from:
the loader uses the arrays only when the JSON is still that one (an edited
JSON is parsed as before), and refuses arrays whose own hash is wrong. The
arrays are checked as the JSON records are (known categories, sources,
splits, roles and materials, fractions within 0..1, thumbnails inside the
database), column by column, so a hostile file is refused as a whole.
np.load runs with allow_pickle=False: nothing in the file can execute code.
The file is read whole, not memory-mapped: its hash is checked on every
byte anyway, and 2.6 MB read in a few milliseconds.

Palettes: `palette_rgb8` (K, 5, 3) uint8, `palette_weights` (K, 5) and
`palette_lab` (K, 5, 3) float64, the image objects' own palettes first
(row n for object n), then the parts' (row N + j for part j). The sRGB
colours are the bytes of the hex codes, so rgb8 / 255 is exactly what
parse_hex gives, and the CIELAB is srgb_to_lab of each palette's (5, 3)
colours, the call the extension makes.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from pathlib import Path

import numpy as np

from .palette import PALETTE_SIZE, Palette, srgb_to_lab

FILE = "image_objects.npz"
ROLE_SEPARATOR = "|"
STRING_COLUMNS = ("id", "source", "category", "split", "thumbnail", "licence", "origin")
PART_STRING_COLUMNS = ("part_roles", "part_material")
PART_NUMBER_COLUMNS = ("part_area", "part_centroid_y", "part_extent_y")
INDEX_COLUMNS = ("part_start",)
PALETTE_COLUMNS = ("palette_rgb8", "palette_weights", "palette_lab")
COLUMNS = STRING_COLUMNS + PART_STRING_COLUMNS + PART_NUMBER_COLUMNS + INDEX_COLUMNS + PALETTE_COLUMNS
# Text columns of few distinct values are stored as those values and an index into them per row
# (<column>_values, <column>_codes): the licences alone would take 1.2 MB as fixed-width text.
CODED = ("source", "category", "split", "licence", "part_roles", "part_material")


def sha256_of(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _text(value) -> str:
    return "" if value is None else str(value)


def arrays_of(records: list[dict]) -> dict:
    """The columns of image_objects.json's records (as the database build writes them)."""
    parts = [p for r in records for p in r["parts"]]
    palettes = [Palette.from_json(r["palette"]) for r in records] + [Palette.from_json(p["palette"]) for p in parts]
    for p in parts:
        if any(ROLE_SEPARATOR in role for role in p["roles"]):
            raise ValueError(f"a role name contains {ROLE_SEPARATOR!r}: {p['roles']}")
    columns = {
        "id": [r["id"] for r in records],
        "source": [r["source"] for r in records],
        "category": [r["category"] for r in records],
        "split": [_text(r.get("split")) for r in records],
        "thumbnail": [_text(r.get("thumbnail")) for r in records],
        "licence": [r["licence"] for r in records],
        "origin": [json.dumps(r.get("origin") or {}, sort_keys=True) for r in records],
        "part_roles": [ROLE_SEPARATOR.join(p["roles"]) for p in parts],
        "part_material": [_text(p.get("material_category")) for p in parts],
    }
    out = {}
    for key, values in columns.items():
        if key in CODED:
            distinct, codes = np.unique(np.array(values, dtype=str), return_inverse=True)
            out[f"{key}_values"], out[f"{key}_codes"] = distinct, codes.astype(np.int32)
        else:
            out[key] = np.array(values, dtype=str)
    for k in PART_NUMBER_COLUMNS:
        out[k] = np.array([p[k.removeprefix("part_")] for p in parts], dtype=np.float64)
    out["part_start"] = np.cumsum([0] + [len(r["parts"]) for r in records]).astype(np.int64)
    rows = (-1, PALETTE_SIZE, 3)
    out["palette_rgb8"] = np.array([np.round(p.colors * 255) for p in palettes], dtype=np.uint8).reshape(rows)
    out["palette_weights"] = np.array([p.weights for p in palettes], dtype=np.float64).reshape(-1, PALETTE_SIZE)
    # One palette at a time: the (5, 3) call the extension makes, so the stored values are its own bits.
    out["palette_lab"] = np.array([srgb_to_lab(p.colors) for p in palettes], dtype=np.float64).reshape(rows)
    return out


def to_bytes(arrays: dict) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def read(data: bytes, fail) -> dict:
    """The columns of an image_objects.npz file's bytes; `fail(message)` raises when they are not its format."""
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        fail(f"is corrupt or truncated: {exc}")
    for key in CODED:
        values, codes = arrays.pop(f"{key}_values", None), arrays.pop(f"{key}_codes", None)
        if values is None or codes is None:
            continue  # reported as a missing column below
        if codes.dtype.kind not in "iu" or codes.ndim != 1 or values.ndim != 1 \
                or (len(codes) and (codes.min() < 0 or codes.max() >= len(values))):
            fail(f"{key}_codes do not index {key}_values")
        arrays[key] = values[codes]
    missing = [k for k in COLUMNS if k not in arrays]
    if missing:
        fail(f"lacks the columns {missing}")
    n = len(arrays["id"])
    starts = arrays["part_start"]
    if starts.dtype.kind not in "iu" or starts.shape != (n + 1,) or starts[0] != 0 or np.any(np.diff(starts) < 0):
        fail("part_start is not an offset per image object")
    n_parts = int(starts[-1])
    shapes = {k: (n,) for k in STRING_COLUMNS}
    shapes.update({k: (n_parts,) for k in PART_STRING_COLUMNS + PART_NUMBER_COLUMNS})
    k_pal = n + n_parts
    shapes.update(palette_rgb8=(k_pal, PALETTE_SIZE, 3), palette_weights=(k_pal, PALETTE_SIZE),
                  palette_lab=(k_pal, PALETTE_SIZE, 3))
    for key, shape in shapes.items():
        if arrays[key].shape != shape:
            fail(f"{key} has shape {arrays[key].shape}, not {shape}")
    for key in STRING_COLUMNS + PART_STRING_COLUMNS:
        if arrays[key].dtype.kind != "U":
            fail(f"{key} is not text")
    if arrays["palette_rgb8"].dtype != np.uint8:
        fail("palette_rgb8 is not 8-bit")
    for key in PART_NUMBER_COLUMNS + ("palette_weights", "palette_lab"):
        if arrays[key].dtype != np.float64 or not np.all(np.isfinite(arrays[key])):
            fail(f"{key} is not finite numbers")
    return arrays


def file_entry(json_bytes: bytes, npz_bytes: bytes) -> dict:
    """The manifest's record of an image_objects.npz made from image_objects.json's bytes."""
    return {"file": FILE, "sha256": sha256_of(npz_bytes), "source_sha256": sha256_of(json_bytes)}


def write(folder: Path, records_file: str = "image_objects.json") -> dict:
    """Write folder/image_objects.npz from folder/<records_file>; returns its manifest entry."""
    folder = Path(folder)
    json_bytes = (folder / records_file).read_bytes()
    npz_bytes = to_bytes(arrays_of(json.loads(json_bytes)["image_objects"]))
    partial = folder / f".{FILE}.partial"
    partial.write_bytes(npz_bytes)
    partial.replace(folder / FILE)
    return file_entry(json_bytes, npz_bytes)
