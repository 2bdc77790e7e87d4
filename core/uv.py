"""UV maps as numbers: whether one is usable, its scale, and generating one with xatlas."""

from __future__ import annotations

import numpy as np


def polygon_uv_areas(loop_uvs: np.ndarray, loop_starts: np.ndarray, loop_totals: np.ndarray) -> np.ndarray:
    """Area of each polygon in UV space (shoelace over its loops)."""
    loop_uvs = np.asarray(loop_uvs, dtype=np.float64).reshape(-1, 2)
    loop_starts = np.asarray(loop_starts, dtype=np.int64)
    loop_totals = np.asarray(loop_totals, dtype=np.int64)
    poly_of_loop = np.repeat(np.arange(len(loop_starts)), loop_totals)
    offset = np.arange(len(loop_uvs)) - loop_starts[poly_of_loop]
    nxt = loop_starts[poly_of_loop] + (offset + 1) % loop_totals[poly_of_loop]
    cross = loop_uvs[:, 0] * loop_uvs[nxt, 1] - loop_uvs[nxt, 0] * loop_uvs[:, 1]
    return 0.5 * np.abs(np.bincount(poly_of_loop, weights=cross, minlength=len(loop_starts)))


def is_usable(loop_uvs: np.ndarray, loop_starts, loop_totals, polygon_areas: np.ndarray) -> bool:
    """A UV map is usable when it is finite and most of the surface has non-degenerate UVs.

    Importers often leave an all-zero or collapsed map behind; texturing
    through one gives a single flat colour.
    """
    loop_uvs = np.asarray(loop_uvs, dtype=np.float64)
    if len(loop_uvs) == 0 or not np.all(np.isfinite(loop_uvs)):
        return False
    uv_area = polygon_uv_areas(loop_uvs, loop_starts, loop_totals)
    total = float(np.sum(polygon_areas))
    if total <= 0:
        return False
    covered = float(np.sum(polygon_areas[uv_area > 1e-12 * max(uv_area.max(), 1e-30)]))
    return uv_area.sum() > 0 and covered / total > 0.9


def metres_per_uv_unit(loop_uvs, loop_starts, loop_totals, polygon_areas_m2) -> float:
    """How many metres of surface one UV unit spans, averaged over the mesh by area."""
    uv_area = float(polygon_uv_areas(loop_uvs, loop_starts, loop_totals).sum())
    if uv_area <= 0:
        return 1.0
    return float(np.sqrt(np.sum(polygon_areas_m2) / uv_area))


def scale_to_metres(loop_uvs, loop_starts, loop_totals, polygon_areas_m2, polygon_groups) -> np.ndarray:
    """UVs rescaled so one unit is one metre, each group of polygons by its own factor.

    A model's pieces are often unwrapped at different scales (one textured
    part in 0..1, another in centimetres); scaling each connected piece on its
    own gives every piece the same real-world texel size.
    """
    loop_uvs = np.asarray(loop_uvs, dtype=np.float64).reshape(-1, 2)
    groups = np.asarray(polygon_groups, dtype=np.int64)
    n = int(groups.max()) + 1 if len(groups) else 0
    uv_area = np.bincount(groups, weights=polygon_uv_areas(loop_uvs, loop_starts, loop_totals), minlength=n)
    surface = np.bincount(groups, weights=np.asarray(polygon_areas_m2, dtype=np.float64), minlength=n)
    overall = metres_per_uv_unit(loop_uvs, loop_starts, loop_totals, polygon_areas_m2)
    # A piece with no UV area of its own (a collapsed island) takes the overall scale.
    factor = np.where(uv_area > 1e-12, np.sqrt(surface / np.maximum(uv_area, 1e-30)), overall)
    loop_groups = np.repeat(groups, np.asarray(loop_totals, dtype=np.int64))
    return loop_uvs * factor[loop_groups][:, None]


def fan_triangles(loop_starts, loop_totals) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of a fan triangulation as loop indices, and each triangle's polygon."""
    loop_starts = np.asarray(loop_starts, dtype=np.int64)
    loop_totals = np.asarray(loop_totals, dtype=np.int64)
    n_tris = np.maximum(loop_totals - 2, 0)
    poly = np.repeat(np.arange(len(loop_starts)), n_tris)
    k = np.arange(len(poly)) - np.repeat(np.cumsum(n_tris) - n_tris, n_tris)
    first = loop_starts[poly]
    tris = np.stack([first, first + k + 1, first + k + 2], axis=1)
    return tris, poly


def generate_uvs(vertices, loop_vertices, loop_starts, loop_totals) -> np.ndarray:
    """A fresh per-loop UV map by xatlas, charts packed into the unit square."""
    import xatlas

    loop_vertices = np.asarray(loop_vertices, dtype=np.int64)
    tris, _ = fan_triangles(loop_starts, loop_totals)
    faces = loop_vertices[tris].astype(np.uint32)
    vmapping, indices, uvs = xatlas.parametrize(np.asarray(vertices, dtype=np.float32), faces)
    loop_uvs = np.zeros((len(loop_vertices), 2), dtype=np.float64)
    # Loops shared by several fan triangles take the first triangle's corner.
    flat_loops = tris.reshape(-1)[::-1]
    flat_uvs = uvs[indices.reshape(-1)][::-1]
    loop_uvs[flat_loops] = flat_uvs
    return loop_uvs
