"""Connected components of a polygon mesh, after welding duplicate vertices.

Furniture models are unstructured: many disconnected pieces, and pieces split
along UV or normal seams into duplicate vertices. Welding first makes a
component a physical piece rather than a seam island.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

# Relative to the mesh's bounding-box diagonal.
WELD_TOLERANCE = 1e-5


def weld_vertices(vertices: np.ndarray, tolerance: float = WELD_TOLERANCE) -> np.ndarray:
    """For each vertex, the index of its welded representative: vertices closer than the tolerance are one.

    Pairs are found by distance, not by rounding onto a grid, so a mesh welds the same wherever it sits
    and at whatever scale: a grid's cell borders would split near-duplicates by their absolute position.
    """
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    if len(vertices) == 0:
        return np.zeros(0, dtype=np.int64)
    corner = vertices.min(axis=0)
    diagonal = float(np.linalg.norm(vertices.max(axis=0) - corner)) or 1.0
    # Exact duplicates first: a seam can hold many copies of one position, and their pairs would be quadratic.
    positions, exact = np.unique(vertices - corner, axis=0, return_inverse=True)
    pairs = cKDTree(positions).query_pairs(diagonal * tolerance, output_type="ndarray")
    n = len(positions)
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, welded = connected_components(graph, directed=False)
    return welded[exact.reshape(-1)].astype(np.int64)


def polygon_components(
    vertices: np.ndarray,
    loop_vertices: np.ndarray,
    loop_starts: np.ndarray,
    loop_totals: np.ndarray,
    tolerance: float = WELD_TOLERANCE,
) -> np.ndarray:
    """Component id per polygon, numbered 0..C-1 in order of first appearance."""
    loop_starts = np.asarray(loop_starts, dtype=np.int64)
    loop_totals = np.asarray(loop_totals, dtype=np.int64)
    n_polys = len(loop_starts)
    if n_polys == 0:
        return np.zeros(0, dtype=np.int64)
    welded = weld_vertices(vertices, tolerance)[np.asarray(loop_vertices, dtype=np.int64)]
    n_nodes = int(welded.max()) + 1
    # Link each loop's vertex to the next loop's vertex of the same polygon.
    poly_of_loop = np.repeat(np.arange(n_polys), loop_totals)
    loop_index = np.arange(len(welded))
    offset = loop_index - loop_starts[poly_of_loop]
    next_loop = loop_starts[poly_of_loop] + (offset + 1) % loop_totals[poly_of_loop]
    graph = coo_matrix(
        (np.ones(len(welded), dtype=np.int8), (welded, welded[next_loop])), shape=(n_nodes, n_nodes)
    )
    _, vertex_component = connected_components(graph, directed=False)
    raw = vertex_component[welded[loop_starts]]
    _, first = np.unique(raw, return_index=True)
    renumber = np.empty(raw.max() + 1, dtype=np.int64)
    renumber[raw[np.sort(first)]] = np.arange(len(first))
    return renumber[raw]


def triangle_components(vertices: np.ndarray, triangles: np.ndarray, tolerance: float = WELD_TOLERANCE) -> np.ndarray:
    """Component id per triangle of a triangle mesh, as `polygon_components` numbers them."""
    triangles = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    n = len(triangles)
    return polygon_components(vertices, triangles.reshape(-1), np.arange(n) * 3, np.full(n, 3), tolerance)
