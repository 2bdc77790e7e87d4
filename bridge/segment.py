"""Segmenting a Blender mesh object with the bundled classifiers, features cached by mesh hash.

A recommendation plans every object of the room each time (and the chairs of
a room share one geometry), so what reading and segmenting a mesh gives is
kept: the triangles per mesh datablock, found again only while the mesh's
positions, corners and triangulation are equal to the ones read (three raw
attribute reads, far cheaper than reading the triangles), and the
segmentation per geometry, scale, what its materials say (bridge/evidence.py),
category, image parts and classifiers.
Both are what reading and segmenting again would give, so they change no
result.
"""

import hashlib
import tempfile
from collections import OrderedDict
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..core import evidence as model_evidence
from ..core import orientation, roles, segmentation, single_piece
from ..core.face_labels import FaceLabelError
from . import evidence as bridge_evidence
from . import kept
from .cache import load_cached
from .mesh import positions_and_corners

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
    return _known(load_cached(root / segmentation.INDEX, segmentation.ClassifierSet.load), root)


def get_face_classifiers(root: Path = BUNDLED_FACES) -> single_piece.FaceClassifierSet | None:
    """The per-face classifiers for single-piece meshes; None (components only) when missing or stale."""
    try:
        return _known(load_cached(root / single_piece.INDEX, load_face_classifiers), root)
    except FaceLabelError:
        return None


_contents: dict = {}  # id of a loaded classifier set -> (the set, the digest of the files it was read from)


def _known(classifier_set, folder: Path):
    """The set, its content digest remembered (bridge/kept.folder_digest): segmentations by it are kept."""
    found = _contents.get(id(classifier_set))
    if found is None or found[0] is not classifier_set:
        _contents[id(classifier_set)] = (classifier_set, kept.folder_digest(folder))
    return classifier_set


def _content(classifier_set) -> str | None:
    """The content digest of a set loaded from a folder, "none" for no set, None for any other set."""
    if classifier_set is None:
        return "none"
    found = _contents.get(id(classifier_set))
    return found[1] if found is not None and found[0] is classifier_set else None


def load_face_classifiers(folder: Path) -> single_piece.FaceClassifierSet:
    return single_piece.FaceClassifierSet.load(folder, segmentation.feature_digest(), lambda c: roles.category(c).roles)


def _raw_arrays(mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions (V*3), corner vertices (L), polygon of each loop triangle (T)) of a mesh whose loop
    triangles are up to date: raw attribute reads where Blender has them, else the slower RNA ones."""
    positions, corners = positions_and_corners(mesh)
    tri_polygon = np.empty(len(mesh.loop_triangles), dtype=np.int32)
    polygons = getattr(mesh, "loop_triangle_polygons", None)
    if polygons is not None and len(polygons) == len(tri_polygon):
        polygons.foreach_get("value", tri_polygon)
    else:
        mesh.loop_triangles.foreach_get("polygon_index", tri_polygon)
    return positions, corners, tri_polygon


class _Geometry:
    """One mesh datablock's arrays as read: the raw ones that find it again, its triangles, a digest."""

    def __init__(self, positions, corners, tri_polygon, triangles):
        self.positions, self.corners, self.tri_polygon = positions, corners, tri_polygon
        self.vertices = positions.reshape(-1, 3)
        self.triangles = triangles.reshape(-1, 3)
        for array in (self.positions, self.corners, self.tri_polygon, self.triangles):
            array.setflags(write=False)  # shared by every later call: nobody may change them
        digest = hashlib.blake2b(digest_size=16)
        for array in (positions, corners, tri_polygon, triangles):
            digest.update(len(array).to_bytes(8, "little"))
            digest.update(array.tobytes())
        self.digest = digest.digest()  # equal for meshes of equal geometry (the chairs of a room)

    def matches(self, positions, corners, tri_polygon) -> bool:
        # The loop triangles follow from the positions, the corners and the faces' sizes (each face has
        # its corners minus two triangles, so the polygon of each triangle gives the sizes).
        return (np.array_equal(positions, self.positions) and np.array_equal(corners, self.corners)
                and np.array_equal(tri_polygon, self.tri_polygon))


