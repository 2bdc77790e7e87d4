"""Segmenting a Blender mesh object with the bundled classifiers, features cached by mesh hash."""

import tempfile
from pathlib import Path

import numpy as np

from ..core import roles, segmentation, single_piece
from ..core.face_labels import FaceLabelError
from .cache import load_cached

BUNDLED = Path(__file__).resolve().parents[1] / "database" / "segmentation"
BUNDLED_FACES = Path(__file__).resolve().parents[1] / "database" / "face_labels"


def feature_folder() -> Path:
    """Where features of meshes already seen are kept: the extension's user folder, else a temp folder."""
    try:
        import bpy

        return Path(bpy.utils.extension_path_user(__package__.rsplit(".", 1)[0], path="features", create=True))
    except (ValueError, AttributeError, OSError):
        # Not installed as an extension (tests, the headless tools): the system's temp folder.
        return Path(tempfile.gettempdir()) / "furniture_colorizer" / "features"


_cache = None


def feature_cache() -> segmentation.FeatureCache:
    global _cache
    if _cache is None:
        _cache = segmentation.FeatureCache(feature_folder())
    return _cache


def get_classifiers(root: Path = BUNDLED) -> segmentation.ClassifierSet:
    return load_cached(root / segmentation.INDEX, segmentation.ClassifierSet.load)


def get_face_classifiers(root: Path = BUNDLED_FACES) -> single_piece.FaceClassifierSet | None:
    """The per-face classifiers for single-piece meshes; None (components only) when missing or stale."""
    try:
        return load_cached(root / single_piece.INDEX, load_face_classifiers)
    except FaceLabelError:
        return None


def load_face_classifiers(folder: Path) -> single_piece.FaceClassifierSet:
    return single_piece.FaceClassifierSet.load(folder, segmentation.feature_digest(), lambda c: roles.category(c).roles)


def triangles_of(obj) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices scaled as the object shows them, triangles, polygon of each triangle).

    The object's own frame (Z up, front -Y for imported furniture), scaled by
    its scale but not rotated: a chair turned in the room is still a chair.
    """
    mesh = obj.data
    mesh.calc_loop_triangles()
    n = len(mesh.loop_triangles)
    triangles = np.empty(n * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", triangles)
    polygon = np.empty(n, dtype=np.int32)
    mesh.loop_triangles.foreach_get("polygon_index", polygon)
    vertices = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", vertices)
    scale = np.array(obj.matrix_world.to_scale(), dtype=np.float64)
    return vertices.reshape(-1, 3) * scale, triangles.reshape(-1, 3), polygon


def segment_object(obj, category: str, parts=None, classifiers=None) -> tuple[segmentation.Segmentation, np.ndarray]:
    """(segmentation, component of each polygon) of a mesh object.

    A one-piece mesh (or one whose largest component holds most of the area) has that piece split by
    per-face labels (core/single_piece.py): its "components" are then those pieces, not connected parts.
    """
    vertices, triangles, polygon = triangles_of(obj)
    result = segmentation.segment(vertices, triangles, category,
                                  classifiers if classifiers is not None else get_classifiers(),
                                  parts=parts, cache=feature_cache(), face_classifiers=get_face_classifiers())
    polygon_component = np.zeros(len(obj.data.polygons), dtype=np.int64)
    polygon_component[polygon] = result.tri_component
    return result, polygon_component
