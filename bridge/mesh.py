"""Mesh data of a Blender object as numpy arrays (foreach_get, no Python loops)."""

from dataclasses import dataclass

import numpy as np

from ..core import components


@dataclass
class MeshArrays:
    vertices: np.ndarray  # (V, 3) local coordinates
    loop_vertices: np.ndarray  # (L,)
    loop_starts: np.ndarray  # (P,)
    loop_totals: np.ndarray  # (P,)
    polygon_areas: np.ndarray  # (P,) local units
    material_indices: np.ndarray  # (P,)


def read_mesh(mesh) -> MeshArrays:
    n_v, n_l, n_p = len(mesh.vertices), len(mesh.loops), len(mesh.polygons)
    vertices = np.empty(n_v * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", vertices)
    loop_vertices = np.empty(n_l, dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", loop_vertices)
    starts = np.empty(n_p, dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", starts)
    totals = np.empty(n_p, dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", totals)
    areas = np.empty(n_p, dtype=np.float32)
    mesh.polygons.foreach_get("area", areas)
    mat_idx = np.empty(n_p, dtype=np.int32)
    mesh.polygons.foreach_get("material_index", mat_idx)
    return MeshArrays(vertices.reshape(-1, 3), loop_vertices, starts, totals, areas.astype(np.float64), mat_idx)


def world_area_scale(obj) -> float:
    """Factor from local to world surface area (exact for uniform scale)."""
    det = abs(obj.matrix_world.to_3x3().determinant())
    return det ** (2.0 / 3.0) if det > 0 else 1.0


def polygon_components(obj) -> np.ndarray:
    """Connected component per polygon of a mesh object, duplicate vertices welded."""
    arrays = read_mesh(obj.data)
    return components.polygon_components(
        arrays.vertices, arrays.loop_vertices, arrays.loop_starts, arrays.loop_totals
    )


def slot_areas(obj) -> np.ndarray:
    """World surface area under each material slot."""
    arrays = read_mesh(obj.data)
    n = max(len(obj.material_slots), 1)
    idx = np.clip(arrays.material_indices, 0, n - 1)
    return np.bincount(idx, weights=arrays.polygon_areas, minlength=n) * world_area_scale(obj)
