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


def positions_and_corners(mesh) -> tuple[np.ndarray, np.ndarray]:
    """(positions (V*3) float32, corner vertices (L) int32): raw attribute reads where Blender has them,
    else the slower RNA ones."""
    positions = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    corners = np.empty(len(mesh.loops), dtype=np.int32)
    attributes = mesh.attributes
    position = attributes.get("position")
    if position is not None and position.data_type == "FLOAT_VECTOR" and len(position.data) == len(mesh.vertices):
        position.data.foreach_get("vector", positions)
    else:
        mesh.vertices.foreach_get("co", positions)
    corner_vert = attributes.get(".corner_vert")
    if corner_vert is not None and corner_vert.data_type == "INT" and len(corner_vert.data) == len(mesh.loops):
        corner_vert.data.foreach_get("value", corners)
    else:
        mesh.loops.foreach_get("vertex_index", corners)
    return positions, corners


def _material_index_attribute(mesh):
    """The mesh's material_index attribute when it is the one Blender keeps them in, else None (none set yet)."""
    attr = mesh.attributes.get("material_index")
    if attr is not None and attr.data_type == "INT" and attr.domain == "FACE" and len(attr.data) == len(mesh.polygons):
        return attr
    return None


def material_indices(mesh) -> np.ndarray:
    """Every polygon's material index (int32): the same values as polygons' foreach_get, read as one raw copy
    of the attribute where it exists (the RNA read costs about 1 ms per 10,000 faces)."""
    out = np.empty(len(mesh.polygons), dtype=np.int32)
    attr = _material_index_attribute(mesh)
    if attr is not None:
        attr.data.foreach_get("value", out)
    else:
        mesh.polygons.foreach_get("material_index", out)
    return out


def set_material_indices(mesh, indices) -> None:
    """Set every polygon's material index, through the attribute where it exists (see material_indices)."""
    indices = np.ascontiguousarray(indices, dtype=np.int32)
    attr = _material_index_attribute(mesh)
    if attr is None and mesh.attributes.get("material_index") is None:
        # Clearing a mesh's materials removes the attribute: it is made again, as writing the RNA would.
        try:
            made = mesh.attributes.new("material_index", "INT", "FACE")
        except RuntimeError:
            made = None
        attr = _material_index_attribute(mesh)
        if attr is None and made is not None:
            mesh.attributes.remove(made)
    if attr is not None:
        attr.data.foreach_set("value", indices)
    else:
        mesh.polygons.foreach_set("material_index", indices)


# Farther than this from its origin a vertex is not furniture, and squared (surface areas, unwrapping) it
# would overflow Blender's 32-bit floats: xatlas never returns on a mesh 1e25 units wide.
MAX_COORDINATE = 1e9


def vertex_problem(mesh) -> str | None:
    """Why the mesh's vertex positions cannot be worked on (not finite numbers, absurdly far), or None."""
    positions, _ = positions_and_corners(mesh)
    if not np.all(np.isfinite(positions)):
        return "vertices at infinite or undefined positions"
    far = float(np.abs(positions).max()) if len(positions) else 0.0
    if far > MAX_COORDINATE:
        return f"vertices {far:.0e} units from its origin, farther than {MAX_COORDINATE:.0e}"
    return None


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


# The pieces the colorization gave its parts, one id per polygon: connected components cut by materials, a
# pane cut from its frame, or a single piece split by its face labels. Assign to Part moves these, not the
# connected components, or one piece of a split mesh would take the whole mesh with it.
COLORIZED_COMPONENT_ATTRIBUTE = "fcol_component"


def write_colorized_components(mesh, polygon_component) -> None:
    """Keep the colorization's piece of every polygon on the mesh (saved with the file, undone with it)."""
    values = np.ascontiguousarray(polygon_component, dtype=np.int32)
    attr = mesh.attributes.get(COLORIZED_COMPONENT_ATTRIBUTE)
    if attr is not None and (attr.domain != "FACE" or attr.data_type != "INT"):
        mesh.attributes.remove(attr)
        attr = None
    if attr is None:
        attr = mesh.attributes.new(COLORIZED_COMPONENT_ATTRIBUTE, "INT", "FACE")
    attr.data.foreach_set("value", values)


def remove_colorized_components(mesh) -> None:
    attr = mesh.attributes.get(COLORIZED_COMPONENT_ATTRIBUTE)
    if attr is not None:
        mesh.attributes.remove(attr)


def colorized_components(obj) -> np.ndarray:
    """The colorization's piece of every polygon; the connected components where none is kept (a file
    colorized before the pieces were kept)."""
    attr = obj.data.attributes.get(COLORIZED_COMPONENT_ATTRIBUTE)
    if attr is None or attr.domain != "FACE" or attr.data_type != "INT" or len(attr.data) != len(obj.data.polygons):
        return polygon_components(obj)
    values = np.empty(len(attr.data), dtype=np.int32)
    attr.data.foreach_get("value", values)
    if len(values) and values.min() < 0:
        return polygon_components(obj)
    return values.astype(np.int64)


def slot_areas(obj) -> np.ndarray:
    """World surface area under each material slot."""
    arrays = read_mesh(obj.data)
    n = max(len(obj.material_slots), 1)
    idx = np.clip(arrays.material_indices, 0, n - 1)
    return np.bincount(idx, weights=arrays.polygon_areas, minlength=n) * world_area_scale(obj)
