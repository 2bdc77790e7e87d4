"""Real library meshes made into one connected piece, as a merged export or a scan gives them."""

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from furniture_colorizer.core import components
from furniture_colorizer.core import obj as objreader

ROOT = Path(__file__).resolve().parents[1]
ARMCHAIR = ROOT / "samples" / "room" / "models" / "modernArmchair" / "modernArmchair.obj"
SOFA = ROOT / "samples" / "room" / "models" / "sofa2" / "sofa2.obj"


def z_up(vertices):
    x, y, z = np.asarray(vertices, dtype=np.float64).T
    return np.stack([x, -z, y], axis=1)


def read(path):
    mesh = objreader.read_obj(path)
    return z_up(mesh.vertices), np.asarray(mesh.triangles, dtype=np.int64)


def joined(vertices, triangles):
    """The vertices with every loose piece welded to the rest: its vertex nearest the rest snapped onto it.

    Pieces join one at a time, the nearest first (a spanning tree), so the result is one connected piece
    (after welding) whose shape moved only at those vertices.
    """
    V = np.array(vertices, dtype=np.float64)
    T = np.asarray(triangles, dtype=np.int64)
    comp = components.triangle_components(V, T)
    welded = components.weld_vertices(V)
    vertex_comp = np.full(len(V), -1)
    vertex_comp[T.ravel()] = np.repeat(comp, 3)
    corners = V[T]
    area = np.bincount(comp, weights=np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                                             corners[:, 2] - corners[:, 0]), axis=1))
    connected = np.zeros(int(comp.max()) + 1, dtype=bool)
    connected[int(np.argmax(area))] = True
    used = vertex_comp >= 0
    while not connected.all():
        inside = np.flatnonzero(used & connected[np.maximum(vertex_comp, 0)])
        outside = np.flatnonzero(used & ~connected[np.maximum(vertex_comp, 0)])
        distance, nearest = cKDTree(V[inside]).query(V[outside])
        k = int(np.argmin(distance))
        j = outside[k]
        V[welded == welded[j]] = V[inside[nearest[k]]]  # every copy of the vertex, or the piece would tear
        connected[vertex_comp[j]] = True
    return V
