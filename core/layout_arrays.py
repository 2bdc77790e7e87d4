"""Layouts (core/theme_adapt.Layout) of many image objects as arrays, and the key of what they are computed from.

A node's states are laid out together when a recommendation first adapts
them; theme_adapt.Adapter keeps the batch in an ArrayStore
(core/array_store.py) under content_key, so a later session reads what it
computed instead of laying the 1,000 states of a room out again. The arrays
hold the layouts' own values (float64 CIELAB, int64 indices, text), so the
layouts read back are equal, bit for bit, to the computed ones.
"""

from __future__ import annotations

import hashlib

import numpy as np

from . import materials, palette, part_swatches, theme_adapt
from .array_store import code_digest
from .palette import PALETTE_SIZE


def content_key(image_objects) -> str:
    """Everything theme_adapt.layout reads of these image objects (in order), and the code it runs."""
    digest = hashlib.blake2b(digest_size=16)
    digest.update(code_digest(theme_adapt, part_swatches, materials, palette).encode())
    for o in image_objects:
        digest.update(repr((o.id, [(p.roles, p.material_category) for p in o.parts])).encode())
        digest.update(np.ascontiguousarray(o.palette.colors, dtype=np.float64).tobytes())
        for p in o.parts:
            digest.update(np.ascontiguousarray(p.palette.colors, dtype=np.float64).tobytes())
    return digest.hexdigest()


def to_arrays(layouts: list) -> dict:
    def rows(arrays):
        return np.concatenate([np.asarray(a, dtype=np.float64).reshape(-1, 3) for a in arrays] or [np.zeros((0, 3))])

    return {
        "part_count": np.array([len(lay.parts) for lay in layouts], dtype=np.int64),
        "parts": np.array([k for lay in layouts for k in lay.parts], dtype=np.int64),
        "sources": rows(lay.sources for lay in layouts),
        "entry_part": np.array([lay.entry_part for lay in layouts], dtype=np.int64).reshape(-1, PALETTE_SIZE),
        "natural_count": np.array([len(lay.natural) for lay in layouts], dtype=np.int64),
        "natural": np.array([k for lay in layouts for k in lay.natural], dtype=np.int64),
        "natural_sources": rows(lay.natural_sources for lay in layouts),
        "natural_categories": np.array([c for lay in layouts for c in lay.natural_categories], dtype=str),
        "entry_natural": np.array([lay.entry_natural for lay in layouts], dtype=np.int64).reshape(-1, PALETTE_SIZE),
    }


def from_arrays(arrays: dict, n: int) -> list | None:
    """The n layouts of to_arrays' columns; None when they are not n layouts' columns."""
    try:
        part_count, natural_count = arrays["part_count"], arrays["natural_count"]
        parts, sources, entry_part = arrays["parts"], arrays["sources"], arrays["entry_part"]
        natural, natural_sources = arrays["natural"], arrays["natural_sources"]
        categories, entry_natural = arrays["natural_categories"].tolist(), arrays["entry_natural"]
    except KeyError:
        return None
    if (part_count.shape != (n,) or natural_count.shape != (n,) or entry_part.shape != (n, PALETTE_SIZE)
            or entry_natural.shape != (n, PALETTE_SIZE) or len(parts) != int(part_count.sum())
            or sources.shape != (len(parts), 3) or len(natural) != int(natural_count.sum())
            or natural_sources.shape != (len(natural), 3) or len(categories) != len(natural)):
        return None
    out, p, q = [], 0, 0
    parts, natural = parts.tolist(), natural.tolist()
    for i, (np_, nq) in enumerate(zip(part_count.tolist(), natural_count.tolist())):
        out.append(theme_adapt.Layout(tuple(parts[p:p + np_]), sources[p:p + np_].copy(), entry_part[i].copy(),
                                      tuple(natural[q:q + nq]), natural_sources[q:q + nq].copy(),
                                      tuple(categories[q:q + nq]), entry_natural[i].copy()))
        p, q = p + np_, q + nq
    return out