GEOMETRY_CAPACITY = 256   # mesh datablocks remembered
SEGMENT_CAPACITY = 64     # segmentations remembered
COPIES_CAPACITY = 64      # per segmentation, the copies' own evidence (_with_evidence_of)
_geometry: OrderedDict = OrderedDict()
_segmentations: OrderedDict = OrderedDict()


def _remember(memo: OrderedDict, key, value, capacity: int):
    memo[key] = value
    memo.move_to_end(key)
    while len(memo) > capacity:
        memo.popitem(last=False)
    return value


def mesh_geometry(mesh) -> _Geometry:
    """The mesh's vertices (local), triangles and polygon of each triangle, read again only when they changed."""
    mesh.calc_loop_triangles()
    positions, corners, tri_polygon = _raw_arrays(mesh)
    key = mesh.as_pointer()
    found = _geometry.get(key)
    if found is not None and found.matches(positions, corners, tri_polygon):
        _geometry.move_to_end(key)
        return found
    triangles = np.empty(len(tri_polygon) * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", triangles)
    return _remember(_geometry, key, _Geometry(positions, corners, tri_polygon, triangles), GEOMETRY_CAPACITY)


DIGESTS_CAPACITY = 256
_evidence_digests: dict = {}


def _digests(evidence) -> tuple:
    """(decision_digest, digest) of an object's evidence, kept by all they read (the materials' fields, as
    their repr writes them exactly, and each triangle's material): an object's are asked for at every
    segment_object, and its materials' classes (names matched against the vocabulary) cost more than reading them."""
    key = (repr(evidence.materials), np.ascontiguousarray(evidence.tri_material, dtype=np.int64).tobytes())
    found = _evidence_digests.get(key)
    if found is None:
        if len(_evidence_digests) >= DIGESTS_CAPACITY:
            _evidence_digests.clear()
        found = _evidence_digests[key] = (evidence.decision_digest(), evidence.digest())
    return found


def _with_evidence_of(entry, evidence):
    """A remembered segmentation entry's result for an object whose materials decide the same
    (ModelEvidence.decision_digest): a copy's own, with what its materials say (their names, colours) per
    component where they are not the ones it was made with. Derived once per copy and kept in the entry by
    all component_evidence reads, so a copy gets the very same object each time: the memos keyed by it
    (bridge/colorization.py's photo matches, theme_adapt's layouts) find it again."""
    result, digest, copies = entry[2], entry[4], entry[5]
    if result.evidence is None:
        return result
    own = _digests(evidence)[1]
    if own == digest:
        return result
    groups = None if evidence.tri_group is None else np.asarray(evidence.tri_group).tobytes()
    key = (own, evidence.groups, groups)
    found = copies.get(key)
    if found is None:
        n = len(result.component_area)
        per_component = model_evidence.component_evidence(evidence, result.tri_component, n)
        if len(copies) >= COPIES_CAPACITY:
            copies.clear()
        found = copies[key] = replace(result, evidence=per_component)
    return found


def _kept_or_segmented(geometry, scale, category, parts, classifiers, face_classifiers, evidence, turn=None):
    """segmentation.segment of the mesh with the file's materials (`evidence`), or what an earlier session
    got of the same mesh and materials by classifier sets of the same files (kept on disk beside the
    feature cache, bridge/kept.py); sets not read from a folder (the fallback, a script's own) are not kept."""
    evidence = evidence if evidence.says_something else None  # as segmentation.segment reads it
    contents = (_content(classifiers), _content(face_classifiers))
    key = None
    if None not in contents and category in roles.BY_NAME and turn is None:  # a turned object: not kept
        key = kept.segmentation_key(geometry.digest, scale, category, parts, *contents,
                                    "" if evidence is None else evidence.decision_digest())
        found = kept.store(kept.SEGMENTATIONS).get(key)
        result = (kept.segmentation_of(found, roles.category(category).roles, parts, evidence)
                  if found is not None else None)
        if result is not None:
            return result
    vertices = geometry.vertices * scale if turn is None else (geometry.vertices * scale) @ turn.T
    result = segmentation.segment(vertices, geometry.triangles, category, classifiers,
                                  parts=parts, cache=feature_cache(), face_classifiers=face_classifiers,
                                  evidence=evidence)
    if key is not None:
        kept.store(kept.SEGMENTATIONS).put(key, kept.segmentation_arrays(result))
    return result


def clear_caches() -> None:
    """Forget the remembered geometry and segmentations (the feature cache stays)."""
    _geometry.clear()
    _segmentations.clear()


def _scale(obj) -> np.ndarray:
    return np.array(obj.matrix_world.to_scale(), dtype=np.float64)


# The panel's Up and Front fields (props.AXIS_ITEMS) as core/orientation's axes.
AXIS_OF = {"POS_X": "+x", "NEG_X": "-x", "POS_Y": "+y", "NEG_Y": "-y", "POS_Z": "+z", "NEG_Z": "-z"}


def object_turn(obj) -> np.ndarray | None:
    """The turn from the object's own axes to Z up, facing -Y, by its Up and Front fields; None: none needed.

    Raises core.orientation.OrientationError when the two lie along one axis.
    """
    state = getattr(obj, "fcol", None)
    if state is None:
        return None
    up, front = AXIS_OF[state.up], AXIS_OF[state.front]
    if (up, front) == (orientation.UP, orientation.FRONT):
        return None
    return orientation.rotation(up, front)


def triangles_of(obj) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices scaled as the object shows them, triangles, polygon of each triangle).

    The object's own frame, scaled by its scale but not rotated (a chair
    turned in the room is still a chair), then turned so that its Up field's
    axis is Z and its Front field's is -Y (as imported: already so). The
    triangles and polygons are shared, read-only arrays.
    """
    geometry = mesh_geometry(obj.data)
    vertices = geometry.vertices * _scale(obj)
    turn = object_turn(obj)
    return (vertices if turn is None else vertices @ turn.T), geometry.triangles, geometry.tri_polygon


def segment_object(obj, category: str, parts=None, classifiers=None) -> tuple[segmentation.Segmentation, np.ndarray]:
    """(segmentation, component of each polygon) of a mesh object.

    A one-piece mesh (or one whose largest component holds most of the area) has that piece split by
    per-face labels (core/single_piece.py): its "components" are then those pieces, not connected parts.
    Remembered (see the module's docstring): the result is shared, not to be changed.
    """
    geometry = mesh_geometry(obj.data)
    scale = _scale(obj)
    turn = object_turn(obj)
    classifiers = classifiers if classifiers is not None else get_classifiers()
    face_classifiers = get_face_classifiers()
    evidence = bridge_evidence.object_evidence(obj, geometry.tri_polygon)
    key = (geometry.digest, scale.tobytes(), None if turn is None else turn.tobytes(), _digests(evidence)[0],
           category,
           None if parts is None else tuple(tuple(p) for p in parts), id(classifiers), id(face_classifiers))
    found = _segmentations.get(key)
    # The classifier sets are kept in the entry, so their ids cannot be another set's.
    if found is not None and found[0] is classifiers and found[1] is face_classifiers:
        _segmentations.move_to_end(key)
        return _with_evidence_of(found, evidence), found[3]
    result = _kept_or_segmented(geometry, scale, category, parts, classifiers, face_classifiers, evidence, turn)
    polygon_component = np.zeros(len(obj.data.polygons), dtype=np.int64)
    polygon_component[geometry.tri_polygon] = result.tri_component
    for array in (polygon_component, result.tri_component, result.component_area, result.role_scores,
                  result.component_role, result.component_part, result.confidence, result.glass):
        if isinstance(array, np.ndarray):
            array.setflags(write=False)
    entry = (classifiers, face_classifiers, result, polygon_component, _digests(evidence)[1], {})  # {}: copies'
    _remember(_segmentations, key, entry, SEGMENT_CAPACITY)
    return result, polygon_component
